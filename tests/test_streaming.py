"""StreamingPoseEstimator: message-by-message poses equal the offline causal ones."""

import copy
import warnings

import numpy as np
import pytest
import torch
from conftest import tiny_joint
from sklearn.exceptions import NotFittedError

from seq2seq_pose import (
    ConfigError,
    DataWarning,
    PoseModel,
    RecordingError,
    StreamingPoseEstimator,
    SyncTopics,
)
from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.pipelines import make_orientation_pipeline, make_position_pipeline
from seq2seq_pose.recording import LASER_ATTRS


def tiny_model(causal=True):
    return PoseModel(
        sync=SyncTopics(method="previous"),
        orientation=make_orientation_pipeline(
            model__estimator__max_epochs=1, model__causal=causal
        ),
        position=make_position_pipeline(
            model__estimator__max_epochs=1,
            model__estimator__hidden_size=8,
            model__estimator__embedding_dim=4,
            model__causal=causal,
        ),
        ground_truth="ground_truth",
    )


def messages(model, recording):
    """The input messages of ``recording`` merged by stamp, as a node gets them:
    ``(topic, stamp, fields)``, a reference message after others of its stamp."""
    out = []
    for topic in model.inputs_:
        frame = recording[topic]
        geometry = {k: frame.attrs[k] for k in LASER_ATTRS if k in frame.attrs}
        fields = [c for c in frame.columns if c != "stamp"]
        values = frame[fields].to_numpy()
        for stamp, row in zip(frame["stamp"].to_numpy(), values, strict=True):
            last = topic == model.sync_.reference
            out.append((stamp, last, topic, {**dict(zip(fields, row)), **geometry}))
    out.sort(key=lambda m: (m[0], m[1]))
    return [(topic, stamp, fields) for stamp, _, topic, fields in out]


def stream(estimator, msgs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)  # tokenizer clipping
        poses = [estimator.push(*m) for m in msgs]
    return np.array([p for p in poses if p is not None])


@pytest.fixture(scope="module", autouse=True)
def one_torch_thread():
    # One row at a time: threads only contend (10x slower on 2 busy cores).
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def run():
    return make_monarch_run(12.0, "train", random_state=0)


@pytest.fixture(scope="module")
def fitted(run):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        return tiny_model().fit(run)


@pytest.fixture(scope="module")
def msgs(fitted, run):
    return messages(fitted, run)


@pytest.fixture(scope="module")
def online(fitted, msgs):
    estimator = StreamingPoseEstimator(fitted)
    return estimator, stream(estimator, msgs)


def test_streaming_equals_offline_causal_predict(fitted, run, online):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        offline = fitted.predict(run).to_numpy()
    estimator, poses = online
    # 120 rows > history_min_ = 90: the ring buffers have wrapped around.
    assert len(offline) > estimator.history_min_
    assert poses.shape == offline.shape
    np.testing.assert_allclose(poses, offline, rtol=1e-9, atol=1e-9)
    assert estimator.n_poses_ == len(offline)
    assert estimator.n_data_warnings_ > 0  # counted, not shown at every row


def test_the_thesis_pipelines_stream_through_the_numpy_row_path(online):
    # Every preprocessing step of both default pipelines (the orientation's
    # beam weights too) compiles to numpy: none falls back to pandas per row.
    estimator, _ = online
    for branch in estimator._branches:
        assert branch.path is not None, branch.name
        assert branch.n_checked > 0


