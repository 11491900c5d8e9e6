"""The documentation site builds with ``mkdocs build --strict`` (no warnings)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mkdocs")
pytest.importorskip("material")
pytest.importorskip("mkdocstrings_handlers.python")

ROOT = Path(__file__).resolve().parents[1]


def test_docs_build_strict(tmp_path):
    site = tmp_path / "site"
    result = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-4000:]
    for page in ("index.html", "method/index.html", "api/index.html"):
        assert (site / page).is_file()
    api = (site / "api" / "index.html").read_text(encoding="utf-8")
    missing = [name for name in public_identifiers() if f'id="{name}"' not in api]
    assert not missing, f"docs/api.md does not document {missing}"
    assert ":class:" not in api and ":func:" not in api  # the hook renders roles


def public_identifiers():
    """``module.qualname`` of every public class and function of the packages."""
    import seq2seq_pose
    from seq2seq_pose import (
        datasets,
        filters,
        geometry,
        io,
        nn,
        odometry,
        pipelines,
        preprocessing,
    )

    found = []
    packages = (seq2seq_pose, io, datasets, pipelines, geometry)
    for package in (*packages, preprocessing, odometry, nn, filters):
        for name in package.__all__:
            obj = getattr(package, name)
            if callable(obj) and hasattr(obj, "__qualname__"):
                found.append(f"{obj.__module__}.{obj.__qualname__}")
    return found
