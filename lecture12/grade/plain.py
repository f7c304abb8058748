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

import numpy as np

__all__ = ["Opaque", "decode", "encode"]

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
        return {"float": value.hex()}
    if kind is complex:
        return {"complex": [value.real.hex(), value.imag.hex()]}
    if depth >= MAX_DEPTH:
        return _opaque(value)
    if kind in (np.ndarray, np.matrix) and value.dtype.kind in _KINDS and value.size <= MAX_ITEMS:
        data = np.ascontiguousarray(value)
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
    """Rebuild the value :func:`encode` made ``data`` from (an :class:`Opaque` for what could not travel)."""
    if data is None or isinstance(data, bool):
        return data
    if not isinstance(data, dict) or len(data) == 0:
        raise ValueError(f"not encoded plain data: {str(data)[:80]}")
    if "str" in data:
        return str(data["str"])
    if "int" in data:
        return int(data["int"])
    if "float" in data:
        return float.fromhex(data["float"])
    if "complex" in data:
        real, imag = data["complex"]
        return complex(float.fromhex(real), float.fromhex(imag))
    if "array" in data:
        dtype = np.dtype(data["dtype"])
        if dtype.kind not in _KINDS:
            raise ValueError(f"array dtype {dtype} is not numeric")
        array = np.frombuffer(base64.b64decode(data["array"]), dtype=dtype).reshape(data["shape"]).copy()
        return np.asmatrix(array) if data.get("matrix") else array
    if "scalar" in data:
        dtype = np.dtype(data["dtype"])
        if dtype.kind not in _KINDS:
            raise ValueError(f"scalar dtype {dtype} is not numeric")
        return np.frombuffer(base64.b64decode(data["scalar"]), dtype=dtype)[0]
    if "list" in data:
        return [decode(item) for item in data["list"]]
    if "tuple" in data:
        return tuple(decode(item) for item in data["tuple"])
    if "dict" in data:
        return {str(key): decode(item) for key, item in data["dict"].items()}
    if "opaque" in data:
        return Opaque(str(data["opaque"]), str(data.get("repr", "")))
    raise ValueError(f"not encoded plain data: {str(data)[:80]}")
