"""Post-processing of the predicted poses: the thesis filters and fusion.

:class:`MedianSlopeFilter` (with the array functions :func:`rolling_median`,
:func:`slope_filter` and :func:`median_slope_filter`) is the thesis's
median and slope filtering (§4.1, §4.2); :class:`PoseFusion` fuses the
network poses with the odometry increments (an EKF and an RTS smoother),
whose :meth:`~PoseFusion.fuse` returns a :class:`FusionResult`.

Examples
--------
>>> from seq2seq_pose.filters import rolling_median
>>> rolling_median([0.0, 9.0, 0.0], window=3).tolist()
[0.0, 0.0, 0.0]
"""

from ._fusion import FusionResult, PoseFusion
from ._median_slope import MedianSlopeFilter
from ._rolling import median_slope_filter, rolling_median, slope_filter

__all__ = [
    "FusionResult",
    "MedianSlopeFilter",
    "PoseFusion",
    "median_slope_filter",
    "rolling_median",
    "slope_filter",
]
