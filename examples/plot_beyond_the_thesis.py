"""
Beyond the thesis: one network, a faster encoder, calibrated odometry
=====================================================================

The thesis names its limits (sections 4.3 and 5.2): two separate networks,
hours of training, positions clipped to +-9.99 m, no use of what the wheel
odometry already knows. This example fits, on the same simulated runs as
``plot_thesis_reproduction.py``:

- the **joint pose network**: one encoder-decoder decoding x, y (centimetre
  words) and yaw (whole-degree words), behind a **learned front end** that
  turns every 8 beams into one encoder step (196 -> 25 steps), learning the
  correction to the odometry pose (``OdometryRelative``: no clipping at any
  size);
- **calibrated odometry**: the odometry's increments corrected by a 3x3
  matrix fitted on the training run (``PoseFusion(odometry_correction=
  "linear")``);
- the two **fused** (extended Kalman filter and RTS smoother on SE(2)), the
  fusion's noise fitted on predictions the network did not train on.

With ``SEQ2SEQ_POSE_SMALL=1`` everything is tiny and the numbers mean
nothing; the full settings (two 600 s runs) train the network in about a
minute on 2 CPU cores (``benchmarks/run.py`` has the measured figures).
"""

# %%
# Settings and data
# -----------------
import os
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # figures are written to files
import numpy as np
import pandas as pd

from seq2seq_pose import (
    DataWarning,
    PoseFusion,
    PoseModel,
    QuatToYaw,
    metrics,
)
from seq2seq_pose.datasets import make_monarch_run, split_recording, thesis_room
from seq2seq_pose.metrics import poses_at
from seq2seq_pose.pipelines import make_pose_pipeline
from seq2seq_pose.plotting import plot_error, plot_trajectory

SMALL = os.environ.get("SEQ2SEQ_POSE_SMALL") == "1"
OUT = Path(os.environ.get("SEQ2SEQ_POSE_OUT", "examples_out"))
OUT.mkdir(parents=True, exist_ok=True)
DURATIONS = (20.0, 10.0) if SMALL else (600.0, 600.0)
NETWORK = (
    {"max_epochs": 1, "hidden_size": 16, "embedding_dim": 8}
    if SMALL
    else {"max_epochs": 20}
)
warnings.simplefilter("ignore", DataWarning)  # the thesis tokenizer's clipping

train = make_monarch_run(DURATIONS[0], trajectory="train", random_state=0)
test = make_monarch_run(DURATIONS[1], trajectory="test", random_state=1)

# %%
# The joint pose network
# ----------------------
# :func:`~seq2seq_pose.pipelines.make_pose_pipeline` is the thesis's position
# pipeline whose translator decodes three words per row; ``front_end_stride``
# adds the learned front end. ``relative=True`` wraps it in
# :class:`~seq2seq_pose.OdometryRelative`, so that it learns
# ``pose - odometry`` (yaw wrapped), with every training word kept
# (``target_clip=None``): any correction is decodable. One
# :class:`~seq2seq_pose.PoseModel` takes it as ``pose``: as in the thesis,
# its targets are the wheel odometry of the encoders.
joint = make_pose_pipeline(
    relative=True,
    **{f"model__estimator__{k}": v for k, v in NETWORK.items()},
    model__estimator__front_end_stride=8,
    model__estimator__random_state=0,
)
model = PoseModel(pose=joint).fit(train)
print(f"training: {model.fit_seconds_['pose']:.1f} s")
X_test, target = model.synchronize(test)
predicted = model.predict_frame(X_test)

# %%
# Calibrated odometry
# -------------------
# The ``odom`` topic integrates the same encoders with slightly wrong
# constants, so it drifts from the thesis's target. A 3x3 matrix fitted by
# least squares on the training run (on 1 s arcs) corrects its body-frame
# increments; composing them from the start pose is dead reckoning again,
# without the calibration error.
X_train, train_target = model.synchronize(train)


def odometry(frame: pd.DataFrame) -> np.ndarray:
    """The ``odom`` topic's poses, yaw in radians."""
    yaw = QuatToYaw(topics=("odom",), degrees=False).fit_transform(frame)
    return yaw[["odom.x", "odom.y", "odom.yaw"]].to_numpy()


def poses(frame: pd.DataFrame) -> np.ndarray:
    return frame[["x", "y", "yaw"]].to_numpy()


calibration = PoseFusion(odometry_correction="linear").fit_poses(
    odometry(X_train), poses(train_target), poses(train_target)
)
print("increment correction:\n", calibration.odometry_matrix_.round(4))
start = poses(target)[0]  # the known start pose
calibrated = calibration.correct_odometry(odometry(X_test), initial_pose=start)
plain = (
    PoseFusion(odometry_correction=None)
    .fit_poses(odometry(X_train), poses(train_target), poses(train_target))
    .correct_odometry(odometry(X_test), initial_pose=start)
)  # the identity

# %%
# Fusion
# ------
# The fusion's noise levels must come from predictions the network did not
# train on: a second network fitted on the first 70 % of the training run
# predicts the rest, and :class:`~seq2seq_pose.PoseFusion` is fitted there.
first, rest = split_recording(train, 0.7, reference="scan2")
early = PoseModel(pose=joint).fit(first)
X_rest, rest_target = early.synchronize(rest)
held_out = poses(early.predict_frame(X_rest))
fusion = PoseFusion(odometry_correction="linear").fit_poses(
    odometry(X_rest), held_out, poses(rest_target)
)
fused = fusion.filter(odometry(X_test), poses(predicted), initial_pose=start)

# %%
# Scores
# ------
# Against the thesis's reference (the encoders' wheel odometry) and against
# the simulator's true pose, which the thesis did not have.
truth = poses_at(X_test["stamp"].to_numpy(), test["ground_truth"])
methods = {
    "wheel odometry": plain,
    "calibrated odometry": calibrated,
    "joint network": poses(predicted),
    "joint network + fusion": fused,
}
rows = []
for reference, ref in (("target", poses(target)), ("true pose", poses(truth))):
    for name, est in methods.items():
        rows.append(
            {
                "reference": reference,
                "method": name,
                "x RMSE (m)": metrics.rmse(ref[:, 0], est[:, 0]),
                "y RMSE (m)": metrics.rmse(ref[:, 1], est[:, 1]),
                "yaw RMSE (deg)": np.degrees(metrics.yaw_rmse(ref[:, 2], est[:, 2])),
            }
        )
print(pd.DataFrame(rows).round(3).to_string(index=False))

# %%
# Plots: the error over time, and the paths over the room
errors = {
    name: np.hypot(*(est[:, :2] - poses(target)[:, :2]).T)
    for name, est in methods.items()
}
plot_error(X_test["stamp"], errors).savefig(OUT / "beyond_error.png", dpi=100)
room = thesis_room().in_start_frame()
fig = plot_trajectory(
    poses(target)[:, :2], {k: v[:, :2] for k, v in methods.items()}, room=room
)
fig.savefig(OUT / "beyond_trajectory.png", dpi=100)
