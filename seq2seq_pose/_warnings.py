"""Warnings that point at the user's line, not at the library's internals."""

from __future__ import annotations

import os
import sys
import warnings

from .exceptions import DataWarning

_PACKAGE = os.path.dirname(os.path.abspath(__file__)) + os.sep
# Frames of these libraries sit between the user's call and ours (a Pipeline
# calling a transformer, skorch calling a module): skipped as well.
_LIBRARIES = tuple(
    os.sep + name + os.sep for name in ("sklearn", "skorch", "joblib", "pandas")
)


def _internal(filename: str) -> bool:
    return filename.startswith(_PACKAGE) or any(lib in filename for lib in _LIBRARIES)


def external_stacklevel() -> int:
    """The ``stacklevel`` of the first frame outside seq2seq_pose (and outside
    sklearn, skorch, joblib and pandas), for :func:`warnings.warn` called by
    the function that calls this one."""
    frame = sys._getframe(1)  # the caller of external_stacklevel
    level = 1
    while frame is not None and _internal(frame.f_code.co_filename):
        frame = frame.f_back
        level += 1
    return level


def warn(message: str, category: type[Warning] = DataWarning) -> None:
    """:func:`warnings.warn` at the caller's stack level (the user's line).

    Examples
    --------
    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     warn("3 stamps repeated")
    >>> caught[0].filename.endswith("_warnings.py")
    False
    """
    frame = sys._getframe(1)
    level = 2
    while frame is not None and _internal(frame.f_code.co_filename):
        frame = frame.f_back
        level += 1
    warnings.warn(message, category, stacklevel=level)
