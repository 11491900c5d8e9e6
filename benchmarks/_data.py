"""The train/test splits every configuration sees, and how estimates are scored.

A :class:`Split` holds one data set cut into a training and a test span,
synchronized once (the thesis :class:`~seq2seq_pose.PoseModel` rules), so all
configurations get the same rows, the same features and the same targets.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from seq2seq_pose import SyncTopics, metrics
from seq2seq_pose.exceptions import DataWarning
from seq2seq_pose.experiment import make_demo_model


@dataclass(frozen=True)
class Laser:
    """The laser a scan matcher uses: topic, geometry and mount on the robot."""

    topic: str
    geometry: dict
    mount: tuple[float, float, float]  # x, y, yaw of the laser in the base frame


@dataclass
class Split:
    """One data set, cut into a training and a test span.

    ``train_target`` and ``references`` are ``(n, 3)`` poses ``x, y, yaw``
    (radians) on the rows of ``train`` and ``test``; ``references["target"]``
    is what the networks are trained on.
    """

    dataset: str
    train_recording: dict = field(repr=False)
    test_recording: dict = field(repr=False)
    train: pd.DataFrame = field(repr=False)
    test: pd.DataFrame = field(repr=False)
    train_target: np.ndarray = field(repr=False)
    references: dict = field(repr=False)
    laser: Laser
    settings: object  # _harness.Settings
    relations: pd.DataFrame | None = field(default=None, repr=False)

    def make_model(self):
        """The thesis PoseModel of this data set, seeded, with the mode's epochs."""
        return thesis_model(self.dataset, self.settings.epochs, self.settings.seed)


def thesis_model(dataset: str, epochs: tuple, seed: int):
    """:func:`~seq2seq_pose.experiment.make_demo_model`, seeded, epochs set."""
    model = make_demo_model("sim" if dataset == "room" else dataset)
    params = {}
    for name, n_epochs in zip(("orientation", "position"), epochs):
        params[f"{name}__model__estimator__random_state"] = seed
        if n_epochs is not None:
            params[f"{name}__model__estimator__max_epochs"] = n_epochs
    return model.set_params(**params)


def _poses(frame: pd.DataFrame) -> np.ndarray:
    return frame[["x", "y", "yaw"]].to_numpy(np.float64)


def _true_pose(stamps: np.ndarray, truth: pd.DataFrame) -> np.ndarray:
    """The true pose at each stamp (nearest message)."""
    ref = pd.DataFrame({"stamp": stamps})
    frame = SyncTopics(reference="ref", method="nearest").fit_transform(
        {"ref": ref, "pose": truth}
    )
    return frame[["pose.x", "pose.y", "pose.yaw"]].to_numpy(np.float64)


def _synchronize(model, recording):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        return model.synchronize(recording)


def _build(dataset, train_rec, test_rec, laser, settings, relations=None) -> Split:
    model = thesis_model(dataset, settings.epochs, settings.seed)
    train, y_train = _synchronize(model, train_rec)
    test, y_test = _synchronize(model, test_rec)
    references = {"target": _poses(y_test)}
    if model.ground_truth != "ground_truth" and "ground_truth" in test_rec:
        stamps = test["stamp"].to_numpy()
        references["true pose"] = _true_pose(stamps, test_rec["ground_truth"])
    return Split(
        dataset=dataset,
        train_recording=train_rec,
        test_recording=test_rec,
        train=train,
        test=test,
        train_target=_poses(y_train),
        references=references,
        laser=laser,
        settings=settings,
        relations=relations,
    )


def room_split(settings) -> Split:
    """Two simulated thesis-room runs: ``train`` and ``test`` trajectories."""
    from seq2seq_pose.datasets import make_monarch_run

    train_s, test_s = settings.room_durations
    seed = settings.seed
    train = make_monarch_run(train_s, "train", random_state=seed)
    test = make_monarch_run(test_s, "test", random_state=seed + 1)
    laser = Laser("scan", dict(test["scan"].attrs), tuple(test["scan"].attrs["mount"]))
    return _build("room", train, test, laser, settings)


