"""Save fitted models to a file that loading does not execute code from.

A pickle (``joblib.dump``) runs arbitrary code when it is loaded: a model file
downloaded with a dataset, or attached to a bug report, is a program. The
format written here is a zip holding

``metadata.json``
    format name, the versions of seq2seq_pose, torch, scikit-learn, skorch,
    numpy and skops that wrote it, the class path of every object inside and
    the caller's own metadata (the CLI keeps its topic names there);
``model.skops``
    the fitted estimator in the :mod:`skops.io` format: a JSON schema of the
    objects plus numpy arrays, loaded without pickle. The networks of the
    neural estimators are stored as their weights (numpy arrays), module class
    and keyword arguments, and rebuilt on load.

:func:`~seq2seq_pose.load_model` only constructs the classes of
scikit-learn and numpy that skops trusts and the ones named in
``TRUSTED_TYPES`` (this library's own estimators, modules and losses); a
file naming anything else is refused.

Examples
--------
>>> import tempfile, pathlib
>>> from seq2seq_pose import SelectColumns, load_model, save_model
>>> path = pathlib.Path(tempfile.mkdtemp()) / "columns.zip"
>>> save_model(SelectColumns(features=["odom.x"]), path, metadata={"run": 1})
>>> load_model(path)
SelectColumns(features=['odom.x'])
>>> read_metadata(path)["user"]
{'run': 1}
"""

from __future__ import annotations

import io
import json
import warnings
import zipfile
from pathlib import Path

from ._version import __version__
from ._warnings import external_stacklevel
from .exceptions import ReaderError

FORMAT = "seq2seq_pose.model"
FORMAT_VERSION = 1
METADATA = "metadata.json"
PAYLOAD = "model.skops"

# The classes besides skops' defaults (scikit-learn, numpy, scipy, builtins)
# that a model file may construct: this library's own code. Listed one by one
# (no prefix match) so a file cannot name an arbitrary function of a module.
TRUSTED_TYPES = (
    "seq2seq_pose._model.PoseModel",
    "seq2seq_pose._relative.OdometryRelative",
    "seq2seq_pose.filters._fusion.PoseFusion",
    "seq2seq_pose.filters._median_slope.MedianSlopeFilter",
    "seq2seq_pose.nn._modules.Seq2SeqNet",
    "seq2seq_pose.nn._modules.SequenceCrossEntropy",
    "seq2seq_pose.nn._modules.StackedLSTM",
    "seq2seq_pose.nn._orientation.LSTMOrientationRegressor",
    "seq2seq_pose.nn._position.Seq2SeqPositionTranslator",
    "seq2seq_pose.odometry._kinematics.MecanumOdometry",
    "seq2seq_pose.preprocessing._columns.SelectColumns",
    "seq2seq_pose.preprocessing._lidar.LidarDecimator",
    "seq2seq_pose.preprocessing._quaternion.QuatToYaw",
    "seq2seq_pose.preprocessing._sync.SyncTopics",
    "seq2seq_pose.preprocessing._tokenizer.CmTokenizer",
    "seq2seq_pose.localization.PoseTracker",
    "seq2seq_pose.localization._Method",
    "seq2seq_pose.motion.MotionFeatures",
    "seq2seq_pose.scan_matching.ScanMatcher",
    "torch.nn.modules.loss.MSELoss",
    "torch.nn.modules.loss.L1Loss",
    "torch.nn.modules.loss.HuberLoss",
    "torch.nn.modules.loss.CrossEntropyLoss",
)

