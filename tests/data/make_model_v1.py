"""Write ``model_v1.zip`` and ``model_v1_poses.npy``: a model file of format
version 1 with the class paths of the flat layout (``seq2seq_pose._sync``,
``seq2seq_pose._filters``, ...), and what it predicted when it was written.

Kept for reference only: the files in this folder must stay as they were
written, so that ``tests/test_persistence_compat.py`` checks that a model
saved before the subpackage layout still loads and predicts the same. Do not
run it again after the layout changed (it would write the new class paths).
"""

from pathlib import Path

import numpy as np

from seq2seq_pose import OdometryRelative, PoseModel, save_model
from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.pipelines import make_orientation_pipeline, make_position_pipeline

HERE = Path(__file__).parent


def main():
    run = make_monarch_run(duration=20.0, random_state=0)
    model = PoseModel(
        orientation=OdometryRelative(
            make_orientation_pipeline(
                model__estimator__max_epochs=1, model__estimator__random_state=0
            ),
            base=("odom.yaw",),
            angular="degrees",
        ),
        position=make_position_pipeline(
            model__estimator__max_epochs=1,
            model__estimator__hidden_size=8,
            model__estimator__embedding_dim=4,
            model__estimator__random_state=0,
        ),
        ground_truth="ground_truth",
    ).fit(run)
    save_model(model, HERE / "model_v1.zip")
    poses = model.predict(run)
    np.save(HERE / "model_v1_poses.npy", poses.to_numpy())


if __name__ == "__main__":
    main()
