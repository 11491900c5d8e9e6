"""The thesis robot simulator: data model, motion, sensors, errors."""

import warnings

import numpy as np
import pandas as pd
import pytest

from seq2seq_pose._angles import angle_difference, quat_to_yaw
from seq2seq_pose.datasets import Room, make_monarch_run, thesis_room
from seq2seq_pose.datasets._raycast import cast_rays
from seq2seq_pose.datasets._simulator import LASERS, RATES, TOPICS
from seq2seq_pose.datasets._trajectory import TRAJECTORIES
from seq2seq_pose.exceptions import DataWarning
from seq2seq_pose.recording import (
    ENCODER_FIELDS,
    GROUND_TRUTH_FIELDS,
    LASER_ATTRS,
    ODOM_FIELDS,
    STAMP,
    check_recording,
    range_field,
)

CLEAN = {"range_noise": 0.0, "dropout_rate": 0.0, "slip": 0.0, "odom_scale_error": 0.0}


@pytest.fixture(scope="module")
def run():
    return make_monarch_run(30.0, "train", random_state=0)


@pytest.fixture(scope="module")
def clean_run():
    return make_monarch_run(60.0, "train", random_state=0, **CLEAN)


@pytest.fixture(scope="module")
def long_runs():
    """Two minutes of every kind, seed 0: the statistics of the motion."""
    return {k: make_monarch_run(120.0, k, random_state=0) for k in TRAJECTORIES}


def room_in_world():
    return thesis_room().in_start_frame()


def xy(frame):
    return frame[["x", "y"]].to_numpy()


def truth_at(truth, stamps):
    """Ground truth interpolated at ``stamps`` inside its own stamp range."""
    inside = (stamps >= truth[STAMP].iloc[0]) & (stamps <= truth[STAMP].iloc[-1])
    at = {f: np.interp(stamps, truth[STAMP], truth[f]) for f in ("x", "y")}
    at["yaw"] = np.interp(stamps, truth[STAMP], np.unwrap(truth["yaw"]))
    return inside, at


# -- the data model --------------------------------------------------------------


def test_topics_follow_the_data_model(run):
    assert list(run) == list(TOPICS)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        checked = check_recording(run, require=TOPICS)
    for topic, frame in run.items():
        assert checked[topic] is frame  # already clean: sorted, unique stamps
        assert frame[STAMP].dtype == np.float64
    assert list(run["odom"].columns) == [STAMP, *ODOM_FIELDS]
    assert list(run["encoders"].columns) == [STAMP, *ENCODER_FIELDS]
    assert list(run["ground_truth"].columns) == [STAMP, *GROUND_TRUTH_FIELDS]
    assert (run["encoders"][list(ENCODER_FIELDS)].dtypes == np.int64).all()
    for topic, spec in LASERS.items():
        frame = run[topic]
        assert list(frame.columns) == [STAMP, *map(range_field, range(spec.n_beams))]
        assert set(LASER_ATTRS) <= set(frame.attrs)
        assert frame.attrs["angle_min"] == pytest.approx(-np.pi / 2)
        last = (
            frame.attrs["angle_min"]
            + (spec.n_beams - 1) * frame.attrs["angle_increment"]
        )
        assert last == pytest.approx(np.pi / 2)
    assert run["scan"].shape[1] - 1 == 689 and run["scan2"].shape[1] - 1 == 513
    assert run["scan"].attrs["range_max"] == 60.0
    assert run["scan2"].attrs["range_min"] == 0.019


def test_rates_offsets_and_jitter(run):
    firsts = []
    for topic, frame in run.items():
        rate = RATES[topic]
        assert len(frame) == round(30.0 * rate)
        period = np.diff(frame[STAMP])
        assert np.all(period > 0)
        assert np.median(period) == pytest.approx(1 / rate, abs=1e-3)
        assert 1e-3 < period.std() < 5e-3  # a few ms of jitter
        firsts.append(frame[STAMP].iloc[0])
    assert len(set(np.round(firsts, 6))) == len(TOPICS)  # an offset per topic
    assert 0 < min(firsts) and max(firsts) < 0.1 + 0.025  # offset + jitter


def test_rates_and_start_time_options():
    run = make_monarch_run(10.0, random_state=0, rates={"scan2": 5}, start_time=1e9)
    assert len(run["scan2"]) == 50 and len(run["scan"]) == 200
    assert run["odom"][STAMP].iloc[0] == pytest.approx(1e9, abs=0.1)


