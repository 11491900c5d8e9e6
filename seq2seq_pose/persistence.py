"""Save fitted models to a file that loading does not execute code from.

A pickle (``joblib.dump``) runs arbitrary code when it is loaded: a model file
downloaded with a dataset, or attached to a bug report, is a program. The
format written here is a zip holding

``metadata.json``
    format name and version, the versions of seq2seq_pose, torch,
    scikit-learn, skorch, numpy and skops that wrote it, the class path of
    every object inside and the caller's own metadata (the CLI keeps its
    topic names there);
``model.json`` and ``arrays/N.npy`` (format version 2)
    the fitted estimator as plain data (:mod:`seq2seq_pose._plain`): each
    object's class path and state (its parameters and fitted attributes) as
    JSON, numpy arrays as ``.npy`` files. Loading it needs no skops, so a
    saved model loads in the time its own classes take to import;
``model.skops`` (format version 1)
    the fitted estimator in the :mod:`skops.io` format, written for models
    holding objects the plain format cannot (a function, an object with its
    own pickling), and by seq2seq_pose before the plain format. Both load.

The networks of the neural estimators are stored as their weights (numpy
arrays), module class and keyword arguments, and rebuilt on load.

:func:`~seq2seq_pose.load_model` only constructs the classes named in
``TRUSTED_TYPES`` (this library's own estimators, modules and losses) and
scikit-learn's estimators (and, in a skops payload, what skops trusts); a
file naming anything else is refused before any object is built.

A model file is checked before anything in it is inflated: its entries, their
sizes in all, entries that share data, and the size of its JSON are bounded
(``MAX_ENTRIES``, ``MAX_TOTAL_BYTES``, ``MAX_SCHEMA_BYTES`` ...), so a zip
bomb is refused in a moment instead of exhausting memory, while any file that
:func:`~seq2seq_pose.save_model` writes loads. The files are reproducible:
saving the same fitted model twice gives the same bytes (fixed member times
and order, sorted keys), so a file's hash identifies its model.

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
>>> read_metadata(path)["format_version"]
2
"""

from __future__ import annotations

import io
import json
import struct
import sys
import warnings
import zipfile
import zlib
from pathlib import Path

from . import _plain
from ._archive import (
    FORMAT,
    MAX_ENTRIES,  # noqa: F401 - the caps, for the tests and the docs
    MAX_SCHEMA_BYTES,
    METADATA,
    PAYLOAD,
    STATE,
    _Budget,
    _check_members,
    _declared_entries,
    _mib,
    _NotOurs,
    _opened,
    _read_json,
)
from ._version import __version__
from ._warnings import external_stacklevel
from .exceptions import ParameterError, ReaderError

FORMAT_VERSION = 2  # what save_model writes (1 where a model needs skops)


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
    "seq2seq_pose.localization._trust.RegistrationTrust",
    "seq2seq_pose.localization._front_end.ScanMatcher",
    "seq2seq_pose.motion.MotionFeatures",
    "torch.nn.modules.loss.MSELoss",
    "torch.nn.modules.loss.L1Loss",
    "torch.nn.modules.loss.HuberLoss",
    "torch.nn.modules.loss.CrossEntropyLoss",
)

# Class paths that files of format version 1 may name, old -> new: the classes
# moved into subpackages (preprocessing, odometry, nn, filters, localization).
# A file naming an old path is read as if it named the new one, so it loads and
# predicts as before; listed one by one, like TRUSTED_TYPES.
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
    "seq2seq_pose.localization._Method": (
        "seq2seq_pose.localization._candidates._Method"
    ),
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


def _entry(name: str) -> zipfile.ZipInfo:
    """A zip entry with fixed time and attributes: the same bytes each save."""
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    info.create_system = 3
    info.external_attr = 0o644 << 16
    return info


def _zip(members: dict[str, bytes]) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as archive:
        for name, data in members.items():
            archive.writestr(_entry(name), data, compresslevel=6)
    return out.getvalue()


def _reproducible_skops(payload: bytes) -> bytes:
    """A skops payload with its object ids and array names (``id()`` of the
    writing process) numbered in order of appearance, and fixed entry times:
    the same model gives the same bytes."""
    with zipfile.ZipFile(io.BytesIO(payload)) as inner:
        members = {name: inner.read(name) for name in inner.namelist()}
    schema = json.loads(members.pop("schema.json"))
    ids: dict = {}
    files: dict = {}

    def walk(node):
        if isinstance(node, dict):
            if type(node.get("__id__")) is int:
                node["__id__"] = ids.setdefault(node["__id__"], len(ids))
            name = node.get("file")
            if isinstance(name, str) and name in members:
                node["file"] = files.setdefault(name, f"{len(files)}.npy")
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk(schema)
    out = {"schema.json": json.dumps(schema, indent=2).encode("utf-8")}
    out.update((new, members[old]) for old, new in files.items())
    out.update((name, data) for name, data in members.items() if name not in files)
    return _zip(out)


