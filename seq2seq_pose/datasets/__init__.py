"""Datasets: the thesis robot simulator, real recordings shipped with the
package (Intel Research Lab, MIT CSAIL, OptiOdom) and any Freiburg-benchmark
style recording (:func:`load_freiburg`), all returned as recordings.

Examples
--------
>>> from seq2seq_pose import datasets
>>> callable(datasets.make_monarch_run)
True
"""

from .._lazy import attach

__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "make_monarch_run": "._simulator",
        "Room": "._room",
        "thesis_room": "._room",
        "load_intel_lab": "._intel",
        "load_freiburg": "._freiburg",
        "load_mit_csail": "._freiburg",
        "intel_model_settings": "._intel",
        "load_optiodom_square": "._optiodom",
        "split_recording": "._split",
    },
)
