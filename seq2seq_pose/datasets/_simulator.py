"""A simulated recording of the thesis experiment (thesis sections 1.2, 3.1, 3.2).

MOnarCH drives around the cube of the thesis room (:func:`thesis_room`)
while its two lasers, its wheel encoders and its odometry are recorded at the
thesis rates; the true pose is recorded too. The pieces:

- :mod:`._trajectory` plans a collision-free, smooth, holonomic trajectory;
- :mod:`._raycast` casts every beam of every scan against the room polygons;
- this module turns the trajectory into sensor messages with their noise.
"""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Real

import numpy as np
import pandas as pd
from scipy.signal import lfilter
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import (
    Interval,
    StrOptions,
    validate_parameter_constraints,
    validate_params,
)

from .._angles import wrap_angle, yaw_to_quat
from .._robot import (
    FRONT_LASER_OFFSET,
    LX,
    LY,
    MAX_SPEED,
    TICKS_PER_REV,
    WHEEL_RADIUS,
    monarch_wheel_matrix,
)
from ..geometry import compose
from ..odometry._kinematics import integrate_body_increments, wheel_velocities_to_twist
from ..recording import ENCODER_FIELDS, STAMP, range_field
from ._raycast import cast_rays
from ._room import Room, thesis_room
from ._trajectory import (
    SAMPLE_RATE,
    TRAJECTORIES,
    MotionLimits,
    Trajectory,
    plan_trajectory,
)

MIN_DURATION = 5.0  # s: shorter runs hold fewer rows than the thesis windows
TOPICS = ("odom", "scan", "scan2", "encoders", "ground_truth")
RATES = {
    "odom": 20.0,
    "scan": 20.0,
    "scan2": 10.0,
    "encoders": 20.0,
    "ground_truth": 20.0,
}


@dataclass(frozen=True)
class _LaserSpec:
    n_beams: int
    fov: float  # rad, centred on the sensor's x axis
    range_min: float
    range_max: float
    mount_option: str


# Thesis section 3.2: the two lasers as recorded (not the URG-04LX data sheet).
LASERS = {
    "scan": _LaserSpec(689, np.pi, 0.023, 60.0, "front_laser_mount"),
    "scan2": _LaserSpec(513, np.pi, 0.019, 5.59, "rear_laser_mount"),
}

_DEFAULTS = {
    "room": None,
    "max_speed": MAX_SPEED,
    "max_acceleration": 0.5,
    "max_turn_rate": 1.2,
    "max_angular_acceleration": 2.0,
    "robot_radius": 0.3,
    "safety_margin": 0.05,
    "rates": None,
    "stamp_jitter": 0.002,
    "start_time": 0.0,
    "range_noise": 0.01,
    "dropout_rate": 0.005,
    "no_return": "inf",
    "slip": 0.01,
    "slip_time": 1.0,
    "odom_scale_error": 0.005,
    "front_laser_mount": (*FRONT_LASER_OFFSET, 0.0),
    "rear_laser_mount": (-FRONT_LASER_OFFSET[0], 0.0, np.pi),
}

_positive = [Interval(Real, 0, None, closed="neither")]
_non_negative = [Interval(Real, 0, None, closed="left")]
_OPTION_CONSTRAINTS = {
    "room": [Room, None],
    "max_speed": _positive,
    "max_acceleration": _positive,
    "max_turn_rate": _positive,
    "max_angular_acceleration": _positive,
    "robot_radius": _positive,
    "safety_margin": _non_negative,
    "rates": [dict, None],
    "stamp_jitter": _non_negative,
    "start_time": _non_negative,
    "range_noise": _non_negative,
    "dropout_rate": [Interval(Real, 0, 1, closed="both")],
    "no_return": [StrOptions({"inf", "max"})],
    "slip": _non_negative,
    "slip_time": _positive,
    "odom_scale_error": _non_negative,
    "front_laser_mount": ["array-like"],
    "rear_laser_mount": ["array-like"],
}

_STREAMS = ("trajectory", "stamps", *TOPICS)


