"""OptiOdom square runs: real 4-wheel encoders with motion-capture ground truth.

Eight runs of about 58 s of a 4-wheel omnidirectional robot on a square path
with about 0.8 m sides, from the OptiOdom calibration data set (Sousa et al.,
J. Intell. Robot. Syst. 105, 39, 2022; MIT licence), shipped with the package:
see ``data/optiodom/PROVENANCE.md``.
"""

from __future__ import annotations

from collections.abc import Iterable
from importlib.resources import files
from numbers import Integral

import numpy as np
from sklearn.utils import Bunch

from ..io import read_optiodom
from ..io._optiodom import read_optiodom_metadata

SESSION = "080920201715"
N_RUNS = 8


def _data_dir():
    return files("seq2seq_pose.datasets") / "data" / "optiodom"


def optiodom_wheel_matrix(l1: float, l2: float) -> np.ndarray:
    """The authors' nominal (uncalibrated) 3x4 matrix of the omni4 robot.

    With ``d_i`` the travel of wheel ``i`` and ``L = l1 + l2``::

        dx  =  ( d1 - d2 + d3 - d4) / 4
        dy  =  (-d1 - d2 + d3 + d4) / 4
        dth = -(d1 + d2 + d3 + d4) / (2 L)

    so that ``[dx, dy, dth] = r * M @ dphi`` as
    :class:`~seq2seq_pose.MecanumOdometry` expects.

    Examples
    --------
    >>> optiodom_wheel_matrix(0.2, 0.2)[2].tolist()
    [-1.25, -1.25, -1.25, -1.25]
    """
    inv = -1.0 / (2.0 * (l1 + l2))
    return np.array(
        [
            [0.25, -0.25, 0.25, -0.25],
            [-0.25, -0.25, 0.25, 0.25],
            [inv, inv, inv, inv],
        ]
    )


def load_optiodom_square(runs: Iterable[int] | None = None) -> Bunch:
    """Load the OptiOdom square runs shipped with the package.

    Parameters
    ----------
    runs : iterable of int or None, default=None
        Run numbers to load, from 1 to 8; None loads all eight.

    Returns
    -------
    data : sklearn.utils.Bunch
        - ``recordings``: list of recordings (one per run, in the order of
          ``runs``), each ``{"encoders", "ground_truth"}`` as
          :func:`seq2seq_pose.io.read_optiodom` returns them (per-cycle wheel
          increments in revolutions, mocap pose at the same 100 Hz stamps).
        - ``run_ids``: list of str, ``"run-01"`` ...
        - ``geometry``: dict with ``robot_type`` ``"omni4"``,
          ``wheel_radius`` (m, mean of the four diameters / 2),
          ``wheel_diameters`` (m), ``l1``, ``l2`` (m).
        - ``wheel_matrix``: ndarray of shape (3, 4), the authors' nominal
          kinematics (:func:`optiodom_wheel_matrix`).
        - ``odometry_params``: dict of the :class:`~seq2seq_pose.MecanumOdometry`
          parameters that reproduce the authors' nominal odometry:
          ``MecanumOdometry(**data.odometry_params)``.
        - ``DESCR``: str, the provenance and licence note.

    Examples
    --------
    >>> from seq2seq_pose import MecanumOdometry
    >>> data = load_optiodom_square(runs=[1])
    >>> data.run_ids, data.geometry["wheel_radius"]
    (['run-01'], 0.03)
    >>> enc = data.recordings[0]["encoders"]
    >>> pose = MecanumOdometry(**data.odometry_params).transform(enc)
    >>> pose.shape
    (5834, 4)
    """
    numbers = list(range(1, N_RUNS + 1)) if runs is None else list(runs)
    bad = [
        r
        for r in numbers
        if isinstance(r, bool) or not isinstance(r, Integral) or not 1 <= r <= N_RUNS
    ]
    if bad or not numbers:
        raise ValueError(
            f"load_optiodom_square: runs must be integers from 1 to {N_RUNS}, "
            f"got {numbers!r}"
        )
    folder = _data_dir()
    metadata = folder / f"{SESSION}_metadata.csv"
    meta = read_optiodom_metadata(metadata)
    l1, l2 = meta["Li"][:2]
    diameters = tuple(meta["Di"])
    geometry = {
        "robot_type": meta["type"],
        "wheel_radius": float(np.mean(diameters)) / 2.0,
        "wheel_diameters": diameters,
        "l1": l1,
        "l2": l2,
    }
    matrix = optiodom_wheel_matrix(l1, l2)
    run_ids = [f"run-{int(r):02d}" for r in numbers]
    recordings = [
        read_optiodom(folder / f"{SESSION}_{run_id}.csv.gz", metadata)
        for run_id in run_ids
    ]
    return Bunch(
        recordings=recordings,
        run_ids=run_ids,
        geometry=geometry,
        wheel_matrix=matrix,
        odometry_params={
            "wheel_radius": geometry["wheel_radius"],
            "wheel_matrix": matrix,
            "ticks_per_rev": recordings[0]["encoders"].attrs["ticks_per_rev"],
            "increments": True,
        },
        DESCR=(folder / "PROVENANCE.md").read_text(encoding="utf-8"),
    )
