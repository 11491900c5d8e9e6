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
import os
import stat
import warnings
import zipfile
import zlib
from pathlib import Path

from ._version import __version__
from ._warnings import external_stacklevel
from .exceptions import ReaderError

FORMAT = "seq2seq_pose.model"
FORMAT_VERSION = 1
METADATA = "metadata.json"
PAYLOAD = "model.skops"

# What a member of a model file (or of its skops payload) may inflate to,
# checked on the declared sizes before anything is decompressed: a zip bomb
# of a few MB inflating to GiBs is refused instead of exhausting memory.
# zipfile never inflates a member beyond its declared size. A real model's
# members compress at most ~10:1 (JSON schema) and ~1.1:1 (float weights).
MAX_MEMBER_BYTES = 1 << 30  # 1 GiB
MAX_METADATA_BYTES = 16 << 20  # 16 MiB
MAX_RATIO = 200  # inflated / compressed, for members above RATIO_FLOOR
RATIO_FLOOR = 1 << 20
MAX_MEMBERS = 100_000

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
    "seq2seq_pose.preprocessing._columns.WeightColumns",
    "seq2seq_pose.preprocessing._lidar.LidarDecimator",
    "seq2seq_pose.preprocessing._quaternion.QuatToYaw",
    "seq2seq_pose.preprocessing._sync.SyncTopics",
    "seq2seq_pose.preprocessing._tokenizer.CmTokenizer",
    "seq2seq_pose.localization._tracker.PoseTracker",
    "seq2seq_pose.localization._candidates._Method",
    "seq2seq_pose.localization._fusion.GraphCandidate",
    "seq2seq_pose.localization._front_end.ScanMatcher",
    "seq2seq_pose.motion.MotionFeatures",
    "torch.nn.modules.loss.MSELoss",
    "torch.nn.modules.loss.L1Loss",
    "torch.nn.modules.loss.HuberLoss",
    "torch.nn.modules.loss.CrossEntropyLoss",
)

