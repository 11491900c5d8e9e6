"""Warnings that point at the user's line, not at the library's internals."""

from __future__ import annotations

import os
import sys
import warnings

import numpy as np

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


def _spread(values, circular: bool) -> float:
    values = np.asarray(values, np.float64)
    values = values[np.isfinite(values)]
    if values.size < 2:
        return 0.0
    if circular:  # circular standard deviation (radians)
        r = min(1.0, float(np.abs(np.mean(np.exp(1j * values)))))
        return float(np.sqrt(-2.0 * np.log(r))) if r > 0 else float("inf")
    return float(np.std(values))


def warn_if_constant(
    predicted, reference, *, what: str = "the training data", share: float = 0.05
) -> bool:
    """Warn (:class:`~seq2seq_pose.DataWarning`) when predictions barely move.

    The thesis networks, trained briefly, may answer (almost) the same pose
    for every row; the error figures alone do not say so. For each of ``x``,
    ``y`` (m) and ``yaw`` (rad, circular spread) present in both frames, the
    spread of the predictions is compared with that of ``reference`` (the
    targets): below ``share`` of it, the predictions count as constant.

    Parameters
    ----------
    predicted, reference : pandas.DataFrame
        Poses ``x, y, yaw`` (other columns ignored), e.g. ``model.predict(run)``
        and the ground truth at the same stamps.
    what : str, default="the training data"
        Named in the message.
    share : float, default=0.05
        Spread of the predictions below ``share`` times that of the targets
        counts as constant.

    Returns
    -------
    bool
        Whether it warned.

    Examples
    --------
    >>> import warnings
    >>> import pandas as pd
    >>> truth = pd.DataFrame({"x": [0.0, 1.0, 2.0], "y": 0.0, "yaw": 0.0})
    >>> flat = pd.DataFrame({"x": [1.0, 1.0, 1.0], "y": 0.0, "yaw": 0.0})
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     warn_if_constant(flat, truth)
    True
    >>> print(caught[0].message)  # doctest: +ELLIPSIS
    predictions on the training data are nearly constant: x spread 0 m ...m)...
    """
    message = constant_message(predicted, reference, what=what, share=share)
    if message is None:
        return False
    warn(message, DataWarning)
    return True


_HINT = "train longer, or use the 'best' preset"


def constant_message(
    predicted,
    reference,
    *,
    what: str = "the training data",
    share: float = 0.05,
    hint: str = _HINT,
) -> str | None:
    """The message of :func:`warn_if_constant`, or None where the predictions
    move; for reports, which write the warning as a line instead of raising it
    (``hint``: the advice that ends it).

    Examples
    --------
    >>> import pandas as pd
    >>> truth = pd.DataFrame({"x": [0.0, 1.0, 2.0], "y": 0.0, "yaw": 0.0})
    >>> constant_message(truth, truth) is None
    True
    """
    flat = []
    for name, unit, circular in (
        ("x", "m", False),
        ("y", "m", False),
        ("yaw", "rad", True),
    ):
        if name not in getattr(predicted, "columns", ()) or name not in getattr(
            reference, "columns", ()
        ):
            continue
        target = _spread(reference[name], circular)
        got = _spread(predicted[name], circular)
        if target > 0 and got < share * target:
            flat.append(f"{name} spread {got:.4g} {unit} (targets {target:.4g} {unit})")
    if not flat:
        return None
    return (
        f"predictions on {what} are nearly constant: {', '.join(flat)}; the "
        "networks have not learned the motion (too few epochs or too little "
        f"data?): {hint}"
    )
