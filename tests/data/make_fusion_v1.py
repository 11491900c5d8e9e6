"""Write ``fusion_v1.zip`` and ``fusion_v1_poses.npz``: a fitted
:class:`~seq2seq_pose.PoseFusion` saved before it had the frame face (no
``odometry`` and ``measurements`` parameters, fitted by the array call
``fit(odometry, measurements, truth)``), the poses it was given and what it
filtered from them.

Kept for reference only: the files in this folder must stay as they were
written, so that ``tests/test_persistence_compat.py`` checks that such a file
still loads and filters the same. Do not run it again after the change (the
array fit is now ``fit_poses``).
"""

from pathlib import Path

import numpy as np

from seq2seq_pose import PoseFusion, save_model
from seq2seq_pose.geometry import increments, integrate

HERE = Path(__file__).parent


def main():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 4 * np.pi, 200)
    truth = np.column_stack([2 * np.cos(t), 2 * np.sin(t), t + np.pi / 2])
    truth[:, 2] = np.angle(np.exp(1j * truth[:, 2]))
    odom = integrate([0.0, 0.0, 0.0], increments(truth) * [1.03, 1.0, 1.02])
    meas = truth + rng.normal(0, [0.1, 0.1, 0.05], truth.shape)
    fusion = PoseFusion(mode="filter", odometry_correction="linear")
    fusion.fit(odom, meas, truth)
    save_model(fusion, HERE / "fusion_v1.zip")
    np.savez(
        HERE / "fusion_v1_poses.npz",
        odometry=odom,
        measurements=meas,
        poses=fusion.filter(odom, meas),
    )


if __name__ == "__main__":
    main()