@validate_params(
    {
        "duration": [Interval(Real, MIN_DURATION, None, closed="left")],
        "trajectory": [StrOptions(set(TRAJECTORIES))],
        "random_state": ["random_state", np.random.Generator],
    },
    prefer_skip_nested_validation=True,
)
def make_monarch_run(duration=600.0, trajectory="train", random_state=None, **options):
    """Simulate a recording of the thesis experiment, with its ground truth.

    MOnarCH (four Mecanum wheels, two 180-degree lasers) drives around the
    cube of the thesis room: in straight lines and varied curves, facing its
    direction of motion, strafing with a fixed heading or turning while it
    drives, and turning in place (thesis sections 1.2, 3.1 and 3.2). Every
    topic is sampled at its thesis rate, with its own start offset and stamp
    jitter, and the sensors carry realistic errors: range noise and dropouts,
    wheel slip, and odometry drift.

    Parameters
    ----------
    duration : float, default=600.0
        Length of the run in seconds, at least 5. Each topic gets
        ``round(duration * rate)`` messages: 600 s give the thesis's 6000
        rows synchronized on ``scan2`` (10 Hz).
    trajectory : {"train", "test", "loop", "random"}, default="train"
        The kind of path, all from the same start pose (as in the thesis):

        - ``"train"`` and ``"test"``: tours around the cube through the
          whole room (waypoints at random distances between the cube and
          the walls), in both directions. ``"train"`` starts
          counter-clockwise; ``"test"`` starts clockwise and takes shorter
          steps, with more detours, stops and strafing. With the same
          ``random_state`` the two differ; they stand for the thesis's two
          data sets.
        - ``"loop"``: laps around the cube along the middle of the free
          lane, always in the same direction.
        - ``"random"``: waypoints anywhere in the free space.
    random_state : int, RandomState instance, Generator or None, default=None
        Seeds the path and the sensor noise (independent streams, so the noise
        options do not change the path). An int gives a reproducible run.

    Other Parameters
    ----------------
    room : Room or None, default=None
        The floor plan; None is :func:`thesis_room`.
    max_speed : float, default=1.0
        Bound of the linear speed (m/s; thesis section 4.2).
    max_acceleration : float, default=0.5
        Bound of the linear acceleration (m/s^2).
    max_turn_rate : float, default=1.2
        Bound of the yaw rate (rad/s).
    max_angular_acceleration : float, default=2.0
        Bound of the yaw acceleration (rad/s^2).
    robot_radius : float, default=0.3
        Radius of the robot's footprint (m; MOnarCH is about 0.6 m across).
    safety_margin : float, default=0.05
        Extra clearance kept by the planner (m). The path never brings the
        footprint closer than ``robot_radius`` to an obstacle.
    rates : dict of str to float or None, default=None
        Message rates (Hz, from 0.2 to 100) by topic, overriding the thesis
        rates ``odom`` 20, ``scan`` 20, ``scan2`` 10, ``encoders`` 20,
        ``ground_truth`` 20.
    stamp_jitter : float, default=0.002
        Standard deviation of the stamp jitter (s), clipped to a quarter of a
        period. Each topic also starts at its own random offset.
    start_time : float, default=0.0
        Stamp of the start of the run (e.g. a ROS epoch time).
    range_noise : float, default=0.01
        Standard deviation of the Gaussian range noise (m).
    dropout_rate : float, default=0.005
        Fraction of beams lost at random, half as "no return" and half as
        ``0.0`` (an error reading).
    no_return : {"inf", "max"}, default="inf"
        What a beam without return reads (nothing hit within ``range_max``,
        or a dropout): ``inf`` as REP 117 says, or ``range_max`` as some
        drivers do.
    slip : float, default=0.01
        Relative wheel slip: each wheel's encoder turns ``1 + s(t)`` times the
        rotation that the true motion needs, ``s`` a Gauss-Markov process of
        this standard deviation. ``slip=0``: the encoders follow the motion
        exactly (up to the tick resolution).
    slip_time : float, default=1.0
        Correlation time of the slip (s).
    odom_scale_error : float, default=0.005
        Relative calibration error of the driver's wheel radius and of its
        wheel base, drawn once per run: the ``odom`` topic integrates the
        (slipping) encoders with these wrong constants, so it drifts.
    front_laser_mount, rear_laser_mount : tuple of 3 float
        Pose ``(x, y, yaw)`` of each laser in the robot frame. Defaults:
        ``(0.3, 0, 0)`` (MOnarCH's ``lrf01``) and ``(-0.3, 0, pi)``: at the
        back, facing backwards (the rear mount is not documented; this is
        the mirror image of the front).

    Returns
    -------
    recording : dict of str to pandas.DataFrame
        The topics ``odom``, ``scan``, ``scan2``, ``encoders`` and
        ``ground_truth`` of the data model, each with a float64 ``stamp``:

        - ``odom``: ``x, y, qx, qy, qz, qw`` (the driver's integrated pose)
          and ``vx, vy, wz`` (its body-frame twist, as ``nav_msgs/Odometry``);
        - ``scan``: 689 beams over 180 degrees, 0.023 to 60 m; ``scan2``: 513
          beams over 180 degrees facing backwards, 0.019 to 5.59 m. Columns
          ``range_0000 ...`` from right to left of each laser; geometry in
          ``frame.attrs`` (``angle_min=-pi/2``, ``angle_increment``,
          ``range_min``, ``range_max``). Invalid readings are ``0.0`` (a
          dropout, or closer than ``range_min``) or "no return"
          (``no_return``); every other range lies in
          ``[range_min, range_max]``;
        - ``encoders``: ``ticks_1 ... ticks_4``, cumulative int64 counts from
          0, 27592 per wheel turn, wheels numbered as in
          :class:`~seq2seq_pose.MecanumOdometry`;
        - ``ground_truth``: the true pose ``x, y, yaw`` (m, m, rad in
          (-pi, pi]).

    Raises
    ------
    TypeError
        An unknown option (the message lists the valid ones).
    sklearn.utils._param_validation.InvalidParameterError
        A parameter or option out of range (a ``ValueError``).
    ValueError
        A ``room`` whose start pose is too close to an obstacle for the
        robot, or unknown topics in ``rates``.

    Notes
    -----
    **Frame.** Poses are in the *start frame*: origin at the robot's start
    pose (the same for every trajectory), x forwards, y to the left. The
    robot stands still for the first second, so ``ground_truth``, ``odom``
    and wheel odometry of the encoders all start at ``(0, 0, 0)``. Plot the
    room in this frame with ``thesis_room().in_start_frame()``.

    **Sensors.** Each scan is instantaneous at its stamp (no motion skew);
    rays start at the laser, so the robot's own body is never seen. The
    encoders count the wheel rotation that the true motion needs, through the
    inverse of MOnarCH's forward kinematics (the pseudo-inverse of
    :func:`~seq2seq_pose._robot.monarch_wheel_matrix`, exact for Mecanum),
    times the slip. With ``slip=0``,
    :class:`~seq2seq_pose.MecanumOdometry` reproduces ``ground_truth`` up to
    its integration error (under a millimetre and 0.05 degrees after a
    minute). With the default slip its error grows like a random walk: after
    60 s (about 15 m driven) a median of 9 cm and 3 degrees, at most 2 % of
    the distance driven and 10 degrees over the 40 runs we measured. The
    ``odom`` topic adds its calibration error (``odom_scale_error``).

    **Cost.** Mostly ray casting; the run's memory is nearly all laser
    ranges, growing linearly with ``duration``.

    Examples
    --------
    >>> from seq2seq_pose.datasets import make_monarch_run
    >>> run = make_monarch_run(duration=10.0, random_state=0)
    >>> list(run)
    ['odom', 'scan', 'scan2', 'encoders', 'ground_truth']
    >>> run["scan"].shape, run["scan2"].shape
    ((200, 690), (100, 514))
    >>> run["ground_truth"].iloc[0].round(6).tolist()[1:]
    [0.0, 0.0, 0.0]
    >>> make_monarch_run(duration=10.0, speed=2)
    Traceback (most recent call last):
    ...
    TypeError: make_monarch_run() got unknown option(s) ['speed']; valid options: ...
    """
    opts = _check_options(options)
    seed = _entropy(random_state)
    index = TRAJECTORIES.index(trajectory)

    def stream(name: str) -> np.random.Generator:
        key = (index, _STREAMS.index(name))
        return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))

    stamps = _all_stamps(duration, opts, stream("stamps"))
    room = opts["room"].in_start_frame()
    t_end = max(float(t[-1]) for t in stamps.values()) + 0.1
    traj = plan_trajectory(
        room, trajectory, t_end, stream("trajectory"), opts["limits"]
    )
    wheels = _wheel_rates(traj, opts["slip"], opts["slip_time"], stream("encoders"))
    start = opts["start_time"]
    frames = {
        "odom": _odom(traj, wheels, stamps["odom"], opts, stream("odom")),
        "scan": _laser(traj, room, stamps["scan"], "scan", opts, stream("scan")),
        "scan2": _laser(traj, room, stamps["scan2"], "scan2", opts, stream("scan2")),
        "encoders": _encoders(traj, wheels, stamps["encoders"]),
        "ground_truth": _ground_truth(traj, stamps["ground_truth"]),
    }
    if start:
        for frame in frames.values():
            frame[STAMP] = frame[STAMP] + start
    return frames


