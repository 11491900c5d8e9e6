"""A model file written before the subpackage layout still loads and predicts
the same: its class paths (``seq2seq_pose._sync.SyncTopics``, ...) are mapped
to today's by the table in :mod:`seq2seq_pose.persistence`."""

from pathlib import Path

import numpy as np
import pytest

from seq2seq_pose import PoseModel, load_model
from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.persistence import read_metadata

DATA = Path(__file__).parent / "data"

pytestmark = pytest.mark.filterwarnings("ignore::seq2seq_pose.DataWarning")


def test_the_saved_file_names_the_flat_class_paths():
    classes = read_metadata(DATA / "model_v1.zip")["classes"]
    assert read_metadata(DATA / "model_v1.zip")["format_version"] == 1
    assert "seq2seq_pose._sync.SyncTopics" in classes


def test_a_version_1_model_file_predicts_bit_identically():
    model = load_model(DATA / "model_v1.zip")
    assert isinstance(model, PoseModel)
    poses = model.predict(make_monarch_run(duration=20.0, random_state=0))
    expected = np.load(DATA / "model_v1_poses.npy")
    np.testing.assert_array_equal(poses.to_numpy(), expected)
