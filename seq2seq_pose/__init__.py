"""seq2seq_pose: 2D robot pose from laser scans and wheel odometry.

Recurrent networks as scikit-learn estimators, after the master's thesis
"Neural Network Based Movements for a Social Robot". Public names are imported
lazily, so ``import seq2seq_pose`` is fast and the preprocessing transformers
work without importing torch.

Examples
--------
>>> import seq2seq_pose
>>> seq2seq_pose.__version__
'0.1.0'
>>> from seq2seq_pose import SyncTopics, LidarDecimator
"""

from ._lazy import attach
from ._version import __version__
from .exceptions import (
    ConfigError,
    DataWarning,
    ParameterError,
    ReaderError,
    RecordingError,
    Seq2SeqPoseError,
)

# The presets of make_model and ``seq2seq-pose fit --preset``, the recommended
# one first; defined here, where the command line reads it without importing
# the estimators.
PRESETS = ("best", "thesis")

__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "SyncTopics": ".preprocessing._sync",
        "LidarDecimator": ".preprocessing._lidar",
        "QuatToYaw": ".preprocessing._quaternion",
        "SelectColumns": ".preprocessing._columns",
        "WeightColumns": ".preprocessing._columns",
        "CmTokenizer": ".preprocessing._tokenizer",
        "MecanumOdometry": ".odometry._kinematics",
        "LSTMOrientationRegressor": ".nn._orientation",
        "Seq2SeqPositionTranslator": ".nn._position",
        "MedianSlopeFilter": ".filters._median_slope",
        "PoseModel": "._model",
        "PoseFusion": ".filters._fusion",
        "OdometryRelative": "._relative",
        "StreamingPoseEstimator": "._streaming",
        "StreamedPose": "._streaming",
        "calibrate_odometry": ".odometry._calibration",
        "make_model": "._presets",
        "PoseTracker": ".localization",
        "ScanMatcher": ".scan_matching",
        "save_model": ".persistence",
        "load_model": ".persistence",
    },
    submodules=(
        "datasets",
        "filters",
        "geometry",
        "io",
        "localization",
        "metrics",
        "motion",
        "nn",
        "odometry",
        "pipelines",
        "preprocessing",
        "base",
        "recording",
        "scan_matching",
    ),
    eager=(
        "__version__",
        "PRESETS",
        "ConfigError",
        "DataWarning",
        "ParameterError",
        "ReaderError",
        "RecordingError",
        "Seq2SeqPoseError",
    ),
)