# Class paths that files of format version 1 may name, old -> new: the classes
# moved into subpackages (preprocessing, odometry, nn, filters). A file naming
# an old path is read as if it named the new one, so it loads and predicts as
# before; listed one by one, like TRUSTED_TYPES.
RENAMED_TYPES = {
    "seq2seq_pose._columns.SelectColumns": (
        "seq2seq_pose.preprocessing._columns.SelectColumns"
    ),
    "seq2seq_pose._filters.MedianSlopeFilter": (
        "seq2seq_pose.filters._median_slope.MedianSlopeFilter"
    ),
    "seq2seq_pose._fusion.PoseFusion": "seq2seq_pose.filters._fusion.PoseFusion",
    "seq2seq_pose._kinematics.MecanumOdometry": (
        "seq2seq_pose.odometry._kinematics.MecanumOdometry"
    ),
    "seq2seq_pose._lidar.LidarDecimator": (
        "seq2seq_pose.preprocessing._lidar.LidarDecimator"
    ),
    "seq2seq_pose._modules.Seq2SeqNet": "seq2seq_pose.nn._modules.Seq2SeqNet",
    "seq2seq_pose._modules.SequenceCrossEntropy": (
        "seq2seq_pose.nn._modules.SequenceCrossEntropy"
    ),
    "seq2seq_pose._modules.StackedLSTM": "seq2seq_pose.nn._modules.StackedLSTM",
    "seq2seq_pose._orientation.LSTMOrientationRegressor": (
        "seq2seq_pose.nn._orientation.LSTMOrientationRegressor"
    ),
    "seq2seq_pose._position.Seq2SeqPositionTranslator": (
        "seq2seq_pose.nn._position.Seq2SeqPositionTranslator"
    ),
    "seq2seq_pose._quaternion.QuatToYaw": (
        "seq2seq_pose.preprocessing._quaternion.QuatToYaw"
    ),
    "seq2seq_pose._sync.SyncTopics": "seq2seq_pose.preprocessing._sync.SyncTopics",
    "seq2seq_pose._tokenizer.CmTokenizer": (
        "seq2seq_pose.preprocessing._tokenizer.CmTokenizer"
    ),
}


def _renamed(payload: bytes) -> bytes:
    """``payload`` with the old class paths of ``RENAMED_TYPES`` replaced by
    the new ones in its skops schema; the same bytes when it names none."""
    outer = zipfile.ZipFile(io.BytesIO(payload))
    schema = json.loads(outer.read("schema.json"))
    changed = False

    def walk(node):
        nonlocal changed
        if isinstance(node, dict):
            module, cls = node.get("__module__"), node.get("__class__")
            new = RENAMED_TYPES.get(f"{module}.{cls}")
            if isinstance(module, str) and new is not None:
                node["__module__"], node["__class__"] = new.rsplit(".", 1)
                changed = True
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk(schema)
    if not changed:
        return payload
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", compression=zipfile.ZIP_DEFLATED) as rewritten:
        for item in outer.infolist():
            data = outer.read(item.filename)
            if item.filename == "schema.json":
                data = json.dumps(schema).encode("utf-8")
            rewritten.writestr(item, data)
    return out.getvalue()


def _versions() -> dict[str, str]:
    import numpy
    import sklearn
    import skops
    import skorch
    import torch

    return {
        "seq2seq_pose": __version__,
        "torch": torch.__version__,
        "sklearn": sklearn.__version__,
        "skorch": skorch.__version__,
        "numpy": numpy.__version__,
        "skops": skops.__version__,
    }


def _class_paths(schema: dict) -> list[str]:
    """Every ``module.Class`` a skops schema constructs, sorted, once each."""
    found = set()

    def walk(node):
        if isinstance(node, dict):
            if "__module__" in node and "__class__" in node:
                found.add(f"{node['__module__']}.{node['__class__']}")
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk(schema)
    return sorted(found)


def save_model(model, path, *, metadata: dict | None = None) -> None:
    """Write a fitted estimator to ``path`` in the safe format.

    Parameters
    ----------
    model : estimator
        Any estimator of this library or scikit-learn, fitted or not
        (:class:`~seq2seq_pose.PoseModel`, a pipeline, a single step).
    path : str or path-like
        The file to write (a zip; ``.zip`` or ``.s2sp`` are good suffixes).
    metadata : dict or None, default=None
        JSON-serializable data stored beside the model; read it back with
        :func:`~seq2seq_pose.persistence.read_metadata` (``["user"]``).
    """
    import skops.io

    from .nn._net import PLAIN_STATE

    token = PLAIN_STATE.set(True)
    try:
        payload = skops.io.dumps(model)
    finally:
        PLAIN_STATE.reset(token)
    with zipfile.ZipFile(io.BytesIO(payload)) as inner:
        schema = json.loads(inner.read("schema.json"))
    info = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "versions": _versions(),
        "class": f"{type(model).__module__}.{type(model).__qualname__}",
        "classes": _class_paths(schema),
        "user": metadata or {},
    }
    try:
        text = json.dumps(info, indent=2)
    except TypeError as exc:
        raise TypeError(f"save_model: metadata must be JSON-serializable: {exc}")
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(METADATA, text)
        archive.writestr(PAYLOAD, payload)


