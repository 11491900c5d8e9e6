"""The exception and warning types that seq2seq_pose raises on bad input.

Every error about user data derives from :class:`Seq2SeqPoseError` *and* from
the built-in type a scikit-learn user expects (``ValueError``), so both
``except ValueError`` and ``except Seq2SeqPoseError`` catch it. Messages name
the topic, column, parameter, line or file at fault and what was expected.
"""


class Seq2SeqPoseError(Exception):
    """Base class of every error raised by seq2seq_pose on bad input."""


class RecordingError(Seq2SeqPoseError, ValueError):
    """A recording, topic frame or synchronized frame breaks the data model.

    Examples: a missing topic, a frame without ``stamp``, non-finite stamps,
    laser frames with differing beam counts, NaN in a quaternion.
    """


class ReaderError(RecordingError):
    """A file could not be read into a recording (corrupt, truncated, empty,
    unsupported message type, malformed line)."""


class ConfigError(Seq2SeqPoseError, ValueError):
    """A configuration file or command-line option is invalid."""


class ParameterError(ConfigError):
    """A parameter of an estimator or function has the wrong type or value,
    where scikit-learn's parameter validation does not say so itself (network
    sizes too large to allocate, a device that is missing, an unknown preset
    or dataset). A :class:`ConfigError` for code that caught those as one."""


class DataWarning(UserWarning):
    """Data was repaired or altered on the way: stamps sorted or de-duplicated,
    values clipped, rows dropped. The message says what and how many."""