def _versions() -> dict[str, str]:
    """The versions of the packages a model file depends on, read from their
    installed metadata (importing torch only to ask would take seconds)."""
    from importlib import metadata

    versions = {"seq2seq_pose": __version__}
    for key, dist in (
        ("torch", "torch"),
        ("sklearn", "scikit-learn"),
        ("skorch", "skorch"),
        ("numpy", "numpy"),
        ("skops", "skops"),
    ):
        try:
            versions[key] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            versions[key] = "not installed"
    return versions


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


def _import_class(path: str):
    """The class ``path`` names (``module.Class``), or None."""
    import importlib

    module, _, name = path.rpartition(".")
    if not module or not name.isidentifier():
        return None
    try:
        found = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError, TypeError):
        return None
    return found if isinstance(found, type) else None


def _sklearn_estimator(path: str):
    """The scikit-learn estimator class ``path`` names, or None: defined
    there (not imported into it), a subclass of ``BaseEstimator``."""
    if not path.startswith("sklearn.") or path.count(".") < 2:
        return None
    cls = _import_class(path)
    if cls is None or _plain.class_path(cls) != path:
        return None
    from sklearn.base import BaseEstimator

    return cls if issubclass(cls, BaseEstimator) else None


def _trusted_class(path: str):
    """The class of a trusted class path (``TRUSTED_TYPES`` or a scikit-learn
    estimator), or None."""
    path = RENAMED_TYPES.get(path, path)
    if path in TRUSTED_TYPES:
        return _import_class(path)
    return _sklearn_estimator(path)


def _allowed(cls: type) -> bool:
    """Whether the plain format may store ``cls``: what loading trusts."""
    path = _plain.class_path(cls)
    return path in TRUSTED_TYPES or (
        path.startswith("sklearn.") and _sklearn_estimator(path) is cls
    )


# Fitted attributes holding the wall-clock durations (s) of a fit: two runs
# of the same fit never agree on them, so a file keeps their keys with NaN
# values, and the same fit gives the same bytes (the plain format).
WALL_CLOCK_ATTRIBUTES = ("fit_seconds_",)


def _without_wall_clock(state: dict) -> dict:
    for name in WALL_CLOCK_ATTRIBUTES:
        value = state.get(name)
        if type(value) is dict and all(type(v) in (int, float) for v in value.values()):
            state = {**state, name: dict.fromkeys(value, float("nan"))}
    return state


def _plain_members(model) -> tuple[dict[str, bytes], list[str]]:
    """The entries of format version 2 and the class paths they name;
    :class:`~seq2seq_pose._plain.Unsupported` if the model holds an object
    the plain format cannot."""
    net = sys.modules.get("seq2seq_pose.nn._net")  # a network needs torch
    token = net.PLAIN_STATE.set(True) if net is not None else None
    try:
        tree, arrays = _plain.encode(model, _allowed, _without_wall_clock)
    finally:
        if token is not None:
            net.PLAIN_STATE.reset(token)
    try:
        text = json.dumps({"root": tree}, allow_nan=True)
    except (TypeError, ValueError) as exc:  # pragma: no cover - encode checks
        raise _plain.Unsupported(str(exc)) from None
    if len(text) > MAX_SCHEMA_BYTES:  # ASCII: bytes == characters
        raise ValueError(
            f"save_model: the model's {STATE} would be {_mib(len(text))}, more "
            f"than the {_mib(MAX_SCHEMA_BYTES)} load_model reads: it holds large "
            "data as Python lists or dicts rather than numpy arrays"
        )
    members = {STATE: text.encode("utf-8")}
    members.update((name, _plain.npy_bytes(a)) for name, a in arrays.items())
    return members, sorted(_plain.class_paths(tree))


def _skops_members(model) -> tuple[dict[str, bytes], list[str]]:
    """The entry of format version 1 (a skops payload) and its class paths."""
    import skops.io

    from .nn._net import PLAIN_STATE

    token = PLAIN_STATE.set(True)
    try:
        payload = skops.io.dumps(model)
    finally:
        PLAIN_STATE.reset(token)
    payload = _reproducible_skops(payload)
    with zipfile.ZipFile(io.BytesIO(payload)) as inner:
        schema = json.loads(inner.read("schema.json"))
    return {PAYLOAD: payload}, _class_paths(schema)