def _open(path) -> tuple[dict, bytes] | None:
    """``(metadata, payload)`` of a safe model file; None if it is not one."""
    if not zipfile.is_zipfile(path):
        return None
    with zipfile.ZipFile(path) as archive:
        names = set(archive.namelist())
        if not {METADATA, PAYLOAD} <= names:
            return None
        try:
            info = json.loads(archive.read(METADATA))
        except ValueError:
            return None
        if not isinstance(info, dict) or info.get("format") != FORMAT:
            return None
        return info, archive.read(PAYLOAD)


def read_metadata(path) -> dict:
    """The ``metadata.json`` of a model file that ``save_model`` wrote.

    Keys: ``format``, ``format_version``, ``versions``, ``class``,
    ``classes`` and ``user`` (the ``metadata`` given to
    :func:`~seq2seq_pose.save_model`).
    """
    path = Path(path)
    opened = _open(path)
    if opened is None:
        raise ReaderError(f"{path} is not a seq2seq_pose model file")
    return opened[0]


def load_model(path, *, trusted: bool = False):
    """Read a model written by :func:`~seq2seq_pose.save_model`, without running pickle.

    Parameters
    ----------
    path : str or path-like
        The model file.
    trusted : bool, default=False
        Only for files you made yourself or fully trust. A pickle/joblib
        file (the format before :func:`~seq2seq_pose.save_model`) is
        refused unless True, then loaded with :func:`joblib.load`, which
        can execute any code. For a safe-format file, True also accepts
        classes outside ``TRUSTED_TYPES``.

    Returns
    -------
    model : estimator

    Raises
    ------
    ReaderError
        The file is missing, not a model file, or names a class that is not
        trusted.

    Warns
    -----
    UserWarning
        The file was written by another seq2seq_pose version.
    skorch.exceptions.DeviceWarning
        A network was trained on a device this machine lacks (e.g. CUDA):
        it is loaded on the CPU.
    """
    import skops.io

    path = Path(path)
    if not path.is_file():
        raise ReaderError(f"no such model file: {path}")
    opened = _open(path)
    if opened is None:
        if not trusted:
            raise ReaderError(
                f"{path} is not a seq2seq_pose model file (written by save_model). "
                "If it is a joblib/pickle file you made yourself, "
                "load_model(path, trusted=True) loads it; pickle can run any "
                "code, so never do that for a file from elsewhere"
            )
        import joblib

        return joblib.load(path)
    info, payload = opened
    payload = _renamed(payload)  # class paths of the flat layout
    saved = info.get("versions", {}).get("seq2seq_pose")
    if saved != __version__:
        warnings.warn(
            f"{path} was saved by seq2seq_pose {saved}, this is seq2seq_pose "
            f"{__version__}: the model may not load or predict the same",
            UserWarning,
            stacklevel=external_stacklevel(),
        )
    try:
        found = skops.io.get_untrusted_types(data=payload)
    except Exception as exc:  # a corrupt payload
        raise ReaderError(
            f"cannot read model {path}: {type(exc).__name__}: {exc}"
        ) from None
    untrusted = sorted(set(found) - set(TRUSTED_TYPES))
    if untrusted and not trusted:
        raise ReaderError(
            f"{path} names class(es) that seq2seq_pose does not trust: "
            f"{untrusted}. Loading refused; pass trusted=True only if you know "
            "where the file comes from"
        )
    try:
        return skops.io.loads(payload, trusted=list(found))
    except Exception as exc:
        raise ReaderError(
            f"cannot read model {path}: {type(exc).__name__}: {exc}"
        ) from None
