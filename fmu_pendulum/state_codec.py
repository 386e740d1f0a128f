"""The FMU state's serialization: model states as JSON, bit-exact, with a format version.

Dataclasses defined in this package are written with their module and class name, numpy arrays
as base64 of their raw bytes (bit-exact), floats by repr. FORMAT names the layout of the package
the classes live in; a state written by a layout whose classes have moved carries another format
and is refused with the reason, before any class is looked up.
"""
from __future__ import annotations

import base64
import dataclasses
import importlib
import json

import numpy as np

FORMAT = "FEMPendulum-state-2"
_PACKAGE = __name__.split(".")[0]


class StateFormatError(ValueError):
    """The bytes are not an FMU state this version of the FMU can read."""


def encode_state(obj):
    """JSON-able form of a model state (nested dataclasses, arrays, tuples, numbers)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        cls = type(obj)
        return {"__dataclass__": f"{cls.__module__}:{cls.__qualname__}",
                "fields": {f.name: encode_state(getattr(obj, f.name))
                           for f in dataclasses.fields(obj)}}
    if isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        return {"__ndarray__": base64.b64encode(a.tobytes()).decode("ascii"),
                "dtype": a.dtype.str, "shape": list(a.shape)}
    if isinstance(obj, tuple):
        return {"__tuple__": [encode_state(v) for v in obj]}
    if isinstance(obj, list):
        return [encode_state(v) for v in obj]
    if isinstance(obj, dict):
        return {str(k): encode_state(v) for k, v in obj.items()}
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    raise TypeError(f"cannot serialize state component of type {type(obj).__name__}")


def decode_state(data):
    """Inverse of `encode_state`; only dataclasses of this package are reconstructed."""
    if isinstance(data, list):
        return [decode_state(v) for v in data]
    if not isinstance(data, dict):
        return data
    if "__ndarray__" in data:
        raw = base64.b64decode(data["__ndarray__"])
        return np.frombuffer(raw, dtype=np.dtype(data["dtype"])).reshape(data["shape"]).copy()
    if "__tuple__" in data:
        return tuple(decode_state(v) for v in data["__tuple__"])
    if "__dataclass__" in data:
        return _dataclass(data)
    return {k: decode_state(v) for k, v in data.items()}


def _dataclass(data: dict):
    module, _, qualname = data["__dataclass__"].partition(":")
    if module.split(".")[0] != _PACKAGE:
        raise ValueError(f"state type {data['__dataclass__']!r} is not part of this package")
    cls = importlib.import_module(module)
    for part in qualname.split("."):
        cls = getattr(cls, part)
    if not dataclasses.is_dataclass(cls):
        raise ValueError(f"state type {data['__dataclass__']!r} is not a dataclass")
    return cls(**{k: decode_state(v) for k, v in data["fields"].items()})


def to_bytes(doc: dict) -> bytes:
    """The FMU state `doc` (a dict with a "model" state) as bytes, stamped with FORMAT."""
    return json.dumps(dict(doc, format=FORMAT, model=encode_state(doc["model"]))).encode("utf-8")


def from_bytes(data: bytes) -> dict:
    """Inverse of `to_bytes`.

    Raises
    ------
    StateFormatError
        Not JSON of an FMU state, or of another format (an older layout of the package).
    """
    try:
        doc = json.loads(bytes(data).decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as e:
        raise StateFormatError(f"cannot deserialize FMU state: not JSON ({e})") from None
    fmt = doc.get("format") if isinstance(doc, dict) else None
    if fmt != FORMAT:
        raise StateFormatError(f"cannot deserialize FMU state: its format is {fmt!r}, this FMU "
                               f"reads {FORMAT!r} (serialized by another version of the FMU)")
    try:
        doc["model"] = decode_state(doc["model"])
    except Exception as e:
        raise StateFormatError(f"cannot deserialize FMU state: {e}") from None
    return doc