# -- options and seeds ---------------------------------------------------------


def _check_options(options: dict) -> dict:
    unknown = sorted(set(options) - set(_DEFAULTS))
    if unknown:
        raise TypeError(
            f"make_monarch_run() got unknown option(s) {unknown}; valid options: "
            f"{', '.join(_DEFAULTS)}"
        )
    opts = {**_DEFAULTS, **options}
    validate_parameter_constraints(_OPTION_CONSTRAINTS, opts, "make_monarch_run")
    opts["room"] = thesis_room() if opts["room"] is None else opts["room"]
    opts["rates"] = _check_rates(opts["rates"])
    for name in ("front_laser_mount", "rear_laser_mount"):
        opts[name] = _check_mount(opts[name], name)
    limits = MotionLimits(
        **{k: float(opts[k]) for k in MotionLimits.__dataclass_fields__}
    )
    _check_start(opts["room"], limits)
    opts["limits"] = limits
    return opts


def _check_rates(rates) -> dict[str, float]:
    rates = dict(rates or {})
    unknown = sorted(set(rates) - set(RATES))
    if unknown:
        raise ValueError(
            f"make_monarch_run(): rates for unknown topic(s) {unknown}; the topics "
            f"are {list(RATES)}"
        )
    merged = {**RATES, **rates}
    for topic, rate in merged.items():
        if not isinstance(rate, Real) or not 0.2 <= rate <= SAMPLE_RATE:
            raise ValueError(
                f"make_monarch_run(): the rate of {topic!r} must be a number in "
                f"[0.2, {SAMPLE_RATE:g}] Hz, got {rate!r}"
            )
    return {k: float(v) for k, v in merged.items()}


