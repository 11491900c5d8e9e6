"""Hypothesis strategies of malformed inputs for the bad-input suite
(``tests/test_bad_input_*.py``).

Each strategy draws small objects (a few rows, a few beams) so that hundreds of
examples run in seconds. Where the test needs to know what was broken, the
strategy returns it next to the object (a ``Stamps``, ``Frame`` or ``Params``
record), so the test can predict "must work" or "must raise, naming this topic"
(or parameter).

Finite values stay within +-1e12: far beyond any physical reading, yet far from
float64 overflow, whose cases have their own (xfail) tests.
"""

from __future__ import annotations

import string
from typing import NamedTuple

import numpy as np
import pandas as pd
from hypothesis import strategies as st

from seq2seq_pose.recording import range_field

BIG = 1e12
SPECIALS = (np.nan, np.inf, -np.inf)


def rarely(one_in: int):
    """True about one time in ``one_in``.

    A coin of ``st.sampled_from``, False first: hypothesis favours and shrinks
    towards the first element (``st.integers(0, k) == 0`` would be True far
    more often than one time in ``k + 1``).
    """
    return st.sampled_from([False] * (one_in - 1) + [True])


def mostly(good, bad, one_in: int = 8):
    """Strategy ``good``, except about one time in ``one_in``: ``bad``."""
    return rarely(one_in).flatmap(lambda is_bad: bad if is_bad else good)


finite = st.floats(-BIG, BIG, allow_nan=False, allow_infinity=False)
special = st.sampled_from(SPECIALS)
# Laser readings: plausible ones, and every kind of invalid one.
reading = st.one_of(
    st.floats(0.0, 8.0),
    st.floats(0.0, 8.0),
    st.sampled_from([0.0, -1.0, -BIG, BIG, 1e9, *SPECIALS]),
)
# A name that is not one of the toolkit's: for unknown topics, keys, patterns.
junk_name = st.text(string.ascii_lowercase + "_.*", min_size=1, max_size=6)
# Values of any type, for parameters and configs of the wrong type.
any_scalar = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-3, 3),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=4),
)
any_value = st.one_of(
    any_scalar,
    st.lists(any_scalar, max_size=3),
    st.dictionaries(st.text(max_size=3), any_scalar, max_size=2),
)

# Stamp defects. "fatal" ones must be refused (RecordingError naming the
# topic); the others are repaired with a DataWarning or taken as they are.
FATAL_STAMPS = ("nonfinite", "text")
STAMP_KINDS = (
    "clean",
    "backwards",
    "repeat",
    "hours",
    "int",
    "numeric_text",
    *FATAL_STAMPS,
)


class Stamps(NamedTuple):
    values: object  # what goes into the frame's "stamp" column
    kind: str


@st.composite
def stamps(draw, n: int, kinds=STAMP_KINDS) -> Stamps:
    """``n`` stamps with one defect of ``kinds``."""
    fatal = [k for k in kinds if k in FATAL_STAMPS]
    repaired = [k for k in kinds if k not in FATAL_STAMPS]
    pick = mostly(st.sampled_from(repaired), st.sampled_from(fatal or repaired), 10)
    kind = draw(pick) if n else "clean"
    start = draw(st.sampled_from([0.0, 0.013, 1e3, 1.6e9]))
    steps = draw(st.lists(st.floats(1e-3, 2.0), min_size=n, max_size=n))
    base = start + np.cumsum(steps) if n else np.zeros(0)
    values: object = base
    if kind == "backwards" and n >= 2:
        values = base[draw(st.permutations(range(n)))]
    elif kind == "repeat" and n >= 2:
        i = draw(st.integers(1, n - 1))
        values = base.copy()
        values[i] = values[i - 1]
    elif kind == "hours" and n >= 2:
        i = draw(st.integers(1, n - 1))
        values = base.copy()
        values[i:] += 3600.0 * draw(st.integers(1, 48))
    elif kind == "int":
        values = np.round(base).astype(np.int64) + np.arange(n)
    elif kind == "numeric_text":
        values = np.array([repr(float(v)) for v in base], dtype=object)
    elif kind == "nonfinite":
        values = base.copy()
        values[draw(st.integers(0, n - 1))] = draw(special)
    elif kind == "text":
        values = np.array([repr(float(v)) for v in base], dtype=object)
        values[draw(st.integers(0, n - 1))] = draw(st.sampled_from(["", "t", "1,5"]))
    return Stamps(values, kind)