def intel_split(settings) -> Split:
    """The Intel Research Lab run: first 60 % to fit, last 40 % to test."""
    from seq2seq_pose.datasets import load_intel_lab, split_recording

    data = load_intel_lab()
    recording = data.recording
    if settings.intel_crop is not None:
        end = recording["scan"]["stamp"].iloc[0] + settings.intel_crop
        recording = {
            t: f.loc[f["stamp"] <= end].reset_index(drop=True)
            for t, f in recording.items()
        }
        for topic, frame in recording.items():
            frame.attrs = dict(data.recording[topic].attrs)
    train, test = split_recording(recording, 0.6, reference="scan")
    # The Pioneer's laser is at the pose the benchmark scores (its relations
    # are between laser poses), so no mount offset.
    laser = Laser("scan", dict(test["scan"].attrs), (0.0, 0.0, 0.0))
    split = _build("intel", train, test, laser, settings, data.relations)
    stamps = split.test["stamp"].to_numpy()
    rel = data.relations
    inside = (rel["t1"] >= stamps[0]) & (rel["t2"] >= stamps[0])
    inside &= (rel["t1"] <= stamps[-1]) & (rel["t2"] <= stamps[-1])
    split.relations = rel.loc[inside].reset_index(drop=True)
    return split


# --------------------------------------------------------------------------
# scoring
# --------------------------------------------------------------------------
def accuracy(truth: np.ndarray, poses: np.ndarray) -> dict:
    """Yaw RMSE (wrapped, degrees), x and y RMSE and ATE (m, no alignment)."""
    finite = np.isfinite(poses).all(axis=1)
    if not finite.all():
        raise ValueError(f"{int((~finite).sum())} estimate row(s) are not finite")
    return {
        "yaw_rmse_deg": metrics.yaw_rmse(truth[:, 2], poses[:, 2], degrees=False)
        * 180.0
        / np.pi,
        "x_rmse_m": metrics.rmse(truth[:, 0], poses[:, 0]),
        "y_rmse_m": metrics.rmse(truth[:, 1], poses[:, 1]),
        "ate_m": metrics.ate(truth[:, :2], poses[:, :2]).rmse,
    }


def relation_scores(split: Split, poses: np.ndarray) -> dict:
    """The Freiburg relation error over the relations inside the test span."""
    if split.relations is None or not len(split.relations):
        return {"rel_count": 0}
    err = metrics.relation_error(
        split.test["stamp"].to_numpy(), poses, split.relations, missing="skip"
    )
    return {
        "rel_trans_mean_m": err.trans_mean,
        "rel_trans_std_m": err.trans_std,
        "rel_rot_mean_deg": float(np.degrees(err.rot_mean)),
        "rel_rot_std_deg": float(np.degrees(err.rot_std)),
        "rel_count": err.count,
        "rel_skipped": err.n_skipped,
    }


def score(split: Split, stages: dict[str, np.ndarray]) -> list[dict]:
    """One row per stage and reference."""
    rows = []
    for stage, poses in stages.items():
        rel = relation_scores(split, poses) if split.dataset == "intel" else {}
        for reference, truth in split.references.items():
            rows.append(
                {
                    "stage": stage,
                    "reference": reference,
                    **accuracy(truth, poses),
                    **rel,
                }
            )
    return rows


# -- the validation studies (bench_fast_demo.py, bench_orientation.py) --------
def simulated_run(duration: float, kind: str, seed: int):
    """A simulated run synchronized as the demo does: its inputs and the
    encoder-odometry target ``x, y, yaw`` (yaw in radians) as ``(n, 3)``."""
    from seq2seq_pose import PoseModel
    from seq2seq_pose.datasets import make_monarch_run

    X, y = PoseModel(ground_truth="encoders").synchronize(
        make_monarch_run(duration, kind, random_state=seed)
    )
    return X, y[["x", "y", "yaw"]].to_numpy()


def add_validation_arguments(parser) -> None:
    """The options every validation study shares: its seed, the validation
    runs, the demo's test run (for a setting already chosen) and threads."""
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--val-seeds", type=int, nargs="+", default=[2, 3])
    parser.add_argument(
        "--test", action="store_true", help="also the demo's test run (seed + 1)"
    )
    parser.add_argument("--threads", type=int, default=None)
