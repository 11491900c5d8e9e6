"""Wheel-odometry calibration: fit the kinematic matrix to ground-truth motion."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from sklearn.base import clone

from .. import geometry
from ..exceptions import RecordingError
from ..recording import (
    ENCODER_FIELDS,
    GROUND_TRUTH_FIELDS,
    check_recording,
    poses_at,
)
from ._kinematics import MecanumOdometry, ticks_to_wheel_angles


def _segments(recording, odometry: MecanumOdometry, segment: int):
    """Wheel angle sums and ground-truth body-frame motion over segments."""
    rec = check_recording(recording, require=("encoders", "ground_truth"))
    enc, gt = rec["encoders"], rec["ground_truth"]
    missing = [f for f in GROUND_TRUTH_FIELDS if f not in gt.columns]
    if missing:
        raise RecordingError(f"topic 'ground_truth': missing column(s) {missing}")
    columns = list(odometry.columns or ENCODER_FIELDS)
    dphi = ticks_to_wheel_angles(
        enc[columns].to_numpy(np.float64),
        odometry.ticks_per_rev,
        increments=odometry.increments,
        counter_bits=odometry.counter_bits,
    )
    stamps = enc["stamp"].to_numpy()
    if stamps[0] < gt["stamp"].iloc[0] or stamps[-1] > gt["stamp"].iloc[-1]:
        keep = (stamps >= gt["stamp"].iloc[0]) & (stamps <= gt["stamp"].iloc[-1])
        if keep.sum() < 2 * segment + 1:
            raise RecordingError("the ground truth does not overlap the encoders")
    # ground truth at the encoder stamps; yaw unwrapped so it interpolates
    at = poses_at(gt, stamps, wrap=False)
    x, y, th = (at[c].to_numpy() for c in GROUND_TRUTH_FIELDS)
    starts = np.arange(0, len(stamps) - segment, segment)
    ends = starts + segment
    heading = 0.5 * (th[starts] + th[ends])  # midpoint, as the integration
    # The displacement in the frame at the start point turned to the midpoint
    # heading; the turn is the unwrapped yaw change, not the wrapped one.
    body = geometry.relative(
        np.column_stack([x[starts], y[starts], heading]),
        np.column_stack([x[ends], y[ends], th[ends]]),
    )
    body[:, 2] = th[ends] - th[starts]
    cumulative = np.vstack([np.zeros(4), np.cumsum(dphi, axis=0)])
    return cumulative[ends] - cumulative[starts], body


def calibrate_odometry(
    odometry: MecanumOdometry,
    recordings: Sequence[Mapping] | Mapping,
    segment: int = 10,
) -> MecanumOdometry:
    """Fit the 3x4 wheel matrix of ``odometry`` to ground-truth motion.

    Over segments of ``segment`` encoder cycles, the body-frame displacement
    of the ground truth (expressed at the segment's midpoint heading) is
    regressed by least squares on the wheel angles turned: each row of
    ``wheel_radius * M`` separately. This absorbs wheel-radius, track-width
    and sign errors alike, the linear calibration of OptiOdom's authors.

    Parameters
    ----------
    odometry : MecanumOdometry
        Its ``wheel_radius``, ``ticks_per_rev``, ``increments``,
        ``counter_bits`` and ``columns`` describe the encoders; its
        ``wheel_matrix`` is replaced.
    recordings : recording or sequence of recordings
        Each with an ``encoders`` and a ``ground_truth`` topic (x, y, yaw).
    segment : int, default=10
        Encoder cycles per segment: longer segments average the ground-truth
        noise, shorter ones keep the midpoint-heading model exact.

    Returns
    -------
    calibrated : MecanumOdometry
        A clone of ``odometry`` with the fitted ``wheel_matrix``.

    Examples
    --------
    >>> from seq2seq_pose.datasets import load_optiodom_square
    >>> data = load_optiodom_square()
    >>> nominal = MecanumOdometry(**data.odometry_params)
    >>> calibrated = calibrate_odometry(nominal, data.recordings[1:])
    >>> calibrated.wheel_matrix.shape
    (3, 4)
    """
    if isinstance(recordings, Mapping):
        recordings = [recordings]
    if not isinstance(segment, int | np.integer) or segment < 1:
        raise ValueError(f"segment must be an integer >= 1, got {segment!r}")
    if len(recordings) == 0:
        raise RecordingError("calibrate_odometry needs at least one recording")
    wheels, motion = zip(*(_segments(r, odometry, segment) for r in recordings))
    wheels, motion = np.vstack(wheels), np.vstack(motion)
    if len(wheels) < 4:
        raise RecordingError(
            f"calibrate_odometry: {len(wheels)} segment(s) of {segment} cycles; "
            "need at least 4 (longer recordings or a shorter segment)"
        )
    rm, *_ = np.linalg.lstsq(wheels, motion, rcond=None)
    return clone(odometry).set_params(wheel_matrix=rm.T / odometry.wheel_radius)