def finite_array(draw, shape, one_in: int = 4, elements=finite) -> np.ndarray:
    """A float64 array of ``elements``; one time in ``one_in`` one entry is
    NaN or +-inf."""
    size = int(np.prod(shape))
    arr = np.array(
        draw(st.lists(elements, min_size=size, max_size=size)), dtype=np.float64
    ).reshape(shape)
    if size and draw(rarely(one_in)):
        arr.flat[draw(st.integers(0, size - 1))] = draw(special)
    return arr


# ------------------------------------------------------------------ topic frames
LASER_GEOMETRY = {
    "angle_min": -1.5,
    "angle_increment": 0.01,
    "range_min": 0.02,
    "range_max": 6.0,
}


def quaternion_rows(n: int):
    """``n`` valid quaternions (never all zero, never tiny or huge)."""
    yaw = st.floats(-np.pi, np.pi)
    scale = st.sampled_from([1.0, 1.0, 0.5, 2.0, 1e-3, 1e3])
    return st.lists(st.tuples(yaw, scale), min_size=n, max_size=n).map(
        lambda rows: np.array(
            [[0.0, 0.0, s * np.sin(a / 2), s * np.cos(a / 2)] for a, s in rows]
        ).reshape(n, 4)
    )


class Frame(NamedTuple):
    frame: object  # a DataFrame, or a non-DataFrame stand-in
    fatal: bool  # must a check of this topic fail?


def _column(draw, n: int, elements) -> np.ndarray:
    return np.array(draw(st.lists(elements, min_size=n, max_size=n)), dtype=np.float64)


@st.composite
def topic_frame(
    draw, kind: str, max_rows: int = 6, stamp_kinds=STAMP_KINDS, broken=True
) -> Frame:
    """A frame of ``kind`` ("laser", "odom", "encoders", "ground_truth",
    "other"), possibly broken (``broken``): stamps, dtypes, emptiness, or not a
    DataFrame at all."""
    bad_shapes = st.sampled_from(
        ["empty", "no_stamp", "list", "ndarray", "series", "none"]
    )
    shape = draw(mostly(st.just("ok"), bad_shapes, 6)) if broken else "ok"
    n = 0 if shape == "empty" else draw(st.integers(1, max_rows))
    s = draw(stamps(n, stamp_kinds))
    data: dict = {"stamp": s.values}
    if kind == "laser":
        width = draw(st.integers(1, 5))
        for i in range(width):
            data[range_field(i)] = _column(draw, n, reading)
    elif kind == "odom":
        for field in ("x", "y", "vx", "vy", "wz"):
            data[field] = finite_array(draw, (n,), 3)
        q = draw(quaternion_rows(n))
        if n and draw(rarely(4)):  # a NaN in one quaternion
            q[draw(st.integers(0, n - 1)), draw(st.integers(0, 3))] = np.nan
        for j, field in enumerate(("qx", "qy", "qz", "qw")):
            data[field] = q[:, j]
    elif kind == "encoders":
        ints = st.integers(-(2**40), 2**40)
        for k in range(1, 5):
            data[f"ticks_{k}"] = np.array(
                draw(st.lists(ints, min_size=n, max_size=n)), dtype=np.int64
            )
    elif kind == "ground_truth":
        for field in ("x", "y", "yaw"):
            data[field] = finite_array(draw, (n,), 3)
    else:  # fields of odd dtypes, passed through by the sync
        data["label"] = np.array(
            draw(st.lists(st.text(max_size=3), min_size=n, max_size=n)), dtype=object
        )
        data["flag"] = np.array(draw(st.lists(st.booleans(), min_size=n, max_size=n)))
        data["count"] = pd.array(
            draw(
                st.lists(
                    st.one_of(st.none(), st.integers(-5, 5)), min_size=n, max_size=n
                )
            ),
            dtype="Int64",
        )
    frame = pd.DataFrame(data)
    if kind == "laser":
        frame.attrs.update(LASER_GEOMETRY)
    fatal = shape != "ok" or s.kind in FATAL_STAMPS
    stand_in = {
        "no_stamp": frame.drop(columns="stamp"),
        "list": frame.to_numpy().tolist(),
        "ndarray": frame.to_numpy(),
        "series": frame["stamp"],
        "none": None,
    }
    return Frame(stand_in.get(shape, frame), fatal)