def _check_mount(value, name: str) -> tuple[float, float, float]:
    mount = np.asarray(value, dtype=np.float64)
    if mount.shape != (3,) or not np.all(np.isfinite(mount)):
        raise ValueError(
            f"make_monarch_run(): {name} must be a finite (x, y, yaw), got {value!r}"
        )
    return tuple(float(v) for v in mount)


def _check_start(room: Room, limits: MotionLimits) -> None:
    gap = float(room.clearance([room.start[:2]])[0])
    if gap < limits.required_clearance:
        raise ValueError(
            f"make_monarch_run(): the start pose of room {room.name!r} is "
            f"{gap:.3f} m from the nearest wall or obstacle; the robot needs "
            f"robot_radius + safety_margin = {limits.required_clearance:.3f} m"
        )


def _entropy(random_state) -> list[int]:
    """Entropy for the run's streams from any scikit-learn style seed."""
    if isinstance(random_state, np.random.Generator):
        return [int(v) for v in random_state.integers(2**32, size=4)]
    rng = check_random_state(random_state)
    return [int(v) for v in rng.randint(2**32, size=4, dtype=np.uint64)]


# -- stamps and the motion -----------------------------------------------------


def _stamps(rate: float, duration: float, jitter: float, rng) -> np.ndarray:
    """``round(duration * rate)`` stamps (s from the start of the run)."""
    n = max(2, int(round(duration * rate)))
    period = 1.0 / rate
    offset = rng.uniform(0.3, 1.0) * period  # > the largest negative jitter
    noise = np.clip(rng.normal(0.0, jitter, n), -period / 4, period / 4)
    return offset + period * np.arange(n) + noise


def _all_stamps(duration: float, opts: dict, rng) -> dict[str, np.ndarray]:
    return {
        topic: _stamps(opts["rates"][topic], duration, opts["stamp_jitter"], rng)
        for topic in TOPICS
    }


def _wheel_rates(traj: Trajectory, slip: float, slip_time: float, rng) -> np.ndarray:
    """Encoder wheel speeds (rad/s), shape (n_samples, 4): the motion's, slipping.

    The inverse kinematics is the pseudo-inverse of the 3x4 wheel matrix:
    exact for Mecanum wheels, whose fourth wheel combination (1, -1, 1, -1)
    does not move the robot.
    """
    inverse = np.linalg.pinv(monarch_wheel_matrix()) / WHEEL_RADIUS
    omega = traj.body_twist() @ inverse.T
    if slip == 0:
        return omega
    # Gauss-Markov (discrete Ornstein-Uhlenbeck) slip, stationary from the start.
    a = np.exp(-1.0 / (SAMPLE_RATE * slip_time))
    shocks = rng.normal(0.0, slip * np.sqrt(1 - a * a), omega.shape)
    shocks[0] = rng.normal(0.0, slip, 4)
    return omega * (1.0 + lfilter([1.0], [1.0, -a], shocks, axis=0))