def test_starts_at_rest_at_the_origin(run):
    first = {topic: frame.iloc[0] for topic, frame in run.items()}
    assert first["ground_truth"][["x", "y", "yaw"]].tolist() == pytest.approx([0] * 3)
    assert first["odom"][["x", "y", "qz", "vx", "wz"]].tolist() == pytest.approx(
        [0] * 5
    )
    assert first["odom"]["qw"] == pytest.approx(1.0)
    assert first["encoders"][list(ENCODER_FIELDS)].tolist() == [0, 0, 0, 0]


# -- seeds -----------------------------------------------------------------------


def test_deterministic_for_a_seed():
    a = make_monarch_run(10.0, "test", random_state=7)
    b = make_monarch_run(10.0, "test", random_state=7)
    for topic in TOPICS:
        pd.testing.assert_frame_equal(a[topic], b[topic])
        assert a[topic].attrs == b[topic].attrs
    c = make_monarch_run(10.0, "test", random_state=np.random.RandomState(7))
    d = make_monarch_run(10.0, "test", random_state=np.random.RandomState(7))
    pd.testing.assert_frame_equal(c["scan"], d["scan"])


def test_generator_seeds_are_accepted():
    a = make_monarch_run(10.0, random_state=np.random.default_rng(3))
    b = make_monarch_run(10.0, random_state=np.random.default_rng(3))
    pd.testing.assert_frame_equal(a["ground_truth"], b["ground_truth"])


def test_seeds_give_different_paths():
    a = make_monarch_run(20.0, random_state=1)["ground_truth"]
    b = make_monarch_run(20.0, random_state=2)["ground_truth"]
    assert np.abs(xy(a) - xy(b)).max() > 0.3


def test_noise_options_leave_the_path_alone():
    a = make_monarch_run(10.0, random_state=1)["ground_truth"]
    b = make_monarch_run(10.0, random_state=1, range_noise=0.05, slip=0.1)
    pd.testing.assert_frame_equal(a, b["ground_truth"])


def test_train_and_test_differ_from_the_same_start():
    train = make_monarch_run(30.0, "train", random_state=0)["ground_truth"]
    test = make_monarch_run(30.0, "test", random_state=0)["ground_truth"]
    assert xy(train)[0] == pytest.approx([0, 0]) and xy(test)[0] == pytest.approx(
        [0, 0]
    )
    assert np.abs(xy(train) - xy(test)).max() > 0.5


# -- motion ----------------------------------------------------------------------


@pytest.mark.parametrize("kind", TRAJECTORIES)
def test_paths_are_collision_free_and_within_limits(kind, long_runs):
    truth = long_runs[kind]["ground_truth"]
    gap = room_in_world().clearance(xy(truth))
    assert gap.min() >= 0.3  # the robot footprint never touches an obstacle
    dt = np.diff(truth[STAMP].to_numpy())
    velocity = np.diff(xy(truth), axis=0) / dt[:, None]
    assert np.hypot(*velocity.T).max() <= 1.0
    accel = np.diff(velocity, axis=0) / (0.5 * (dt[1:] + dt[:-1]))[:, None]
    assert np.hypot(*accel.T).max() < 0.5 * 1.25  # stamp jitter blurs the estimate
    turn_rate = np.diff(np.unwrap(truth["yaw"])) / dt
    assert np.abs(turn_rate).max() < 1.2 * 1.05


def test_max_speed_option_and_other_seeds():
    for seed in (11, 12):
        truth = make_monarch_run(40.0, "random", random_state=seed, max_speed=0.4)[
            "ground_truth"
        ]
        speed = np.hypot(*np.diff(xy(truth), axis=0).T) / np.diff(truth[STAMP])
        assert speed.max() <= 0.4
        assert room_in_world().clearance(xy(truth)).min() >= 0.3


def body_velocity(truth):
    dt = np.diff(truth[STAMP].to_numpy())
    vx, vy = (np.diff(truth[f].to_numpy()) / dt for f in ("x", "y"))
    yaw = np.unwrap(truth["yaw"])
    wz = np.diff(yaw) / dt
    c, s = np.cos(yaw[:-1] + 0.5 * wz * dt), np.sin(yaw[:-1] + 0.5 * wz * dt)
    return c * vx + s * vy, c * vy - s * vx, wz


def test_motion_mixes_strafing_turns_in_place_and_curves(long_runs):
    truth = long_runs["train"]["ground_truth"]
    forward, lateral, wz = body_velocity(truth)
    speed = np.hypot(forward, lateral)
    assert np.mean(np.abs(lateral) > 0.15) > 0.05  # strafing
    assert np.mean((speed < 0.02) & (np.abs(wz) > 0.3)) > 0.02  # turns in place
    assert np.mean((speed > 0.15) & (np.abs(wz) > 0.2)) > 0.05  # curves
    assert speed.max() > 0.5


