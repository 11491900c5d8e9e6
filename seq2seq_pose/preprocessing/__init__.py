"""Preprocessing: a recording to the rows the networks read (thesis §3.2).

:class:`SyncTopics` turns a recording into a synchronized frame;
:class:`LidarDecimator`, :class:`QuatToYaw`, :class:`SelectColumns`,
:class:`WeightColumns` and :class:`CmTokenizer` are the transformers of the
two pipelines, and :func:`add_start_end` / :func:`strip_start_end` frame the
translator's target sentences; ``START_ID``, ``END_ID`` and ``N_SPECIAL`` are
the special token ids every vocabulary of :class:`CmTokenizer` begins with.
None of them imports torch.

Examples
--------
>>> from seq2seq_pose.preprocessing import LidarDecimator
>>> LidarDecimator().steps is None
True
"""

from ._columns import SelectColumns, WeightColumns
from ._lidar import LidarDecimator
from ._quaternion import QuatToYaw
from ._sync import SyncTopics
from ._tokenizer import (
    END_ID,
    N_SPECIAL,
    START_ID,
    CmTokenizer,
    add_start_end,
    strip_start_end,
)

__all__ = [
    "END_ID",
    "N_SPECIAL",
    "START_ID",
    "CmTokenizer",
    "LidarDecimator",
    "QuatToYaw",
    "SelectColumns",
    "SyncTopics",
    "WeightColumns",
    "add_start_end",
    "strip_start_end",
]
