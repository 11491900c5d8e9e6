"""The docs agree with each other and with the code (issue 13, item 12)."""

import re
from pathlib import Path

from seq2seq_pose import LSTMOrientationRegressor, Seq2SeqPositionTranslator

ROOT = Path(__file__).resolve().parents[1]
PAGES = {p.relative_to(ROOT).as_posix(): p.read_text(encoding="utf-8") for p in [
    ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]}  # fmt: skip


def test_no_install_from_a_package_index():
    # the package is not on an index: only installs from a checkout
    for name, text in PAGES.items():
        assert not re.search(r"pip install \"?seq2seq_pose", text), name


def test_default_epochs_are_those_of_the_code():
    position = Seq2SeqPositionTranslator().max_epochs
    orientation = LSTMOrientationRegressor().max_epochs
    assert (orientation, position) == (50, 20)
    for name, text in PAGES.items():
        for wrong in (
            f"{orientation} orientation epochs, 10 position epochs",
            "position epochs 10",
            "(`max_epochs=10`), the batch size",
        ):
            assert wrong not in text, (name, wrong)


def test_fast_demo_timing_is_stated_once_the_same_way():
    claims = {
        name: re.findall(
            r"`--fast`[^.]*?(about \d+ (?:s|minutes?)|under a minute)", text
        )
        for name, text in PAGES.items()
    }
    stated = {c for found in claims.values() for c in found}
    assert stated == {"under a minute"}, claims


def test_fit_writes_the_safe_format_not_a_pickle():
    for name, text in PAGES.items():
        assert "writes such a file" not in text, name  # the old pickle claim
        assert "model.joblib" not in text, name