@pytest.mark.parametrize("kind", ["train", "test", "loop"])
def test_tours_circle_the_cube_across_the_yaw_wrap(kind, long_runs):
    truth = long_runs[kind]["ground_truth"]
    jumps = np.abs(np.diff(truth["yaw"])) > np.pi
    assert jumps.sum() >= 2  # crosses +-180 degrees, the thesis's difficulty
    cube = room_in_world().obstacles["cube"].mean(axis=0)
    rel = xy(truth) - cube
    angle = np.arctan2(rel[:, 1], rel[:, 0])
    sectors = np.unique(np.floor((angle + np.pi) / (np.pi / 2)).astype(int) % 4)
    assert sectors.tolist() == [0, 1, 2, 3]  # all around the cube


# -- sensors ---------------------------------------------------------------------


def test_laser_beams_see_the_known_walls_at_the_start(clean_run):
    room = thesis_room()
    x0, y0, _ = room.start
    cube_x = room.obstacles["cube"][:, 0].min()
    cabinet_y = room.obstacles["cabinet"][:, 1].max()
    front, rear = clean_run["scan"].iloc[0], clean_run["scan2"].iloc[0]
    # Front laser 0.3 m ahead; beams from its right (-90 deg) to its left.
    assert front[range_field(344)] == pytest.approx(cube_x - x0 - 0.3)
    assert front[range_field(688)] == pytest.approx(2.9 - y0)
    assert front[range_field(0)] == pytest.approx(y0 - cabinet_y)
    # Rear laser 0.3 m behind, facing backwards: its centre beam hits the wall.
    assert rear[range_field(256)] == pytest.approx(x0 - 0.3)
    assert rear[range_field(0)] == pytest.approx(2.9 - y0)  # its right is our left


def test_noisy_beams_stay_near_the_geometry(run, clean_run):
    exact = clean_run["scan"].iloc[0].to_numpy()[1:]
    noisy = run["scan"].iloc[0].to_numpy()[1:]
    valid = np.isfinite(noisy) & (noisy > 0)
    error = noisy[valid] - exact[valid]
    assert 0.005 < error.std() < 0.02 and np.abs(error).max() < 0.06


@pytest.mark.parametrize("topic", ["scan", "scan2"])
def test_ranges_are_valid_except_dropouts(run, topic):
    frame = run[topic]
    ranges = frame.drop(columns=STAMP).to_numpy()
    lost = (ranges == 0) | np.isposinf(ranges)
    assert not np.isnan(ranges).any() and not np.isneginf(ranges).any()
    good = ranges[~lost]
    assert good.min() >= frame.attrs["range_min"]
    assert good.max() <= frame.attrs["range_max"]
    assert 0.001 < np.mean(ranges == 0) < 0.01  # half the dropouts (0.5 %)
    assert 0.003 < np.mean(lost) < 0.01


def test_rear_laser_range_limit_and_no_return_option():
    # A 9 m hall, the robot near its far end: the wall behind is 7.7 m away
    # from the rear laser, beyond its 5.59 m.
    hall = Room([[0, 0], [9, 0], [9, 3], [0, 3]], start=(8.0, 1.5, 0.0))
    options = {"room": hall, "random_state": 0, "dropout_rate": 0.01}
    rear = make_monarch_run(10.0, **options)["scan2"].drop(columns=STAMP).to_numpy()
    assert np.isposinf(rear[0, 256])
    rear_max = make_monarch_run(10.0, no_return="max", **options)["scan2"]
    rear_max = rear_max.drop(columns=STAMP).to_numpy()
    assert rear_max[0, 256] == 5.59 and not np.isinf(rear_max).any()
    assert np.array_equal(rear_max == 5.59, np.isposinf(rear))  # dropouts too


def test_caster_matches_a_brute_force_reference():
    room = thesis_room()
    rng = np.random.default_rng(5)
    points = rng.uniform((0, 0), (5.3, 2.9), size=(600, 2))
    points = points[room.clearance(points) > 0.01][:200]
    headings = rng.uniform(-np.pi, np.pi, len(points))
    segments = room.segments()
    for angle_min, n_beams, fov in ((-np.pi / 2, 689, np.pi), (-2.09, 683, 4.18)):
        inc = fov / (n_beams - 1)
        fast = cast_rays(
            points,
            headings,
            segments,
            angle_min=angle_min,
            angle_increment=inc,
            n_beams=n_beams,
        )
        angles = headings[:, None] + angle_min + inc * np.arange(n_beams)
        slow = _brute_force(points, angles, segments)
        np.testing.assert_allclose(fast, slow, rtol=1e-9)


