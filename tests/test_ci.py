"""The CI runs the README's test command, under a hypothesis profile that no
machine's speed can fail."""

import re
from pathlib import Path

from hypothesis import settings

ROOT = Path(__file__).resolve().parents[1]


def _readme_test_command() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    lines = [ln for ln in text.splitlines() if "python -m pytest" in ln]
    assert len(lines) == 1, lines  # one stated test command
    return lines[0].split("&&")[-1].strip()


def test_ci_runs_the_readme_test_command():
    script = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    commands = [
        ln.strip() for ln in script if ln.strip().startswith("python -m pytest")
    ]
    assert commands == [_readme_test_command()]
    assert "--durations=15" in commands[0]


def test_the_suite_profile_has_no_deadline():
    assert settings.get_profile("seq2seq_pose").deadline is None
    assert settings.default.deadline is None  # loaded by conftest.py
    assert settings.default.derandomize


def test_no_test_sets_a_deadline():
    # a number here would make a test fail on a loaded machine (issue 24.9)
    pattern = re.compile(r"deadline[\"']?\s*[=:]\s*(?!None\b)\S")
    offenders = [
        f"{path.name}: {line.strip()}"
        for path in sorted((ROOT / "tests").glob("*.py"))
        for line in path.read_text(encoding="utf-8").splitlines()
        if pattern.search(line) and "monotonic" not in line
    ]
    assert not offenders, offenders