def widen(frame: pd.DataFrame, extra: int) -> pd.DataFrame:
    """``frame`` followed by its own rows, shifted in time, with ``extra`` more
    beams: a laser whose beam count changes mid-run (earlier rows NaN-padded)."""
    later = frame.copy()
    later["stamp"] = pd.to_numeric(later["stamp"]) + 1e4
    n = sum(c.startswith("range_") for c in frame.columns)
    for i in range(n, n + extra):
        later[range_field(i)] = 1.0 + 0.1 * i
    out = pd.concat([frame, later], ignore_index=True)
    out.attrs = dict(frame.attrs)
    return out


# ------------------------------------------------------------------ synchronized frames
@st.composite
def synchronized_frame(draw, max_rows: int = 5):
    """A synchronized frame with laser topics ``scan`` / ``scan2`` (1-12 beams
    of any readings), odometry columns, and ``attrs["laser"]`` limits that may
    be missing or invalid. Returns ``(frame, widths)``."""
    n = draw(st.integers(0, max_rows))
    data = {"stamp": np.arange(n, dtype=np.float64)}
    data["odom.x"] = finite_array(draw, (n,), 3)
    widths = {}
    laser = {}
    for topic in draw(st.sets(st.sampled_from(["scan", "scan2"]))):
        widths[topic] = draw(st.integers(1, 12))
        for i in range(widths[topic]):
            data[f"{topic}.{range_field(i)}"] = _column(draw, n, reading)
        limits = draw(
            mostly(
                st.just("ok"),
                st.sampled_from(["missing", "nan", "reversed", "negative", "text"]),
                5,
            )
        )
        lo, hi = {
            "ok": (0.02, 6.0),
            "nan": (np.nan, 6.0),
            "reversed": (6.0, 0.02),
            "negative": (-1.0, 6.0),
            "text": ("near", 6.0),
        }.get(limits, (None, None))
        if lo is not None:
            laser[topic] = {
                "angle_min": -1.5,
                "angle_increment": 0.01,
                "range_min": lo,
                "range_max": hi,
            }
    frame = pd.DataFrame(data)
    frame.attrs["laser"] = laser
    return frame, widths


# ------------------------------------------------------------------ text files
def carmen_line(kind: str, n_beams: int, stamp: float) -> list[str]:
    """Tokens of a well-formed CARMEN line."""
    t = f"{stamp:.6f}"
    if kind in ("FLASER", "RLASER"):
        ranges = [f"{1.0 + 0.1 * i:.2f}" for i in range(n_beams)]
        return [kind, str(n_beams), *ranges, *["0.1"] * 6, t, "host", t]
    if kind == "ODOM":
        return ["ODOM", "0.1", "0.2", "0.3", "0.5", "0.1", "0.0", t, "host", t]
    if kind == "TRUEPOS":
        return ["TRUEPOS", *["0.1"] * 6, t, "host", t]
    # ROBOTLASER1 with n_beams ranges and no remissions
    ranges = [f"{1.0 + 0.1 * i:.2f}" for i in range(n_beams)]
    head = ["ROBOTLASER1", "0", "-1.0", "2.0", "1.0", "30.0", "0.01", "0"]
    tail = ["0", "0.1", "0.0", *["0.2"] * 9, t, "host", t]
    return [*head, str(n_beams), *ranges, *tail]


LINE_DEFECTS = (
    "drop",
    "extra",
    "text",
    "nan",
    "inf",
    "count",
    "truncate",
    "comment",
    "blank",
    "unknown",
)


