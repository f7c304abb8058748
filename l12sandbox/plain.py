"""Plain data across the process boundary: what a student's function returned, as JSON-safe values.

Each call's arguments (trusted grader to sandbox) and each value the student's function returns (sandbox to
trusted grader) travel as :func:`encode` makes them, and are rebuilt with :func:`decode`. Only numbers,
strings, None, numpy arrays and scalars of numeric dtypes, and lists, tuples and dicts of those survive;
anything else (a class of the student's, an object with a custom ``__array__``) becomes an :class:`Opaque`
stand-in that the checker reports as a wrong type. Nothing is ever unpickled, and float bits are kept
exactly (arrays travel as base64 of their bytes).
"""

from __future__ import annotations

import base64
import struct

import numpy as np

from .protocol import ProtocolError

__all__ = ["Opaque", "ProtocolError", "decode", "encode"]

#: dtype kinds that travel as arrays: bool, signed and unsigned int, float, complex
_KINDS = "biufc"
#: nesting and size limits: a deeper or bigger value is opaque
MAX_DEPTH = 8
MAX_ITEMS = 1_000_000
MAX_TEXT = 10_000


class Opaque:
    """Stands in for a value that cannot cross as plain data; its ``repr`` is the original's, cut short."""

    def __init__(self, type_name: str, text: str):
        self.type_name = type_name
        self.text = text

    def __repr__(self) -> str:
        """Show the original's repr."""
        return self.text

    def __eq__(self, other) -> bool:
        """Compare by type name and repr."""
        return isinstance(other, Opaque) and (self.type_name, self.text) == (other.type_name, other.text)

    def __hash__(self) -> int:
        """Hash by type name and repr."""
        return hash((self.type_name, self.text))


def _opaque(value) -> dict:
    try:
        text = repr(value)[:200]
    except BaseException:  # noqa: BLE001 - a student's __repr__ may raise anything
        text = "<unprintable>"
    return {"opaque": type(value).__name__[:80], "repr": text}


def encode(value, depth: int = 0):
    """``value`` as JSON-safe plain data (see the module docstring)."""
    kind = type(value)
    if value is None or kind in (bool, str):
        return {"str": value[:MAX_TEXT]} if kind is str else value
    if kind is int:
        return {"int": str(value)} if abs(value) < 10**100 else _opaque(value)
    if kind is float:
        return {"float": _bits(value)}
    if kind is complex:
        return {"complex": [_bits(value.real), _bits(value.imag)]}
    if depth >= MAX_DEPTH:
        return _opaque(value)
    if kind in (np.ndarray, np.matrix) and value.dtype.kind in _KINDS and value.size <= MAX_ITEMS:
        data = np.asarray(value).copy(order="C")  # ascontiguousarray would make a 0-d array 1-d
        return {
            "array": base64.b64encode(data.tobytes()).decode("ascii"),
            "dtype": data.dtype.str,
            "shape": list(data.shape),
            "matrix": kind is np.matrix,
        }
    if isinstance(value, np.generic) and kind.__module__ == "numpy" and value.dtype.kind in _KINDS:
        return {"scalar": base64.b64encode(value.tobytes()).decode("ascii"), "dtype": value.dtype.str}
    if kind in (list, tuple) and len(value) <= MAX_ITEMS:
        return {kind.__name__: [encode(item, depth + 1) for item in value]}
    if kind is dict and len(value) <= MAX_ITEMS and all(type(key) is str for key in value):
        return {"dict": {key: encode(item, depth + 1) for key, item in value.items()}}
    return _opaque(value)


def decode(data):
    """Rebuild the value :func:`encode` made ``data`` from (an :class:`Opaque` for what could not travel).

    Anything :func:`encode` could not have made (another shape, a bigger or deeper value, a non-numeric
    dtype, bytes that do not fit the shape) raises :class:`~l12sandbox.protocol.ProtocolError`, and
    nothing else.
    """
    try:
        return _decode(data, 0)
    except ProtocolError:
        raise
    except (
        ValueError,
        TypeError,
        KeyError,
        AttributeError,
        OverflowError,
        RecursionError,
        IndexError,
    ) as error:
        raise ProtocolError(f"malformed plain data ({type(error).__name__}: {str(error)[:100]})") from None


def _one(data: dict, key: str, kind):
    if len(data) != 1:
        raise ProtocolError(f"plain data {key!r} has extra fields")
    value = data[key]
    if type(value) is not kind:
        raise ProtocolError(f"plain data {key!r} is not {kind.__name__}")
    return value