def test_streaming_a_joint_pose_model(run, msgs):
    """One estimator for x, y and yaw (PoseModel(pose=...)) streams too."""
    pose = tiny_joint(model__causal=True)
    model = PoseModel(
        sync=SyncTopics(method="previous"), pose=pose, ground_truth="ground_truth"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        model.fit(run)
        offline = model.predict(run).to_numpy()
    poses = stream(StreamingPoseEstimator(model), msgs)
    np.testing.assert_allclose(poses, offline, rtol=1e-9, atol=1e-9)


def test_buffers_stay_bounded_and_reset_restarts(fitted, msgs, online):
    estimator, poses = online
    assert estimator.history_min_ == 25 + 65  # the position filter windows
    assert estimator.n_buffered == estimator.history_min_
    estimator = copy.deepcopy(estimator).reset()
    assert estimator.n_buffered == 0 and estimator.n_poses_ == 0
    again = stream(estimator, msgs[:150])
    np.testing.assert_allclose(again, poses[: len(again)])
    longer = StreamingPoseEstimator(fitted, history=100)
    stream(longer, msgs)
    assert longer.n_buffered == 100
    with pytest.raises(ConfigError, match="history=10 rows is too short.*>= 90"):
        StreamingPoseEstimator(fitted, history=10)


def test_reference_waits_for_every_topic(fitted, msgs):
    estimator = StreamingPoseEstimator(fitted)
    scan2 = next(m for m in msgs if m[0] == "scan2")
    assert estimator.push(*scan2) is None
    assert sum(estimator.n_skipped_.values()) == 1 and estimator.n_poses_ == 0


def test_a_model_synchronized_on_later_messages_waits_for_them(fitted, run, msgs):
    """SyncTopics(method="next"), the thesis preset's: a scan2 pose comes once
    every other topic has a message at or after its stamp (a bounded wait)."""
    model = copy.deepcopy(fitted)
    model.sync_.set_params(method="next")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        offline = model.predict(run).to_numpy()
        estimator = StreamingPoseEstimator(model)
        poses, waited = [], 0
        for msg in msgs:
            released = estimator.update(*msg)
            waited += msg[0] == "scan2" and not released
            poses += [p[:4] for p in released]
    assert waited > 0 and estimator.n_pending <= 1
    np.testing.assert_allclose(np.array(poses), offline, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize(
    "change, match",
    [
        ({"position_": {"model__causal": False}}, "position_ .*causal=False"),
        ({"orientation_": {"model__causal": False}}, "orientation_ .*causal=False"),
    ],
)
def test_refuses_non_causal_models(fitted, change, match):
    # A copy of the fitted model, switched to what the offline fit would give.
    model = copy.deepcopy(fitted)
    for attribute, params in change.items():
        getattr(model, attribute).set_params(**params)
    with pytest.raises(ConfigError, match=match):
        StreamingPoseEstimator(model)


def test_refuses_an_unfitted_model():
    with pytest.raises(NotFittedError):
        StreamingPoseEstimator(tiny_model())


def test_out_of_order_message_is_dropped_with_a_count(fitted, msgs):
    estimator = StreamingPoseEstimator(fitted)
    odom = [m for m in msgs if m[0] == "odom"]
    estimator.push(*odom[1])
    with pytest.warns(DataWarning, match="topic 'odom' at stamp .* not after"):
        assert estimator.push(*odom[0]) is None
    with pytest.warns(DataWarning, match="2 dropped"):
        estimator.push(*odom[1])  # a duplicate stamp too
    assert estimator.n_dropped_ == {"odom": 2, "scan": 0, "scan2": 0}


def test_bad_messages_are_clear_errors(fitted, msgs):
    estimator = StreamingPoseEstimator(fitted)
    with pytest.raises(RecordingError, match="unknown topic 'imu'.*'odom'"):
        estimator.push("imu", 0.0, {})
    with pytest.raises(RecordingError, match="'odom' lacks 1 field.*'wz'"):
        estimator.push("odom", 0.0, dict.fromkeys(estimator.fields_["odom"][:-1], 0.0))
    with pytest.raises(RecordingError, match="must have 9 values"):
        estimator.push("odom", 0.0, [0.0] * 3)
    with pytest.raises(RecordingError, match="finite"):
        estimator.push("odom", float("nan"), [0.0] * 9)
    # a laser topic without its geometry cannot be synchronized
    for topic, stamp, fields in msgs:
        plain = {k: v for k, v in fields.items() if k not in LASER_ATTRS}
        if topic == "scan2":
            with pytest.raises(RecordingError, match="no laser geometry"):
                estimator.push(topic, stamp, plain)
            break
        estimator.push(topic, stamp, plain)


def test_rows_in_field_order_equal_dicts(fitted, msgs):
    by_dict = StreamingPoseEstimator(fitted)
    by_row = StreamingPoseEstimator(fitted)
    geometry_given = set()
    warnings.simplefilter("ignore", DataWarning)  # (the test restores filters)
    for topic, stamp, fields in msgs[:120]:
        a = by_dict.push(topic, stamp, fields)
        if topic in fitted.sync_.laser_topics_ and topic not in geometry_given:
            geometry_given.add(topic)
            b = by_row.push(topic, stamp, fields)  # geometry once, from a dict
        else:
            b = by_row.push(topic, stamp, [fields[f] for f in by_row.fields_[topic]])
        assert a == b


# -- the recommended model (PoseTracker) ---------------------------------------
@pytest.fixture(scope="module")
def best(run):
    from seq2seq_pose import make_model

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        model = make_model(run, preset="best").set_params(
            pose__candidates=["scan matching"]
        )
        return model.fit(run)


@pytest.mark.parametrize("scan_first", [False, True])
def test_the_recommended_model_streams_as_it_predicts(best, run, scan_first):
    """``SyncTopics(method="linear")``: the odometry interpolated at each scan
    stamp, so a scan waits for the first odometry message at or after it."""
    start = (0.5, -1.0, 0.2)
    offline = best.predict(run, start=start)
    estimator = StreamingPoseEstimator(best, start=start)
    assert estimator.odometry_ == "odom" and estimator.history_min_ == 1
    msgs = messages(best, run)
    if scan_first:  # scans pushed before the odometry of their stamp
        msgs = sorted(msgs, key=lambda m: (m[1], m[0] == "odom"))
    poses = [p for msg in msgs for p in estimator.update(*msg)]
    assert len(poses) == len(offline)
    online = np.array([p[:4] for p in poses])
    np.testing.assert_allclose(online[:, 0], offline["stamp"], rtol=0, atol=0)
    np.testing.assert_allclose(online[:, 1:3], offline[["x", "y"]], atol=1e-6)
    np.testing.assert_allclose(online[:, 3], offline["yaw"], atol=1e-6)
    assert poses[0].odometry.shape == (3,)
    assert all(p.covariance is None or p.covariance.shape == (3, 3) for p in poses)


def test_the_recommended_model_restarts_from_a_new_start(best, run):
    msgs = messages(best, run)
    estimator = StreamingPoseEstimator(best)
    first = [p for msg in msgs[:40] for p in estimator.update(*msg)]
    # no start: the odometry's first pose, as PoseTracker.predict(start=None)
    assert first[0][1:3] == pytest.approx(tuple(first[0].odometry[:2]))
    estimator.reset(start=(3.0, 4.0, 0.5))
    again = [p for msg in msgs[40:] for p in estimator.update(*msg)]
    assert again[0][1:4] == pytest.approx((3.0, 4.0, 0.5))
    assert estimator.n_poses_ == len(again)
    with pytest.raises(ConfigError, match="start pose must be 3 finite"):
        estimator.reset(start=(0.0, float("nan"), 0.0))


def test_a_start_pose_is_refused_by_a_model_of_absolute_poses(fitted):
    with pytest.raises(ConfigError, match="absolute poses"):
        StreamingPoseEstimator(fitted, start=(0.0, 0.0, 0.0))