@st.composite
def carmen_log(draw):
    """A CARMEN log as text with a few defective lines. Returns
    ``(text, defects)``; the defects are the names in ``LINE_DEFECTS``."""
    n_beams = draw(st.integers(1, 4))
    lines, defects = [], []
    for i in range(draw(st.integers(0, 8))):
        kind = draw(
            st.sampled_from(["FLASER", "RLASER", "ODOM", "TRUEPOS", "ROBOTLASER1"])
        )
        tokens = carmen_line(kind, n_beams, 10.0 + 0.1 * i)
        defect = draw(mostly(st.just("none"), st.sampled_from(LINE_DEFECTS), 5))
        j = draw(st.integers(1, len(tokens) - 1))
        if defect == "drop":
            del tokens[j]
        elif defect == "extra":
            tokens.insert(j, "0.0")
        elif defect == "text":
            tokens[j] = "abc"
        elif defect in ("nan", "inf"):
            tokens[j] = defect
        elif defect == "count":
            if kind in ("ODOM", "TRUEPOS"):
                defect = "none"  # no count to break
            else:
                tokens[1 if kind != "ROBOTLASER1" else 8] = str(n_beams + 1)
        elif defect == "truncate":
            tokens = tokens[:j]
        elif defect == "comment":
            tokens = ["#", *tokens]
        elif defect == "blank":
            tokens = []
        elif defect == "unknown":
            tokens = ["NEFF", *tokens[1:]]
        lines.append(" ".join(tokens))
        defects.append(defect)
    return "\n".join(lines) + draw(st.sampled_from(["", "\n"])), defects


# Finite, and never so small that a square underflows (see the xfail tests).
moderate = st.one_of(st.just(0.0), st.floats(1e-6, BIG), st.floats(-BIG, -1e-6))


def number_line(n_fields: int, sep: str = " "):
    """A line of ``n_fields`` numbers, one time in three with a defect (a
    missing or extra field, text, NaN, inf, an empty field) for TUM,
    relations and OptiOdom files."""
    number = moderate.map(lambda v: f"{v:.6g}")
    clean = st.lists(number, min_size=n_fields, max_size=n_fields)
    bad_token = st.sampled_from(["nan", "inf", "-inf", "x", "", "1e999", "0x1"])

    @st.composite
    def broken(draw):
        tokens = draw(clean)
        k = draw(st.integers(0, n_fields - 1))
        defect = draw(st.sampled_from(["token", "drop", "extra", "none"]))
        if defect == "token":
            tokens[k] = draw(bad_token)
        elif defect == "drop":
            del tokens[k]
        elif defect == "extra":
            tokens.insert(k, draw(number))
        else:
            tokens = []
        return tokens

    return mostly(clean, broken(), 3).map(sep.join)


garbage_bytes = st.one_of(
    st.binary(max_size=64),
    st.just(b""),
    st.just(b"\x1f\x8b\x08\x00garbage"),  # a gzip header, then nothing valid
    st.just("é".encode("latin-1") * 5),
)


# ------------------------------------------------------------- estimator parameters
class Params(NamedTuple):
    params: dict  # keyword arguments of the estimator
    bad: list  # names whose value must be refused
    maybe: list  # names whose value may work, or be refused naming the name


@st.composite
def estimator_params(draw, table: dict, one_in: int = 12) -> Params:
    """Keyword arguments from ``table``: name -> ``(good, bad)`` or ``(good,
    bad, maybe)`` lists of values. Each name gets a good value, except about
    one time in ``one_in`` a bad or (where listed) a "maybe" value."""
    params, bad, maybe = {}, [], []
    for name, values in table.items():
        good, wrong, risky = (*values, [])[:3]
        pick = draw(rarely(one_in)) and (wrong or risky)
        if not pick:
            params[name] = draw(st.sampled_from(good))
            continue
        value = draw(st.sampled_from([*wrong, *risky]))
        params[name] = value
        # ``in`` would compare with ==: NaN and arrays need identity
        (bad if any(value is w for w in wrong) else maybe).append(name)
    return Params(params, bad, maybe)


def token_ids(draw, shape, low: int = 4, high: int = 15) -> np.ndarray:
    """Token ids of ``shape`` (int64) past the reserved ids 0-3."""
    size = int(np.prod(shape))
    ids = draw(st.lists(st.integers(low, high), min_size=size, max_size=size))
    return np.array(ids, dtype=np.int64).reshape(shape)