def _bits(value: float) -> str:
    """Return a float's 8 bytes as hex: every bit kept, NaN payloads and signs included."""
    return struct.pack("<d", value).hex()


def _hex_float(text) -> float:
    if type(text) is not str or len(text) != 16:
        raise ProtocolError("a float is not the hex of its 8 bytes")
    return struct.unpack("<d", bytes.fromhex(text))[0]


def _bytes(text, dtype: np.dtype, count: int) -> bytes:
    if type(text) is not str or len(text) > 4 * ((count * dtype.itemsize + 2) // 3):
        raise ProtocolError("array data is not base64 of its size")
    raw = base64.b64decode(text, validate=True)
    if len(raw) != count * dtype.itemsize:
        raise ProtocolError(
            f"array data has {len(raw)} bytes, its shape and dtype need {count * dtype.itemsize}"
        )
    return raw


def _dtype(text) -> np.dtype:
    if type(text) is not str or len(text) > 8:
        raise ProtocolError("a dtype is not a short string")
    dtype = np.dtype(text)
    if dtype.kind not in _KINDS or dtype.str != text:
        raise ProtocolError(f"dtype {text!r} is not a numeric dtype as encode writes it")
    return dtype


def _decode(data, depth: int):
    if data is None or type(data) is bool:
        return data
    if type(data) is not dict or len(data) == 0:
        raise ProtocolError(f"not encoded plain data: {str(data)[:80]}")
    if "str" in data:
        text = _one(data, "str", str)
        if len(text) > MAX_TEXT:
            raise ProtocolError(f"a string of {len(text)} characters exceeds {MAX_TEXT}")
        return text
    if "int" in data:
        text = _one(data, "int", str)
        if len(text) > 101:
            raise ProtocolError("an int of more than 100 digits")
        return int(text)
    if "float" in data:
        return _hex_float(_one(data, "float", str))
    if "complex" in data:
        parts = _one(data, "complex", list)
        if len(parts) != 2:
            raise ProtocolError("a complex is not two floats")
        return complex(_hex_float(parts[0]), _hex_float(parts[1]))
    if "opaque" in data:
        if set(data) != {"opaque", "repr"}:
            raise ProtocolError("an opaque value's fields are not opaque, repr")
        name, text = data["opaque"], data["repr"]
        if type(name) is not str or type(text) is not str or len(name) > 80 or len(text) > 200:
            raise ProtocolError("an opaque value's name or repr is not a short string")
        return Opaque(name, text)
    if depth >= MAX_DEPTH:
        raise ProtocolError(f"plain data nested deeper than {MAX_DEPTH}")
    if "array" in data:
        if set(data) != {"array", "dtype", "shape", "matrix"} or type(data["matrix"]) is not bool:
            raise ProtocolError("an array's fields are not array, dtype, shape, matrix")
        shape = data["shape"]
        if type(shape) is not list or len(shape) > 32 or not all(type(n) is int and n >= 0 for n in shape):
            raise ProtocolError("an array's shape is not a list of sizes")
        count = int(np.prod(shape, dtype=np.int64)) if shape else 1
        if count > MAX_ITEMS or (data["matrix"] and len(shape) != 2):
            raise ProtocolError("an array is larger than encode sends, or a matrix is not 2-D")
        dtype = _dtype(data["dtype"])
        array = np.frombuffer(_bytes(data["array"], dtype, count), dtype=dtype).reshape(tuple(shape)).copy()
        return np.asmatrix(array) if data["matrix"] else array
    if "scalar" in data:
        if set(data) != {"scalar", "dtype"}:
            raise ProtocolError("a scalar's fields are not scalar, dtype")
        dtype = _dtype(data["dtype"])
        return np.frombuffer(_bytes(data["scalar"], dtype, 1), dtype=dtype)[0]
    for kind in ("list", "tuple"):
        if kind in data:
            items = _one(data, kind, list)
            if len(items) > MAX_ITEMS:
                raise ProtocolError(f"a {kind} longer than encode sends")
            values = [_decode(item, depth + 1) for item in items]
            return values if kind == "list" else tuple(values)
    if "dict" in data:
        items = _one(data, "dict", dict)
        if len(items) > MAX_ITEMS:
            raise ProtocolError("a dict larger than encode sends")
        return {str(key): _decode(item, depth + 1) for key, item in items.items()}
    raise ProtocolError(f"not encoded plain data: {str(data)[:80]}")
