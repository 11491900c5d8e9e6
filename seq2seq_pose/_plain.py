"""The plain model format: estimators as JSON and numpy arrays, no code.

An estimator is stored as its class path and its state (what pickle would
store: ``__getstate__``, i.e. the constructor parameters and the fitted
attributes), a tree of JSON nodes; numpy arrays of numbers are ``.npy``
members beside it. Loading reads the tree, refuses any class that the caller
does not allow before constructing anything, and rebuilds each object with
``cls.__new__`` and its own ``__setstate__``: no pickle, no function named by
the file is ever called. Reading it needs only json, zipfile and numpy, so a
model loads without importing skops (nor the scikit-learn estimators it does
not use).

Nodes: ``None``, booleans, integers, floats and text are themselves; a list is
a JSON list; everything else is ``{"$": KIND, ...}``:

``tuple``, ``set``, ``frozenset``
    ``items``: the elements (a set's sorted, so that the file is reproducible).
``dict``
    ``items``: ``[key, value]`` pairs in order (keys of any node kind).
``array``
    ``file``: a ``.npy`` member (numbers, booleans, fixed-width text).
``objects``
    ``shape`` and ``items``: a numpy array of Python objects (column names).
``scalar``
    ``dtype`` and ``value``: a numpy number.
``dtype``
    ``str``: a numpy dtype.
``type``
    ``class``: a class itself (a network's module class).
``object``
    ``class``, ``id`` and ``state``: an estimator; ``{"$": "ref", "id": N}``
    is the same object again.

Examples
--------
>>> import numpy as np
>>> tree, arrays = encode({"a": (1, 2.5), "w": np.arange(3)}, lambda cls: False)
>>> tree["$"], [a.tolist() for a in arrays.values()]
('dict', [[0, 1, 2]])
>>> decode(tree, arrays.__getitem__, lambda path: None)
{'a': (1, 2.5), 'w': array([0, 1, 2])}
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable

import numpy as np

# numpy kinds stored as .npy: booleans, integers, floats, complex, text.
ARRAY_KINDS = "biufcUS"
SCALAR_KINDS = "biuf"


class Unsupported(TypeError):
    """An object that the plain format cannot hold (a function, an object
    with its own pickling, a class that is not allowed)."""


class Malformed(ValueError):
    """A node of a model file that is not what the format writes."""


def class_path(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def _plain_pickling(cls: type) -> bool:
    """Whether ``cls`` pickles as ``__new__`` + ``__getstate__``, which is
    what loading rebuilds."""
    return (
        cls.__reduce_ex__ is object.__reduce_ex__
        and cls.__reduce__ is object.__reduce__
        and not hasattr(cls, "__getnewargs_ex__")
        and not hasattr(cls, "__getnewargs__")
        and "__slots__" not in cls.__dict__
    )


def encode(obj, allowed: Callable[[type], bool]):
    """``(tree, arrays)`` of ``obj``: JSON nodes and ``{member: ndarray}``.

    ``allowed(cls)`` says whether an instance (or the class itself) may be
    stored; :class:`Unsupported` for anything else.
    """
    arrays: dict[str, np.ndarray] = {}
    memo: dict[int, int] = {}
    alive: list = []  # keeps encoded objects alive, so their ids stay unique

    def node(value, where):
        kind = type(value)
        if value is None or kind in (bool, int, str):
            return value
        if kind is float:
            # json writes NaN and Infinity, which json.loads reads back
            return value
        if kind is list:
            return [node(v, f"{where}[{i}]") for i, v in enumerate(value)]
        if kind is tuple:
            return {"$": "tuple", "items": [node(v, where) for v in value]}
        if kind in (set, frozenset):
            try:
                items = sorted(value)
            except TypeError:
                raise Unsupported(f"{where}: a set of unorderable values") from None
            return {"$": kind.__name__, "items": [node(v, where) for v in items]}
        if kind is dict:
            return {
                "$": "dict",
                "items": [
                    [node(k, where), node(v, f"{where}[{k!r}]")]
                    for k, v in value.items()
                ],
            }
        if kind is np.ndarray:
            return _array(value, where)
        if isinstance(value, np.generic) and kind is type(value):
            dtype = value.dtype
            if dtype.kind not in SCALAR_KINDS or dtype.itemsize > 8:
                raise Unsupported(f"{where}: numpy {dtype} scalar")
            return {"$": "scalar", "dtype": dtype.str, "value": value.item()}
        if isinstance(value, np.dtype):
            if value.kind not in ARRAY_KINDS or value.fields is not None:
                raise Unsupported(f"{where}: numpy dtype {value}")
            return {"$": "dtype", "str": value.str}
        if isinstance(value, type):
            if not allowed(value):
                raise Unsupported(f"{where}: class {class_path(value)}")
            return {"$": "type", "class": class_path(value)}
        return _object(value, where)

    def _array(value, where):
        if id(value) in memo:
            return {"$": "ref", "id": memo[id(value)]}
        if value.dtype.kind in ARRAY_KINDS and value.dtype.fields is None:
            name = f"arrays/{len(arrays)}.npy"
            arrays[name] = value
            memo[id(value)] = len(memo)
            alive.append(value)
            return {"$": "array", "file": name, "id": memo[id(value)]}
        if value.dtype == object:
            return {
                "$": "objects",
                "shape": list(value.shape),
                "items": [node(v, where) for v in value.ravel(order="C").tolist()],
            }
        raise Unsupported(f"{where}: numpy array of {value.dtype}")

    def _object(value, where):
        cls = type(value)
        if id(value) in memo:
            return {"$": "ref", "id": memo[id(value)]}
        if not allowed(cls) or not _plain_pickling(cls):
            raise Unsupported(f"{where}: {class_path(cls)}")
        state = value.__getstate__()
        if type(state) is not dict:
            raise Unsupported(f"{where}: {class_path(cls)} has a state of its own")
        memo[id(value)] = number = len(memo)
        alive.append(value)
        alive.append(state)
        return {
            "$": "object",
            "class": class_path(cls),
            "id": number,
            "state": node(state, f"{where}.{cls.__name__}"),
        }

    try:
        tree = node(obj, "model")
    except RecursionError:
        raise Unsupported("model: nested too deeply") from None
    return tree, arrays


def npy_bytes(array: np.ndarray) -> bytes:
    """``array`` in the ``.npy`` format (no pickle)."""
    buffer = io.BytesIO()
    np.save(buffer, array, allow_pickle=False)
    return buffer.getvalue()


def read_npy(stream, size: int, name: str) -> np.ndarray:
    """The array of a ``.npy`` member of ``size`` bytes, read from ``stream``.

    The header is parsed by numpy (bounded, no eval); the array is allocated
    only once its shape and dtype are found to match ``size`` exactly, so a
    header declaring more data than the member holds allocates nothing.
    """
    fmt = np.lib.format
    try:
        version = fmt.read_magic(stream)
        if version == (1, 0):
            shape, fortran, dtype = fmt.read_array_header_1_0(stream)
        elif version == (2, 0):
            shape, fortran, dtype = fmt.read_array_header_2_0(stream)
        else:
            raise Malformed(f"{name}: .npy version {version}")
    except ValueError as exc:
        raise Malformed(f"{name}: not a .npy array ({exc})") from None
    if dtype.hasobject or dtype.kind not in ARRAY_KINDS or dtype.fields is not None:
        raise Malformed(f"{name}: an array of {dtype}, which the format never writes")
    count = math.prod(shape)
    header = stream.tell()
    if count * dtype.itemsize != size - header:
        raise Malformed(
            f"{name}: its header says {shape} of {dtype}, its data has "
            f"{size - header} bytes"
        )
    array = np.empty(count, dtype)
    view = memoryview(array).cast("B") if array.nbytes else b""
    got = 0
    while got < array.nbytes:
        n = stream.readinto(view[got:])
        if not n:
            raise Malformed(f"{name}: truncated array data")
        got += n
    return array.reshape(shape, order="F" if fortran else "C")


def class_paths(tree) -> set[str]:
    """Every class path a tree names (instances and classes)."""
    found = set()
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, list):
            stack.extend(node)
        elif isinstance(node, dict):
            if node.get("$") in ("object", "type") and isinstance(node.get("class"), str):
                found.add(node["class"])
            stack.extend(node.values())
    return found


def decode(tree, array: Callable[[str], np.ndarray], resolve: Callable[[str], type]):
    """The object of ``tree``; ``array(member)`` reads a ``.npy`` member and
    ``resolve(path)`` gives the class of a class path (the caller allows or
    refuses it). :class:`Malformed` for anything the format does not write."""
    memo: dict[int, object] = {}

    def items(node, kind):
        value = node.get("items")
        if type(value) is not list:
            raise Malformed(f"a {kind} node without a list of items")
        return value

    def build(node):
        if node is None or type(node) in (bool, int, float, str):
            return node
        if type(node) is list:
            return [build(v) for v in node]
        if type(node) is not dict:
            raise Malformed(f"a node of type {type(node).__name__}")
        kind = node.get("$")
        if kind == "tuple":
            return tuple(build(v) for v in items(node, kind))
        if kind == "set":
            return {build(v) for v in items(node, kind)}
        if kind == "frozenset":
            return frozenset(build(v) for v in items(node, kind))
        if kind == "dict":
            out = {}
            for pair in items(node, kind):
                if type(pair) is not list or len(pair) != 2:
                    raise Malformed("a dict item that is not a [key, value] pair")
                out[build(pair[0])] = build(pair[1])
            return out
        if kind == "array":
            name = node.get("file")
            if type(name) is not str:
                raise Malformed("an array node without a file name")
            value = array(name)
            _remember(node, value)
            return value
        if kind == "objects":
            shape = node.get("shape")
            if type(shape) is not list or not all(
                type(n) is int and n >= 0 for n in shape
            ):
                raise Malformed("an object array without a valid shape")
            flat = [build(v) for v in items(node, kind)]
            if len(flat) != math.prod(shape):
                raise Malformed(f"an object array of shape {shape} with {len(flat)} items")
            out = np.empty(len(flat), dtype=object)
            out[:] = flat
            return out.reshape(shape)
        if kind == "scalar":
            dtype = _dtype(node.get("dtype"), SCALAR_KINDS)
            value = node.get("value")
            if type(value) not in (bool, int, float):
                raise Malformed("a numpy scalar without a number")
            try:
                return dtype.type(value)
            except (OverflowError, ValueError):
                raise Malformed(f"{value!r} is no {dtype}") from None
        if kind == "dtype":
            return _dtype(node.get("str"), ARRAY_KINDS)
        if kind == "type":
            return resolve(_class(node))
        if kind == "object":
            cls = resolve(_class(node))
            obj = cls.__new__(cls)
            _remember(node, obj)
            state = build(node.get("state"))
            if type(state) is not dict or not all(type(k) is str for k in state):
                raise Malformed(f"the state of a {node['class']} is not a table")
            setstate = getattr(obj, "__setstate__", None)
            if setstate is not None:
                setstate(state)
            else:
                obj.__dict__.update(state)
            return obj
        if kind == "ref":
            number = node.get("id")
            if type(number) is not int or number not in memo:
                raise Malformed(f"a reference to an unknown object {number!r}")
            return memo[number]
        raise Malformed(f"a node of unknown kind {str(kind)[:40]!r}")

    def _remember(node, value):
        number = node.get("id")
        if number is not None:
            if type(number) is not int or number in memo:
                raise Malformed(f"an object id {number!r} that is not new")
            memo[number] = value

    return build(tree)


def _class(node) -> str:
    path = node.get("class")
    if type(path) is not str or "." not in path:
        raise Malformed(f"a class path {str(path)[:80]!r}")
    return path


def _dtype(text, kinds) -> np.dtype:
    if type(text) is not str or len(text) > 16:
        raise Malformed(f"a dtype {str(text)[:40]!r}")
    try:
        dtype = np.dtype(text)
    except TypeError:
        raise Malformed(f"a dtype {text!r}") from None
    if dtype.kind not in kinds or dtype.fields is not None or dtype.hasobject:
        raise Malformed(f"a dtype {text!r}, which the format never writes")
    return dtype
