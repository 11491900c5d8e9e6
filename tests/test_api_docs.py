"""docs/api.md and the package agree in both directions: every entry imports
from the module its heading names, and every public name is documented."""

import importlib
import inspect
import re
from pathlib import Path

import pytest

API = Path(__file__).resolve().parents[1] / "docs" / "api.md"
# The modules whose ``__all__`` is the public API the page must cover.
PUBLIC = (
    "seq2seq_pose",
    "seq2seq_pose.preprocessing",
    "seq2seq_pose.odometry",
    "seq2seq_pose.nn",
    "seq2seq_pose.filters",
    "seq2seq_pose.pipelines",
    "seq2seq_pose.geometry",
    "seq2seq_pose.io",
    "seq2seq_pose.datasets",
    "seq2seq_pose.metrics",
    "seq2seq_pose.experiment",
    "seq2seq_pose.report",
)


def entries():
    """``(heading modules, directive path)`` of every ``:::`` line."""
    found, modules = [], None
    for line in API.read_text(encoding="utf-8").splitlines():
        if line.startswith("## "):
            modules = re.findall(r"`(seq2seq_pose[\w.]*)`", line)
        elif line.startswith("::: "):
            found.append((tuple(modules or ()), line[4:].strip()))
    return found


def resolve(path: str):
    """The module or the object a directive names."""
    try:
        return importlib.import_module(path)
    except ImportError:
        module, name = path.rsplit(".", 1)
        return getattr(importlib.import_module(module), name)


def documented_objects():
    """Objects the page renders: directive targets, and the members defined in
    a module that is documented whole."""
    objects = []
    for _, path in entries():
        target = resolve(path)
        if inspect.ismodule(target):
            objects += [
                getattr(target, name)
                for name in target.__all__
                if getattr(getattr(target, name), "__module__", None) == path
            ]
        else:
            objects.append(target)
    return objects


@pytest.mark.parametrize("modules, path", entries(), ids=lambda v: str(v))
def test_each_entry_imports_from_its_heading(modules, path):
    assert modules, f"{path} sits under a heading that names no module"
    target = resolve(path)
    if inspect.ismodule(target):
        assert path in modules
        return
    name = path.rsplit(".", 1)[1]
    homes = [
        m for m in modules if getattr(importlib.import_module(m), name, None) is target
    ]
    assert homes, f"{name} is not importable from {modules}"


@pytest.mark.parametrize("module", PUBLIC)
def test_every_public_name_is_documented(module):
    documented = documented_objects()
    package = importlib.import_module(module)
    missing = []
    for name in package.__all__:
        value = getattr(package, name)
        if not (inspect.isclass(value) or inspect.isfunction(value)):
            continue  # subpackages, constants and scorer objects
        if not any(value is obj for obj in documented):
            missing.append(name)
    assert not missing, f"docs/api.md does not document {module}: {missing}"
