"""The toolkit's own frames go everywhere (issue 13, items 2, 8, 10, 11)."""

import warnings

import numpy as np
import pandas as pd
import pytest

from seq2seq_pose import CmTokenizer, DataWarning, RecordingError, metrics
from seq2seq_pose._warnings import warn_if_constant
from seq2seq_pose.io import (
    pose_frame_of,
    read_bag,
    read_relations,
    read_tum,
    write_bag,
    write_tum,
)


def odom_frame(n=5):
    yaw = np.linspace(0.0, 1.0, n)
    return pd.DataFrame(
        {
            "stamp": np.arange(n) * 0.1,
            "x": np.arange(n) * 0.2,
            "y": 0.0,
            "qx": 0.0,
            "qy": 0.0,
            "qz": np.sin(yaw / 2),
            "qw": np.cos(yaw / 2),
            "vx": 0.0,
            "vy": 0.0,
            "wz": 0.0,
        }
    )


def test_pose_frame_of_an_odometry_frame_has_yaw_from_the_quaternion():
    poses = pose_frame_of(odom_frame(), "odom")
    assert list(poses.columns) == ["stamp", "x", "y", "yaw"]
    np.testing.assert_allclose(poses["yaw"], np.linspace(0.0, 1.0, 5))
    with pytest.raises(RecordingError, match="odom: needs a 'yaw' column"):
        pose_frame_of(odom_frame().drop(columns="qw"), "odom")


def test_odometry_and_pose_stamped_topics_read_as_ground_truth(tmp_path):
    odom = odom_frame()
    truth = pose_frame_of(odom)
    bag = write_bag({"odom": odom, "truth": truth}, tmp_path / "gt.bag")
    rec = read_bag(bag)
    for topic in ("odom", "truth"):  # Odometry, PoseStamped
        poses = pose_frame_of(rec[topic], topic)
        np.testing.assert_allclose(poses[["x", "y", "yaw"]], truth[["x", "y", "yaw"]])


def test_write_tum_takes_the_frames_the_toolkit_produces(tmp_path):
    predicted = pose_frame_of(odom_frame())  # what PoseModel.predict returns
    write_tum(tmp_path / "a.tum", predicted)
    write_tum(tmp_path / "b.tum", odom_frame())  # an odom frame, quaternions
    write_tum(tmp_path / "c.tum", predicted["stamp"], odom_frame())
    for name in ("a", "b", "c"):
        back = read_tum(tmp_path / f"{name}.tum")
        pd.testing.assert_frame_equal(back, predicted, atol=1e-8)
    with pytest.raises(ValueError, match="one DataFrame"):
        write_tum(tmp_path / "d.tum", [0.0, 1.0])


def test_relation_error_takes_an_odometry_frame():
    odom = odom_frame()
    poses = pose_frame_of(odom)
    rel = pd.DataFrame({"t1": [0.0], "t2": [0.4], "x": [0.8], "y": [0.0], "yaw": [1.0]})
    rel.loc[0, ["x", "y"]] = metrics_relative(poses, 0, 4)
    for err in (
        metrics.relation_error(odom, rel),
        metrics.relation_error(odom["stamp"], odom, rel),
        metrics.relation_error(poses, rel),
    ):
        assert err.count == 1 and err.trans_mean < 1e-12 and err.rot_mean < 1e-12


def metrics_relative(poses, i, j):
    dx, dy = poses.loc[j, ["x", "y"]].to_numpy() - poses.loc[i, ["x", "y"]].to_numpy()
    c, s = np.cos(poses.loc[i, "yaw"]), np.sin(poses.loc[i, "yaw"])
    return [c * dx + s * dy, -s * dx + c * dy]


def test_relation_error_on_shipped_relations_takes_a_tum_file(tmp_path):
    from importlib.resources import files

    rel = read_relations(
        files("seq2seq_pose.datasets") / "data/mit_csail/mit-csail.relations"
    )
    stamps = np.unique(np.r_[rel["t1"], rel["t2"]])
    write_tum(tmp_path / "p.tum", stamps, np.zeros((len(stamps), 3)))
    err = metrics.relation_error(read_tum(tmp_path / "p.tum"), rel)
    assert err.count == len(rel)


def test_warnings_point_at_the_callers_line_not_at_sklearn():
    from sklearn.pipeline import make_pipeline

    pipe = make_pipeline(CmTokenizer(scale=100, clip=9))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        pipe.fit_transform(np.array([[0.5], [5.0]]))
    assert caught, "the clipped value should warn"
    assert {w.filename for w in caught} == {__file__}


def test_reader_warnings_point_at_the_callers_line(tmp_path):
    (tmp_path / "run.log").write_text(
        "FLASER 1 1.0 0 0 0 0 0 0 2.0 h 2.0\nFLASER 1 1.0 0 0 0 0 0 0 1.0 h 1.0\n"
    )
    from seq2seq_pose.io import read_carmen

    with pytest.warns(DataWarning, match="backwards") as caught:
        read_carmen(tmp_path / "run.log")
    assert caught[0].filename == __file__


def test_nearly_constant_predictions_warn():
    truth = pd.DataFrame({"x": np.linspace(0, 5, 50), "y": np.sin(np.arange(50))})
    truth["yaw"] = np.linspace(-3, 3, 50)
    flat = truth.assign(x=2.5 + 1e-4 * np.arange(50), y=0.01, yaw=0.2)
    with pytest.warns(DataWarning, match="nearly constant: x spread .* m") as caught:
        assert warn_if_constant(flat, truth)
    assert "yaw spread" in str(caught[0].message)
    assert caught[0].filename == __file__
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert not warn_if_constant(truth, truth)


def test_pose_model_takes_an_odometry_topic_as_ground_truth():
    from seq2seq_pose import PoseModel

    odom = odom_frame()
    targets = PoseModel(ground_truth="truth_odom").targets({"truth_odom": odom})
    np.testing.assert_allclose(targets["yaw"], np.linspace(0.0, 1.0, 5))
