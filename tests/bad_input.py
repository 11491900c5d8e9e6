"""Shared helpers of the bad-input suite (``tests/test_bad_input_*.py``).

Each module of the suite tries malformed inputs on one component through
:func:`attempt`, which counts every case per component and outcome ("worked",
"clear error", failures); the ``bad_input_counts`` fixture of ``conftest.py``
prints the counts when a module finishes (``pytest -q -s
tests/test_bad_input_io.py``; without ``-s`` too, through the terminal
reporter). :func:`cases` gives the hypothesis settings of every property test.

Every generated case must either work as documented (then its output is
checked) or raise one of the documented exception types with a message that
names the topic, column, parameter, line or file at fault. An IndexError,
KeyError, AttributeError or TypeError from deep inside, a hang or a silent NaN
fails the case. Bugs the suite found are kept as regression tests at the end
of the component's module, named by the behaviour they guard, each with a
minimal reproduction of the input that once failed.
"""

from __future__ import annotations

import contextlib
import itertools
import signal
import sys
import threading
import warnings
from collections import Counter
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, Phase, settings

from seq2seq_pose import DataWarning

# --------------------------------------------------------------------------
# counting, outcome checks, settings
# --------------------------------------------------------------------------
COUNTS: Counter = Counter()
COUNTS_KINDS = ("tried", "worked", "clear error", "failed", "traceback", "silent wrong")
# The components of the networks and models, summed in a row of their own.
NET_COMPONENTS = (
    "LSTMOrientationRegressor",
    "Seq2SeqPositionTranslator",
    "MedianSlopeFilter.fit",
    "PoseModel.fit",
    "PoseModel.predict",
)
METHODS = ("next", "previous", "nearest", "linear")  # of SyncTopics
HANG_S = 300  # a hang guard only (a read blocked on a FIFO): far above any load
SETTINGS = {
    # None: no test depends on the machine's speed (a 5 s deadline failed on a
    # loaded 2-core machine: DeadlineExceeded at 7.3 s); hangs are HANG_S.
    "deadline": None,
    "derandomize": True,  # the same examples on every run and in CI
    "database": None,
    "phases": [Phase.explicit, Phase.generate, Phase.shrink],  # no libcst "explain"
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.filter_too_much],
}


def cases(n: int):
    """Hypothesis settings for ``n`` examples."""
    return settings(max_examples=n, **SETTINGS)


def print_counts(request) -> None:
    """Print the cases counted since the last call, then start counting again.

    The ``bad_input_counts`` fixture of ``conftest.py`` calls it when a module
    of the suite finishes, so that each module shows its own counts.
    """
    components = sorted({c for c, _ in COUNTS})
    lines = ["", "bad-input cases (component: tried / worked / clear error):"]

    def row(name, names, failed=False):
        n = {k: sum(COUNTS[c, k] for c in names) for k in COUNTS_KINDS}
        end = (
            f"   (failed: {n['failed']}; tracebacks: {n['traceback']}, "
            f"silent wrong: {n['silent wrong']})"
            if failed
            else ""
        )
        return (
            f"  {name:<26} {n['tried']:>5} / {n['worked']:>5} / "
            f"{n['clear error']:>5}{end}"
        )

    lines += [row(c, [c]) for c in components]
    networks = [c for c in components if c in NET_COMPONENTS]
    if networks and len(networks) < len(components):
        lines.append(row("networks and models", networks))
    lines.append(row("TOTAL", components, failed=True))
    # Shown with and without -s: capture is suspended as capsys.disabled() does.
    plugins = request.config.pluginmanager
    capture = plugins.get_plugin("capturemanager")
    reporter = plugins.get_plugin("terminalreporter")
    with capture.global_and_fixture_disabled() if capture else contextlib.nullcontext():
        if reporter is not None:
            for line in lines:
                reporter.write_line(line)
        else:  # pragma: no cover - e.g. an xdist worker
            print("\n".join(lines), file=sys.__stderr__)
    COUNTS.clear()


@contextlib.contextmanager
def _time_limit(seconds: float):
    """Raise TimeoutError in the main thread after ``seconds`` (a hang guard)."""

    def expire(signum, frame):
        raise TimeoutError(f"the call did not return within {seconds} s (a hang?)")

    if not hasattr(signal, "setitimer") or (  # Windows, or not the main thread
        threading.current_thread() is not threading.main_thread()
    ):
        yield
        return
    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def attempt(component, call, errors=(), mentions=(), must=None, warns=()):
    """Run one case; count it; return ``(result, None)`` or ``(None, error)``.

    ``errors``: the exception types the case may raise; anything else fails
    it. ``mentions``: strings of which a raised message must contain at least
    one. ``must``: ``"work"`` or ``"error"`` when the case has to end that way.
    Only :class:`~seq2seq_pose.DataWarning` (the documented repairs), numpy's
    RuntimeWarning (arithmetic on NaN the input already had) and the
    categories in ``warns`` (warnings the case documents) may be emitted.
    """
    COUNTS[component, "tried"] += 1
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with _time_limit(HANG_S):
                result = call()
        except tuple(errors) as exc:
            if must == "work":
                COUNTS[component, "failed"] += 1
                COUNTS[component, "traceback"] += 1
                raise AssertionError(f"{component}: this case must work") from exc
            message = str(exc)
            if mentions and not any(str(m) in message for m in mentions):
                COUNTS[component, "failed"] += 1
                COUNTS[component, "traceback"] += 1  # an unclear error
                raise AssertionError(
                    f"{component}: {type(exc).__name__} {message!r} names none of "
                    f"{sorted(map(str, mentions))}"
                ) from exc
            COUNTS[component, "clear error"] += 1
            return None, exc
        except BaseException:
            COUNTS[component, "failed"] += 1
            COUNTS[component, "traceback"] += 1
            raise
    allowed = (DataWarning, RuntimeWarning, *warns)
    unexpected = [w for w in caught if not issubclass(w.category, allowed)]
    assert not unexpected, [f"{w.category.__name__}: {w.message}" for w in unexpected]
    if must == "error":
        COUNTS[component, "failed"] += 1
        COUNTS[component, "silent wrong"] += 1
        raise AssertionError(f"{component}: this case must raise, it returned")
    COUNTS[component, "worked"] += 1
    return result, None


def assert_finite(values, what: str) -> None:
    arr = np.asarray(values, dtype=np.float64)
    assert np.isfinite(arr).all(), f"{what}: non-finite values {arr}"


_names = itertools.count()


def fresh(folder: Path, suffix: str) -> Path:
    return folder / f"case{next(_names)}{suffix}"


def silent_wrong(component: str, ok: bool, what: str) -> None:
    """Count and fail a case that returned wrong data without a word."""
    if not ok:
        COUNTS[component, "worked"] -= 1
        COUNTS[component, "failed"] += 1
        COUNTS[component, "silent wrong"] += 1
        raise AssertionError(f"{component}: {what}")


def rows_and_yaw(n=12):
    """``n`` rows of 3 features and a yaw target (degrees) for tiny fits."""
    rng = np.random.default_rng(0)
    X = rng.normal(size=(n, 3))
    return X, 30.0 * X[:, 0]