def save_model(
    model, path, *, metadata: dict | None = None, overwrite: bool = False
) -> None:
    """Write a fitted estimator to ``path`` in the safe format.

    The file is written beside ``path`` and renamed into place once complete:
    a failure part-way (a full disk, Ctrl-C) leaves the old file, or nothing.
    Saving the same fitted model twice writes the same bytes.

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
        ``FileExistsError`` (before anything is serialized), and so does a
        file that appeared at ``path`` while the model was serialized.

    Examples
    --------
    >>> import hashlib, tempfile, pathlib
    >>> from seq2seq_pose import SelectColumns
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> for name in ("a.zip", "b.zip"):
    ...     save_model(SelectColumns(features=["odom.x"]), folder / name)
    >>> (folder / "a.zip").read_bytes() == (folder / "b.zip").read_bytes()
    True
    """
    from ._atomic import atomic_write, check_target

    check_target(path, overwrite=overwrite, owner="save_model")
    try:
        user = json.loads(json.dumps(metadata or {}))
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"save_model: metadata must be JSON-serializable: {exc}"
        ) from None
    try:
        members, classes = _plain_members(model)
        version = FORMAT_VERSION
    except _plain.Unsupported:
        # An object that only skops can write (a function, an object with
        # its own pickling): the format of version 1, which loads as before.
        members, classes = _skops_members(model)
        version = 1
    info = {
        "format": FORMAT,
        "format_version": version,
        "versions": _versions(),
        "class": f"{type(model).__module__}.{type(model).__qualname__}",
        "classes": classes,
        "user": user,
    }
    try:
        text = json.dumps(info, indent=2, sort_keys=True)
    except TypeError as exc:  # keys of mixed types
        raise TypeError(f"save_model: metadata must be JSON-serializable: {exc}")
    data = _zip({METADATA: text.encode("utf-8"), **members})
    with atomic_write(path, "wb", overwrite=overwrite, owner="save_model") as fh:
        view = memoryview(data)
        for start in range(0, len(view), 1 << 20):
            fh.write(view[start : start + (1 << 20)])


