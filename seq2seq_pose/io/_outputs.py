"""Output files of the commands: checked before any work, written atomically."""

from __future__ import annotations

import json
from pathlib import Path

from .._atomic import check_target, write_text


def check_output(path, *, overwrite: bool = False) -> Path:
    """``path`` as a :class:`~pathlib.Path`, checked before any work is done.

    Raises
    ------
    FileExistsError
        ``path`` exists and ``overwrite`` is False.
    IsADirectoryError
        ``path`` is a folder.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> check_output(pathlib.Path(tempfile.mkdtemp()) / "poses.csv").name
    'poses.csv'
    """
    path = Path(path)
    check_target(path, overwrite=overwrite)
    return path


def write_json(path, data, *, overwrite: bool = False) -> Path:
    """Write ``data`` as indented JSON (with a final newline), atomically.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "result.json"
    >>> write_json(path, {"count": 3}).read_text()
    '{\\n  "count": 3\\n}\\n'
    """
    write_text(path, json.dumps(data, indent=2) + "\n", overwrite=overwrite)
    return Path(path)