# ------------------------------------------------------- issue 16: hostile inputs
def _members(data: bytes) -> dict:
    import io
    import zipfile

    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        return {name: archive.read(name) for name in archive.namelist()}


def zip_bytes(members: dict) -> bytes:
    """A deflated zip of ``{name: bytes}``."""
    import io
    import zipfile

    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return buffer.getvalue()


MODEL_DEFECTS = (
    "flip",
    "truncate",
    "cut_middle",
    "payload_bomb",
    "metadata_bomb",
    "inner_bomb",
    "fan_out",
    "schema_bomb",
    "deep_json",
    "versions",
    "missing_key",
    "user",
    "format_version",
    "classes",
)
not_a_table = st.one_of(
    st.none(), st.integers(), st.text(max_size=5), st.lists(st.integers(), max_size=2)
)


def fan_out_zip(members: dict, copies: int, same_name: bool, size: int) -> bytes:
    """A zip of ``members`` plus one entry of ``size`` zero bytes whose data
    the central directory references ``copies`` times more (the fan-out bomb
    of issue 24: per-entry caps pass, the total inflates ``copies`` times)."""
    import copy
    import io
    import zipfile

    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
        archive.writestr("arrays/bomb.npy", bytes(size))
        base = archive.getinfo("arrays/bomb.npy")
        for i in range(copies):
            clone = copy.copy(base)
            if not same_name:
                clone.filename = clone.orig_filename = f"arrays/bomb{i}.npy"
            archive.filelist.append(clone)
    return buffer.getvalue()


def json_bomb(mib: int) -> bytes:
    """Valid JSON of ``mib`` MiB (a list of zeros) that compresses ~1000:1:
    the inner-schema bomb of issue 24."""
    n = (mib << 20) // 2
    return b'{"root": [' + b"0," * n + b"0]}"


@st.composite
def hostile_model(draw, original: bytes):
    """The bytes of a model file ``save_model`` wrote (``original``, either
    format version), damaged one way. Returns ``(data, defect)``: a defect of
    ``MODEL_DEFECTS``; all but ``flip`` (which may hit a byte nothing reads)
    must be refused."""
    import json

    defect = draw(st.sampled_from(MODEL_DEFECTS))
    if defect == "flip":
        data = bytearray(original)
        data[draw(st.integers(0, len(data) - 1))] ^= draw(st.integers(1, 255))
        return bytes(data), defect
    if defect == "truncate":
        return original[: draw(st.integers(0, len(original) - 1))], defect
    if defect == "cut_middle":  # the central directory points past the data
        directory = original.find(b"PK\x01\x02")
        keep = draw(st.integers(0, directory - 1))
        return original[:keep] + original[directory:], defect
    members = _members(original)
    skops = "model.skops" in members
    payload = "model.skops" if skops else "model.json"
    mib = 1 << 20
    if defect == "payload_bomb":
        members[payload] = bytes(draw(st.integers(2, 64)) * mib)
    elif defect == "metadata_bomb":
        size = draw(st.integers(9, 40)) * mib
        members["metadata.json"] = b'{"pad": "' + b" " * size + b'"}'
    elif defect == "inner_bomb" and skops:
        inner = _members(members["model.skops"])
        inner[draw(st.sampled_from(sorted(inner)))] = bytes(
            draw(st.integers(2, 16)) * mib
        )
        members["model.skops"] = zip_bytes(inner)
    elif defect == "inner_bomb":  # an array header declaring TBs
        name = draw(st.sampled_from(sorted(n for n in members if n.endswith(".npy"))))
        header = b"{'descr': '<f8', 'fortran_order': False, 'shape': (%d,), }" % (
            draw(st.integers(1 << 30, 1 << 40))
        )
        header += b" " * (117 - len(header)) + b"\n"  # 10 + 118 bytes
        members[name] = b"\x93NUMPY\x01\x00v\x00" + header + bytes(64)
    elif defect == "fan_out":
        copies = draw(st.sampled_from([2, 30, 3000]))
        data = fan_out_zip(members, copies, draw(st.booleans()), mib)
        return data, defect
    elif defect == "schema_bomb":  # past the 8 MiB caps
        bomb = json_bomb(draw(st.integers(9, 32)))
        if skops:
            inner = _members(members["model.skops"])
            inner["schema.json"] = bomb
            members["model.skops"] = zip_bytes(inner)
        else:
            members["model.json"] = bomb
    elif defect == "deep_json":
        depth = draw(st.sampled_from([1000, 100_000, 200_000]))
        opener, closer = draw(st.sampled_from([("[", "]"), ('{"a":', "}")]))
        members["metadata.json"] = (
            '{"format": "seq2seq_pose.model", "x": '
            + opener * depth
            + "1"
            + closer * depth
            + "}"
        ).encode()
    else:
        info = json.loads(members["metadata.json"])
        if defect == "versions":
            info["versions"] = draw(not_a_table)
        elif defect == "missing_key":
            del info[draw(st.sampled_from(["versions", "user", "class", "classes"]))]
        elif defect == "user":
            info["user"] = draw(not_a_table)
        elif defect == "format_version":
            own = info["format_version"]
            info["format_version"] = draw(
                st.one_of(
                    st.integers().filter(lambda v: v != own),
                    st.booleans(),
                    st.floats(),
                    st.text(max_size=3),
                    st.none(),
                )
            )
        elif defect == "classes":
            info["classes"] = [*info["classes"], draw(st.integers())]
        members["metadata.json"] = json.dumps(info).encode()
    return zip_bytes(members), defect