def read_metadata(path) -> dict:
    """The ``metadata.json`` of a model file that ``save_model`` wrote.

    Keys: ``format``, ``format_version``, ``versions``, ``class``,
    ``classes`` and ``user`` (the ``metadata`` given to
    :func:`~seq2seq_pose.save_model`).
    """
    path = Path(path)
    try:
        with _opened(path) as (info, _, _):
            return info
    except _NotOurs as exc:
        error = exc.args[0]
        raise error or ReaderError(
            f"{path} is not a seq2seq_pose model file (written by save_model)"
        ) from None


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
        The file is missing, not a regular file, unreadable, not a model
        file, damaged or truncated, would inflate beyond the caps
        (``MAX_TOTAL_BYTES``, ``MAX_MEMBER_BYTES``, ``MAX_SCHEMA_BYTES``, ...),
        references an entry's data twice, has malformed metadata or another
        ``format_version``, or names a class that is not trusted.

    Warns
    -----
    UserWarning
        The file was written by another seq2seq_pose version.
    skorch.exceptions.DeviceWarning
        A network was trained on a device this machine lacks (e.g. CUDA):
        it is loaded on the CPU.
    """
    path = Path(path)
    try:
        with _opened(path) as (info, archive, budget):
            _warn_version(path, info)
            if info["format_version"] == 1:
                payload = archive.read(PAYLOAD)
                return _load_skops(path, payload, budget, trusted)
            return _load_plain(path, archive, trusted)
    except _NotOurs as exc:
        error, pickle = exc.args[0], exc.args[1] if len(exc.args) > 1 else False
        if error is not None and not (trusted and pickle):
            raise error from None
        if not trusted:
            raise ReaderError(
                f"{path} is not a seq2seq_pose model file (written by save_model). "
                "If it is a joblib/pickle file you made yourself, "
                "load_model(path, trusted=True) loads it; pickle can run any "
                "code, so never do that for a file from elsewhere"
            ) from None
    import joblib

    return joblib.load(path)


def _warn_version(path, info: dict) -> None:
    saved = info["versions"].get("seq2seq_pose")
    if saved != __version__:
        warnings.warn(
            f"{path} was saved by seq2seq_pose {saved}, this is seq2seq_pose "
            f"{__version__}: the model may not load or predict the same",
            UserWarning,
            stacklevel=external_stacklevel(),
        )


def _load_plain(path, archive: zipfile.ZipFile, trusted: bool):
    """The estimator of a file of format version 2."""
    tree = _read_json(path, archive, STATE)
    root = tree.get("root") if isinstance(tree, dict) else None
    if not isinstance(root, dict) or root.get("$") != "object":
        raise ReaderError(
            f"{path}: {STATE} has no estimator at its 'root' (not what save_model "
            "writes)"
        )
    found = sorted(_plain.class_paths(tree))
    classes = {p: _trusted_class(p) for p in found}
    untrusted = [p for p, cls in classes.items() if cls is None]
    if untrusted and not trusted:
        raise ReaderError(
            f"{path} names class(es) that seq2seq_pose does not trust: "
            f"{untrusted}. Loading refused; pass trusted=True only if you know "
            "where the file comes from"
        )
    for p in untrusted:
        classes[p] = _import_class(p)
        if classes[p] is None:
            raise ReaderError(f"{path} names a class that does not exist: {p}")
    entries = {i.filename: i for i in archive.infolist()}

    def array(name):
        entry = entries.get(name)
        if entry is None or not name.endswith(".npy"):
            raise _plain.Malformed(f"an array {name[:80]!r} that the file lacks")
        with archive.open(entry) as stream:
            return _plain.read_npy(stream, entry.file_size, name)

    try:
        return _plain.decode(tree["root"], array, classes.__getitem__)
    except (zipfile.BadZipFile, zlib.error, EOFError) as exc:
        raise ReaderError(
            f"{path}: damaged or truncated model file ({type(exc).__name__}: "
            f"{str(exc)[:200]})"
        ) from None
    except RecursionError:
        raise ReaderError(f"{path}: {STATE} is nested too deeply") from None
    except Exception as exc:  # a state its class refuses, a malformed node
        raise ReaderError(
            f"cannot read model {path}: {type(exc).__name__}: {str(exc)[:300]}"
        ) from None


def _load_skops(path, payload: bytes, budget: _Budget, trusted: bool):
    """The estimator of a file of format version 1 (a skops payload)."""
    try:
        entries = _declared_entries(payload)
        if entries is not None and entries > MAX_ENTRIES:
            raise ReaderError(
                f"{path}: {entries} entries (inside {PAYLOAD}), more than a "
                f"model file holds ({MAX_ENTRIES}); refused"
            )
        with zipfile.ZipFile(io.BytesIO(payload)) as inner:
            _check_members(
                path, inner.infolist(), budget, where=PAYLOAD, trusted=trusted
            )
        payload = _renamed(payload)  # class paths of the flat layout
    except ReaderError:
        raise
    except RecursionError:
        raise ReaderError(
            f"cannot read model {path}: RecursionError: the schema inside "
            f"{PAYLOAD} is nested too deeply"
        ) from None
    except (
        ValueError,
        KeyError,
        zipfile.BadZipFile,
        zlib.error,
        EOFError,
        NotImplementedError,
        RuntimeError,
        struct.error,
    ) as exc:
        raise ReaderError(
            f"cannot read model {path}: {type(exc).__name__}: {str(exc)[:200]}"
        ) from None
    import skops.io

    try:
        found = skops.io.get_untrusted_types(data=payload)
    except Exception as exc:  # a corrupt payload
        raise ReaderError(
            f"cannot read model {path}: {type(exc).__name__}: {str(exc)[:200]}"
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
            f"cannot read model {path}: {type(exc).__name__}: {str(exc)[:200]}"
        ) from None


def load_model_bundle(path) -> dict:
    """``{"model", "topics", "inputs"}`` of a pose model's file: the model and
    the topic names and inputs the command line saved beside it (what
    ``seq2seq-pose predict`` reads).

    Raises
    ------
    ReaderError
        The file is not a model file, or its metadata's topics are not names.
    ParameterError
        It holds another estimator than a :class:`~seq2seq_pose.PoseModel`.
    """
    from ._model import PoseModel

    path = Path(path)
    # load_model names the cause: missing, a FIFO, a directory, unreadable ...
    model = load_model(path)  # refuses pickles and untrusted classes
    user = read_metadata(path).get("user") or {}
    topics = user.get("topics")
    if topics is not None and not (
        isinstance(topics, dict)
        and all(isinstance(v, str) for v in [*topics, *topics.values()])
    ):
        raise ReaderError(
            f"{path}: metadata.json: user.topics must map topic names to topic "
            f"names (text), got {str(topics)[:80]!r}"
        )
    if not isinstance(model, PoseModel):
        raise ParameterError(
            f"{path}: holds a {type(model).__name__}, not a PoseModel; predict needs "
            "a pose model"
        )
    return {"model": model, "topics": topics, "inputs": user.get("inputs")}