def _brute_force(points, angles, segments):
    dx, dy = np.cos(angles), np.sin(angles)
    out = np.full(angles.shape, np.inf)
    for x0, y0, x1, y1 in segments:
        ex, ey = x1 - x0, y1 - y0
        wx, wy = x0 - points[:, :1], y0 - points[:, 1:]
        with np.errstate(divide="ignore", invalid="ignore"):
            denom = dx * ey - dy * ex
            t = (wx * ey - wy * ex) / denom
            u = (wx * dy - wy * dx) / denom
        hit = (t > 0) & (u >= 0) & (u <= 1)
        out = np.minimum(out, np.where(hit, t, np.inf))
    return out


def test_odometry_without_errors_is_the_truth(clean_run):
    odom, truth = clean_run["odom"], clean_run["ground_truth"]
    inside, at = truth_at(truth, odom[STAMP].to_numpy())
    error = np.hypot(odom["x"] - at["x"], odom["y"] - at["y"])[inside]
    assert error.max() < 2e-3
    yaw = quat_to_yaw(odom["qx"], odom["qy"], odom["qz"], odom["qw"])
    assert np.abs(angle_difference(yaw, at["yaw"])[inside]).max() < 1e-3


def test_default_odometry_drifts(run):
    odom, truth = run["odom"], run["ground_truth"]
    inside, at = truth_at(truth, odom[STAMP].to_numpy())
    error = np.hypot(odom["x"] - at["x"], odom["y"] - at["y"])[inside]
    assert 0.005 < error.max() < 0.5
    assert error[-20:].mean() > error[:20].mean()  # it accumulates


def test_odometry_twist_is_in_the_body_frame(clean_run):
    odom, truth = clean_run["odom"], clean_run["ground_truth"]
    forward, lateral, wz = body_velocity(truth)
    mid = 0.5 * (truth[STAMP].to_numpy()[1:] + truth[STAMP].to_numpy()[:-1])
    for field, ref in (("vx", forward), ("vy", lateral), ("wz", wz)):
        got = np.interp(mid, odom[STAMP], odom[field])
        assert np.abs(got - ref).max() < 0.05, field


# -- encoders and wheel odometry --------------------------------------------------


def _wheel_odometry_error(recording):
    odometry = pytest.importorskip("seq2seq_pose.odometry._kinematics").MecanumOdometry
    poses = odometry().fit_transform(recording["encoders"])
    truth = recording["ground_truth"]
    assert poses[["x", "y", "yaw"]].iloc[0].tolist() == [0.0, 0.0, 0.0]
    inside, at = truth_at(truth, poses[STAMP].to_numpy())
    position = np.hypot(poses["x"] - at["x"], poses["y"] - at["y"])[inside]
    yaw = np.degrees(np.abs(angle_difference(poses["yaw"], at["yaw"])))[inside]
    return position.max(), yaw.max()


def test_wheel_odometry_of_exact_encoders_is_the_truth(clean_run):
    position, yaw = _wheel_odometry_error(clean_run)
    assert position < 5e-3 and yaw < 0.1


def test_wheel_odometry_error_is_the_documented_slip_bound():
    recording = make_monarch_run(60.0, "train", random_state=0)
    truth = recording["ground_truth"]
    distance = np.hypot(*np.diff(xy(truth), axis=0).T).sum()
    position, yaw = _wheel_odometry_error(recording)
    assert 1e-3 < position < 0.02 * distance  # documented: <= 2 % after 60 s
    assert yaw < 10.0


def test_encoders_count_the_inverse_kinematics(clean_run):
    from seq2seq_pose._robot import TICKS_PER_REV, WHEEL_RADIUS, monarch_wheel_matrix

    ticks = clean_run["encoders"][list(ENCODER_FIELDS)].to_numpy()
    turns = np.diff(ticks, axis=0) * (2 * np.pi / TICKS_PER_REV)
    body = WHEEL_RADIUS * turns @ monarch_wheel_matrix().T
    null = np.array([1.0, -1.0, 1.0, -1.0]) / 2  # the motion-free wheel mode
    assert np.abs(turns @ null).max() < 1e-3  # pinv: no wasted wheel motion
    dt = np.diff(clean_run["encoders"][STAMP].to_numpy())
    assert np.all(np.hypot(body[:, 0], body[:, 1]) <= 1.0 * dt + 1e-4)  # max speed
    assert np.all(np.abs(body[:, 2]) <= 1.2 * 1.05 * dt + 1e-4)  # max turn rate