def _cumulative(rates: np.ndarray) -> np.ndarray:
    """Trapezoidal integral of ``rates`` over the samples, starting at 0."""
    steps = 0.5 * (rates[1:] + rates[:-1]) / SAMPLE_RATE
    return np.vstack([np.zeros((1, rates.shape[1])), np.cumsum(steps, axis=0)])


def _interp_columns(times: np.ndarray, grid: np.ndarray, values: np.ndarray):
    return np.column_stack([np.interp(times, grid, v) for v in values.T])


# -- topics --------------------------------------------------------------------


def _frame(stamps: np.ndarray, columns: dict) -> pd.DataFrame:
    return pd.DataFrame({STAMP: np.asarray(stamps, dtype=np.float64), **columns})


def _ground_truth(traj: Trajectory, stamps: np.ndarray) -> pd.DataFrame:
    x, y, yaw = traj.at(stamps).T
    return _frame(stamps, {"x": x, "y": y, "yaw": wrap_angle(yaw)})


def _encoders(traj: Trajectory, wheels: np.ndarray, stamps: np.ndarray):
    angle = _interp_columns(stamps, traj.t, _cumulative(wheels))
    ticks = np.rint(angle * (TICKS_PER_REV / (2 * np.pi))).astype(np.int64)
    return _frame(stamps, dict(zip(ENCODER_FIELDS, ticks.T)))


def _odom(traj: Trajectory, wheels: np.ndarray, stamps: np.ndarray, opts, rng):
    """The driver's odometry: the encoders integrated with miscalibrated constants."""
    error = opts["odom_scale_error"]
    radius, base = WHEEL_RADIUS * (1 + rng.normal(0, error)), 1 + rng.normal(0, error)
    matrix = monarch_wheel_matrix(LX * base, LY * base)
    twist = wheel_velocities_to_twist(wheels, radius, matrix)
    steps = np.diff(_cumulative(twist), axis=0)  # body increments per sample
    poses = integrate_body_increments(*steps.T, method="midpoint")
    x, y, yaw = _interp_columns(stamps, traj.t, poses).T
    vx, vy, wz = _interp_columns(stamps, traj.t, twist).T
    qx, qy, qz, qw = yaw_to_quat(wrap_angle(yaw))
    columns = {"x": x, "y": y, "qx": qx, "qy": qy, "qz": qz, "qw": qw}
    return _frame(stamps, {**columns, "vx": vx, "vy": vy, "wz": wz})


def _laser(traj, room: Room, stamps, topic: str, opts, rng) -> pd.DataFrame:
    spec = LASERS[topic]
    mx, my, myaw = opts[spec.mount_option]
    poses = traj.at(stamps)
    yaw = poses[:, 2]
    origins = compose(poses, [mx, my, myaw])[:, :2]  # the laser's position
    geometry = {
        "angle_min": -spec.fov / 2,
        "angle_increment": spec.fov / (spec.n_beams - 1),
        "range_min": spec.range_min,
        "range_max": spec.range_max,
    }
    ranges = cast_rays(
        origins,
        yaw + myaw,
        room.segments(),
        angle_min=geometry["angle_min"],
        angle_increment=geometry["angle_increment"],
        n_beams=spec.n_beams,
    )
    ranges = _corrupt(ranges, spec, opts, rng)
    frame = pd.DataFrame(
        np.column_stack([stamps, ranges]),
        columns=[STAMP, *(range_field(i) for i in range(spec.n_beams))],
        copy=False,  # a fresh array: no need for pandas' defensive copy
    )
    frame.attrs.update(geometry)
    # The laser's pose in the base frame (x, y, yaw), for scan matching.
    frame.attrs["mount"] = (float(mx), float(my), float(myaw))
    return frame


def _corrupt(ranges: np.ndarray, spec: _LaserSpec, opts, rng) -> np.ndarray:
    """Range noise, range limits and dropouts, in place."""
    no_return = np.inf if opts["no_return"] == "inf" else spec.range_max
    if opts["range_noise"] > 0:
        ranges += opts["range_noise"] * rng.standard_normal(ranges.shape)
    ranges[ranges > spec.range_max] = no_return
    ranges[ranges < spec.range_min] = 0.0
    flat = ranges.reshape(-1)
    n_lost = rng.binomial(flat.size, opts["dropout_rate"])
    lost = rng.choice(flat.size, size=n_lost, replace=False)
    flat[lost[: n_lost // 2]] = no_return
    flat[lost[n_lost // 2 :]] = 0.0
    return ranges
