"""The networks: torch modules and their scikit-learn (skorch) estimators.

:class:`LSTMOrientationRegressor` (thesis §3.3.1) and
:class:`Seq2SeqPositionTranslator` (§3.3.2) wrap the plain ``torch.nn``
modules :class:`StackedLSTM` and :class:`Seq2SeqNet`; :class:`RowDataset`,
:func:`collate_batch` and :func:`window_index` are how they feed the rows (a
whole batch at a time, windows gathered per batch), for a training loop of
one's own. The only subpackage that imports torch.

Examples
--------
>>> from seq2seq_pose.nn import LSTMOrientationRegressor
>>> LSTMOrientationRegressor().window
7
"""

from ._modules import Seq2SeqNet, SequenceCrossEntropy, StackedLSTM
from ._net import RowDataset, collate_batch, window_index
from ._orientation import LSTMOrientationRegressor
from ._position import Seq2SeqPositionTranslator

__all__ = [
    "LSTMOrientationRegressor",
    "RowDataset",
    "Seq2SeqNet",
    "Seq2SeqPositionTranslator",
    "SequenceCrossEntropy",
    "StackedLSTM",
    "collate_batch",
    "window_index",
]