# -- options and errors ------------------------------------------------------------


def test_unknown_option_lists_the_valid_ones():
    with pytest.raises(TypeError, match=r"unknown option\(s\) \['noise'\].*max_speed"):
        make_monarch_run(10.0, noise=0.1)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"duration": 1.0}, "duration"),
        ({"duration": "long"}, "duration"),
        ({"trajectory": "spiral"}, "trajectory"),
        ({"random_state": "seed"}, "random_state"),
        ({"dropout_rate": 1.5}, "dropout_rate"),
        ({"max_speed": 0.0}, "max_speed"),
        ({"no_return": "nan"}, "no_return"),
        ({"room": "thesis"}, "room"),
        ({"rates": {"lidar": 5.0}}, "lidar"),
        ({"rates": {"scan": -1.0}}, "'scan'"),
        ({"rear_laser_mount": (0.1, 0.2)}, "rear_laser_mount"),
    ],
)
def test_bad_parameters_are_rejected(kwargs, match):
    kwargs = {"duration": 10.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        make_monarch_run(**kwargs)


def test_start_pose_too_close_to_an_obstacle():
    room = Room(thesis_room().boundary, thesis_room().obstacles, start=(2.2, 1.45, 0))
    with pytest.raises(ValueError, match="start pose .* 0.200 m"):
        make_monarch_run(10.0, room=room)


def test_a_custom_room():
    room = Room(
        [[0, 0], [4, 0], [4, 3], [0, 3]],
        {"table": [[2.5, 1], [3, 1], [3, 2], [2.5, 2]]},
        start=(1.0, 1.5, np.pi / 2),
        name="office",
    )
    run = make_monarch_run(30.0, "random", random_state=0, room=room)
    truth = run["ground_truth"]
    assert room.in_start_frame().clearance(xy(truth)).min() >= 0.3
    # Start frame: the robot faces +x, so the front laser's centre beam meets
    # the wall at y = 3 (1.5 m ahead of the centre, 1.2 m of the laser).
    assert run["scan"].iloc[0][range_field(344)] == pytest.approx(1.2, abs=0.06)


# -- the room ----------------------------------------------------------------------


def test_room_normalises_orientation_and_measures_clearance():
    room = Room(
        [[0, 0], [0, 2], [2, 2], [2, 0]],  # clockwise: stored counter-clockwise
        {"box": [[0.5, 0.5], [1, 0.5], [1, 1], [0.5, 1]]},
    )
    seg = room.segments()
    mid = 0.5 * (seg[:, :2] + seg[:, 2:])
    left = mid + 1e-3 * np.column_stack(
        [-(seg[:, 3] - seg[:, 1]), seg[:, 2] - seg[:, 0]]
    )
    assert np.all(room.clearance(left) > 0)  # the free side is on the left
    assert room.clearance([[1.5, 1.5], [0.75, 0.75], [3, 3]]).tolist() == (
        pytest.approx([0.5, -0.25, -np.sqrt(2)])
    )
    with pytest.raises(AttributeError):
        room.start = (1, 1, 0)  # frozen


def test_start_frame_moves_the_start_to_the_origin():
    room = thesis_room()
    moved = room.in_start_frame()
    assert moved.start == (0.0, 0.0, 0.0)
    assert moved.bounds == pytest.approx((-0.8, -1.45, 4.5, 1.45))
    walls = Room(room.boundary, start=(1.0, 1.0, np.pi / 2))
    turned = walls.in_start_frame()
    assert turned.bounds == pytest.approx((-1.0, -4.3, 1.9, 1.0))
    ahead = walls.clearance([[1.0, 2.0]])  # 1 m ahead of the turned start
    assert ahead == pytest.approx(turned.clearance([[1.0, 0.0]]))


@pytest.mark.parametrize(
    "boundary, start, match",
    [
        ([[0, 0], [1, 0]], (0, 0, 0), "shape"),
        ([[0, 0], [1, 0], [2, 0]], (0, 0, 0), "zero area"),
        ([[0, 0], [1, 0], [np.nan, 1]], (0, 0, 0), "non-finite"),
        ([[0, 0], [1, 0], [1, 1]], (0, 0), "start"),
    ],
)
def test_room_rejects_bad_geometry(boundary, start, match):
    with pytest.raises(ValueError, match=match):
        Room(boundary, start=start)