# Class paths that files of format version 1 may name, old -> new: the classes
# moved into subpackages (preprocessing, odometry, nn, filters, localization). A file naming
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
    # The localization subpackage.
    "seq2seq_pose.localization.PoseTracker": (
        "seq2seq_pose.localization._tracker.PoseTracker"
    ),
    "seq2seq_pose.localization._Method": "seq2seq_pose.localization._candidates._Method",
    "seq2seq_pose.scan_matching.ScanMatcher": (
        "seq2seq_pose.localization._front_end.ScanMatcher"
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


def save_model(
    model, path, *, metadata: dict | None = None, overwrite: bool = False
) -> None:
    """Write a fitted estimator to ``path`` in the safe format.

    The file is written beside ``path`` and renamed into place once complete:
    a failure part-way (a full disk, Ctrl-C) leaves the old file, or nothing.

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
    overwrite : bool, default=False
        Replace an existing file; without it, an existing ``path`` raises
        ``FileExistsError`` (before anything is serialized).
    """
    import skops.io

    from ._atomic import atomic_write, check_target

    check_target(path, overwrite=overwrite, owner="save_model")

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
    with atomic_write(path, "wb", overwrite=overwrite, owner="save_model") as fh:
        with zipfile.ZipFile(fh, "w", compression=zipfile.ZIP_DEFLATED) as archive:
            archive.writestr(METADATA, text)
            archive.writestr(PAYLOAD, payload)


def _mib(n: int) -> str:
    return f"{n / (1 << 20):.1f} MiB"


def _check_members(path, infos, where: str = "") -> None:
    """Refuse a zip whose members would inflate beyond the caps."""
    inside = f" (inside {where})" if where else ""
    if len(infos) > MAX_MEMBERS:
        raise ReaderError(
            f"{path}: {len(infos)} entries{inside}, more than a model file "
            f"holds ({MAX_MEMBERS}); refused"
        )
    for info in infos:
        limit = MAX_METADATA_BYTES if info.filename == METADATA else MAX_MEMBER_BYTES
        if info.file_size > limit:
            raise ReaderError(
                f"{path}: entry {info.filename!r}{inside} would inflate to "
                f"{_mib(info.file_size)}, more than the {_mib(limit)} a model "
                "file may hold; refused (a zip bomb or not a model file)"
            )
        ratio = info.file_size / max(info.compress_size, 1)
        if info.file_size > RATIO_FLOOR and ratio > MAX_RATIO:
            raise ReaderError(
                f"{path}: entry {info.filename!r}{inside} would inflate "
                f"{ratio:.0f} times ({_mib(info.compress_size)} to "
                f"{_mib(info.file_size)}), more than the {MAX_RATIO} times of "
                "any real model; refused (a zip bomb?)"
            )


def _check_info(path, info: dict) -> None:
    """Refuse ``metadata.json`` fields of the wrong type or version."""
    version = info.get("format_version")
    if type(version) is not int:
        raise ReaderError(
            f"{path}: metadata.json: format_version must be an integer, got "
            f"{str(version)[:80]!r}"
        )
    if version != FORMAT_VERSION:
        raise ReaderError(
            f"{path}: model file format_version {version}, this seq2seq_pose "
            f"{__version__} reads format_version {FORMAT_VERSION} only (written "
            "by a newer seq2seq_pose, or damaged)"
        )
    expected = {
        "versions": (dict, "a table of package versions"),
        "user": (dict, "a table (the metadata given to save_model)"),
        "class": (str, "a class path"),
        "classes": (list, "a list of class paths"),
    }
    for key, (kind, what) in expected.items():
        if key not in info:
            raise ReaderError(f"{path}: metadata.json has no {key!r} ({what})")
        if not isinstance(info[key], kind):
            raise ReaderError(
                f"{path}: metadata.json: {key!r} must be {what}, got "
                f"{str(info[key])[:80]!r}"
            )
    bad = [v for v in info["versions"].values() if not isinstance(v, str)]
    bad += [c for c in info["classes"] if not isinstance(c, str)]
    if bad:
        raise ReaderError(
            f"{path}: metadata.json: versions and classes must be text, got "
            f"{str(bad[0])[:80]!r}"
        )


def _check_file(path: Path, what: str = "model file") -> None:
    """A ReaderError unless ``path`` is an existing regular file."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise ReaderError(f"no such {what}: {path}") from None
    except OSError as exc:  # a symlink loop, no permission, ...
        raise ReaderError(f"cannot open {what} {path}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode):
        kind = "a directory" if stat.S_ISDIR(mode) else "not a regular file"
        raise ReaderError(f"{path} is {kind} (a FIFO, device ...), not a {what}")


def _open(path) -> tuple[dict, bytes] | None:
    """``(metadata, payload)`` of a safe model file; None if it is not one.

    A file that is one but is damaged, truncated, oversized or has wrong
    metadata raises a :class:`ReaderError` naming the file and the fault.
    """
    _check_file(Path(path))
    try:
        if not zipfile.is_zipfile(path):
            return None
        with zipfile.ZipFile(path) as archive:
            infos = archive.infolist()
            if not {METADATA, PAYLOAD} <= {i.filename for i in infos}:
                return None
            _check_members(path, infos)
            raw = archive.read(METADATA)
            try:
                info = json.loads(raw)
            except RecursionError:
                raise ReaderError(
                    f"{path}: metadata.json is nested too deeply to be metadata"
                ) from None
            except ValueError:
                return None
            if not isinstance(info, dict) or info.get("format") != FORMAT:
                return None
            _check_info(path, info)
            payload = archive.read(PAYLOAD)
        with zipfile.ZipFile(io.BytesIO(payload)) as inner:
            _check_members(path, inner.infolist(), where=PAYLOAD)
    except ReaderError:
        raise
    except (
        zipfile.BadZipFile,
        zlib.error,
        EOFError,
        OSError,
        ValueError,
        NotImplementedError,  # an unknown compression method
        RuntimeError,  # an encrypted entry
        OverflowError,
    ) as exc:
        raise ReaderError(
            f"{path}: damaged or truncated model file ({type(exc).__name__}: "
            f"{str(exc)[:200]})"
        ) from None
    return info, payload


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
        The file is missing, not a model file, damaged or truncated, would
        inflate beyond ``MAX_MEMBER_BYTES`` (or ``MAX_RATIO`` times its
        compressed size), has malformed metadata or another
        ``format_version``, or names a class that is not trusted.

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
    try:
        payload = _renamed(payload)  # class paths of the flat layout
    except (RecursionError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        raise ReaderError(
            f"cannot read model {path}: {type(exc).__name__}: {exc}"
        ) from None
    saved = info["versions"].get("seq2seq_pose")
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