class FaultyFile:
    """A file object whose ``fail_at``-th ``write`` writes half its chunk and
    raises ``exc`` (a full disk, a file-size limit, Ctrl-C); ``counter[0]``
    counts the writes of every FaultyFile sharing it."""

    def __init__(self, fh, counter: list, fail_at: int, exc: BaseException | None):
        self._fh, self._counter, self._fail_at, self._exc = fh, counter, fail_at, exc

    def write(self, data):
        self._counter[0] += 1
        if self._exc is not None and self._counter[0] == self._fail_at:
            self._fh.write(data[: len(data) // 2])
            raise self._exc
        return self._fh.write(data)

    def __getattr__(self, name):
        return getattr(self._fh, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._fh.close()


def write_faults():
    """``(fail_at, exc)``: the write call to fail and what it raises."""
    import errno

    excs = st.sampled_from(
        [
            lambda: OSError(errno.ENOSPC, "No space left on device"),
            lambda: OSError(errno.EFBIG, "File too large"),
            lambda: KeyboardInterrupt(),
            lambda: MemoryError(),
        ]
    ).map(lambda make: make())
    return st.tuples(st.integers(1, 40), excs)


SCAN_HEADER_DEFECTS = ("none", "swap", "suffix", "letter", "gap", "duplicate", "drop")


@st.composite
def scan_csv_header(draw, n_beams: int):
    """The ``field.ranges*`` columns of a LaserScan export with ``n_beams``
    beams, one perhaps misspelt. Returns ``(columns, defect)``; every
    defect but ``none`` and ``swap`` (column order does not matter) cuts the
    scan short unless refused."""
    columns = [f"field.ranges{i}" for i in range(n_beams)]
    defect = draw(st.sampled_from(SCAN_HEADER_DEFECTS))
    k = draw(st.integers(1, n_beams - 1))  # ranges0 kept: the layout's marker
    if defect == "swap":
        columns[k - 1], columns[k] = columns[k], columns[k - 1]
    elif defect == "suffix":
        columns[k] += draw(st.sampled_from(["S", "s", "_", "x", ".0"]))
    elif defect == "letter":
        columns[k] = "field.ranges" + draw(st.sampled_from(["S", "O", "l", "I"]))
    elif defect == "gap":
        columns[k] = f"field.ranges{n_beams + draw(st.integers(0, 5))}"
    elif defect == "duplicate":
        columns[k] = columns[draw(st.integers(0, k - 1))]
    elif defect == "drop" and k < n_beams - 1:
        del columns[k]
    elif defect == "drop":
        defect = "none"  # the last column dropped: a shorter, valid scan
        del columns[k]
    return columns, defect


ROS_TIME_LIMIT_NS = 2**32 * 10**9
# header stamps in ns: ROS time (0 to 2**32 s) or far outside it
header_stamp_ns = st.one_of(
    st.integers(0, ROS_TIME_LIMIT_NS - 1),
    st.sampled_from(
        [2**64 - 1, 2**63 - 1, 2**63, -1, -(2**63), ROS_TIME_LIMIT_NS, 0, 10**18]
    ),
    st.integers(-(2**70), 2**70),
)
non_finite_token = st.sampled_from(["nan", "NaN", "inf", "-inf", "Infinity"])
# numbers as Python writes them with digit separators: never data
underscore_number = st.from_regex(r"\A-?[0-9]{1,3}(_[0-9]{1,3})+(\.[0-9]{1,3})?\Z")

SPECIAL_FILES = ("fifo", "zero", "loop", "folder")
# a config value that tomllib cannot turn into data: an integer beyond
# Python's 4300-digit limit, or arrays / inline tables nested too deeply
hostile_toml_value = st.one_of(
    st.integers(4301, 6000).map(lambda n: "9" * n),
    st.tuples(
        st.sampled_from([("[", "]"), ("{a=", "}")]), st.integers(3000, 100_000)
    ).map(lambda t: t[0][0] * t[1] + "1" + t[0][1] * t[1]),
)


# ------------------------------------------- issue 24: readers and CLI outputs
# (the inputs engineer's block: gzip bombs, outputs that appear mid-run,
# values no robot produces)
class GzipBomb(NamedTuple):
    """Gzip bytes of ``members`` copies of ``chunk`` (a multi-member gzip
    file: small to write, gigabytes to inflate)."""

    data: bytes
    kind: str  # "zeros", "newlines", "lines" (valid CARMEN lines), "long_line"
    inflated: int  # bytes once inflated


_BOMB_CHUNKS = {
    "zeros": b"\0",
    "newlines": b"\n",
    "lines": b"ODOM 0 0 0 0 0 0 1.0 host 1.0\n",
    "long_line": b"0 ",
}


@st.composite
def gzip_bomb(draw, min_inflated: int = 9 << 20) -> GzipBomb:
    """A gzip bomb that inflates to between ``min_inflated`` bytes and 2 GiB."""
    import gzip

    kind = draw(st.sampled_from(sorted(_BOMB_CHUNKS)))
    unit = _BOMB_CHUNKS[kind]
    chunk = unit * ((1 << 20) // len(unit))  # about 1 MiB inflated
    member = gzip.compress(chunk, 9)
    members = draw(st.integers(-(-min_inflated // len(chunk)), 2048))
    return GzipBomb(member * members, kind, members * len(chunk))


# The moment a file appears at an output's path while a command runs: before
# the work starts, during it, or just before the output is published.
MID_RUN_MOMENTS = ("before", "during", "publish")
mid_run_output = st.tuples(
    st.sampled_from(MID_RUN_MOMENTS),
    st.sampled_from(["file", "symlink", "folder"]),
)


class NonPhysical(NamedTuple):
    """A value of one field of one message that no robot produces."""

    field: str  # "sec", "nanosec", "range", "quaternion"
    message: int
    value: float


@st.composite
def non_physical_value(draw, n_messages: int = 5) -> NonPhysical:
    """A header stamp, laser range or quaternion component no robot writes:
    negative seconds (a ROS 1 ``0xFFFFFFFF`` read as -1), seconds more than a
    week from the others (a flipped high bit), nanoseconds of 1e9 or more, a
    negative range (-0.518 m ... -2e38 m), a quaternion far from unit norm."""
    field = draw(st.sampled_from(["sec", "sec_far", "nanosec", "range", "quaternion"]))
    message = draw(st.integers(0, n_messages - 1))
    value = {
        "sec": st.sampled_from([-1, -(2**31), -2]),
        "sec_far": st.integers(20, 30).map(lambda bit: float(1 << bit)),
        "nanosec": st.integers(10**9, 2**32 - 1),
        "range": st.one_of(
            st.floats(-3e38, -1e-3), st.sampled_from([-0.518, -2e38, -1.0])
        ),
        "quaternion": st.one_of(
            st.floats(-1e300, -2.0), st.floats(2.0, 1e300), st.just(-5.5e303)
        ),
    }[field]
    return NonPhysical(field, message, float(draw(value)))
