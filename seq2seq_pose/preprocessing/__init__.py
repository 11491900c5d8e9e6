"""Preprocessing: a recording to the rows the networks read (thesis §3.2).

:class:`SyncTopics` turns a recording into a synchronized frame;
:class:`LidarDecimator`, :class:`QuatToYaw`, :class:`SelectColumns` and
:class:`CmTokenizer` are the transformers of the two pipelines, and
:func:`add_start_end` / :func:`strip_start_end` frame the translator's target
sentences. None of them imports torch.

Examples
--------
>>> from seq2seq_pose.preprocessing import LidarDecimator
>>> LidarDecimator().steps is None
True
"""

from ._columns import SelectColumns
from ._lidar import LidarDecimator
from ._quaternion import QuatToYaw
from ._sync import SyncTopics
from ._tokenizer import CmTokenizer, add_start_end, strip_start_end

__all__ = [
    "CmTokenizer",
    "LidarDecimator",
    "QuatToYaw",
    "SelectColumns",
    "SyncTopics",
    "add_start_end",
    "strip_start_end",
]
