"""Serialised FMU states as data: a versioned, checked binary format (never pickle).

A state handed to ``fmi2DeSerializeFMUstate`` may come from a file or another
process, so reading it must not run code and must refuse anything that is not
a state this very FMU wrote.  Layout (little-endian)::

    magic        8 bytes  b"HEMOFMUS"
    version      u16      FORMAT_VERSION
    identity     u16 length + UTF-8   the FMU's identity (model identifier + build hash)
    header       u32 length + UTF-8   JSON: the state tree, arrays replaced by
                                      {"__array__": k, "dtype": "<f8", "shape": [...]}
    arrays       for each array k: u64 length + raw C-order bytes
    digest       32 bytes SHA-256 of everything above

Scalars travel as JSON numbers: Python writes the shortest text that reads back
to the same double, so the round trip is bit-exact (NaN/inf included, JSON's
common extension).  The digest catches corruption and truncation; it is not a
signature (anyone can write a valid state), which is why the content is plain
data and the adapter checks its layout against the instance before using it.
"""
from __future__ import annotations

import hashlib
import json
import math
import struct

import numpy as np

MAGIC = b"HEMOFMUS"
FORMAT_VERSION = 1
_DIGEST = 32
# the only array element types a state holds (the solver core's arrays)
_DTYPES = {"<f8", "<f4", "<i8", "<i4", "<u8", "<u4", "|u1", "|i1", "|b1"}


class StateFormatError(ValueError):
    """A byte string that is not a state of this FMU (the message says why)."""


def encode_state(state, identity: str) -> bytes:
    """The bytes of ``state`` (dicts with string keys, lists/tuples, numbers, bools, str, None,
    numpy arrays) for the FMU ``identity``."""
    arrays = []
    header = json.dumps(_tree_to_json(state, arrays), separators=(",", ":"),
                        allow_nan=True).encode()
    ident = identity.encode()
    parts = [MAGIC, struct.pack("<H", FORMAT_VERSION), struct.pack("<H", len(ident)), ident,
             struct.pack("<I", len(header)), header]
    for a in arrays:
        raw = a.tobytes(order="C")
        parts += [struct.pack("<Q", len(raw)), raw]
    body = b"".join(parts)
    return body + hashlib.sha256(body).digest()


def decode_state(data: bytes, identity: str):
    """The state in ``data``; StateFormatError (with the reason) for anything else."""
    data = bytes(data)
    if len(data) < len(MAGIC) + 2 + _DIGEST or not data.startswith(MAGIC):
        raise StateFormatError("not a hemo-fmu FMU state (wrong magic bytes; a state must be "
                               "written by fmi2SerializeFMUstate of this FMU)")
    body, digest = data[:-_DIGEST], data[-_DIGEST:]
    if hashlib.sha256(body).digest() != digest:
        raise StateFormatError(f"state of {len(data)} bytes fails its SHA-256 check (truncated "
                               "or modified)")
    reader = _Reader(body, len(MAGIC))
    version = reader.unpack("<H")
    if version != FORMAT_VERSION:
        raise StateFormatError(f"state format version {version}, this FMU reads version "
                               f"{FORMAT_VERSION}")
    theirs = reader.take(reader.unpack("<H")).decode("utf-8", "replace")
    if theirs != identity:
        raise StateFormatError(f"state belongs to FMU {theirs!r}, not to this FMU {identity!r}")
    try:
        tree = json.loads(reader.take(reader.unpack("<I")).decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise StateFormatError(f"state header is not valid JSON ({exc})") from None
    blobs = []
    while reader.pos < len(body):
        blobs.append(reader.take(reader.unpack("<Q")))
    return _tree_from_json(tree, blobs)


class _Reader:
    def __init__(self, data, pos):
        self.data, self.pos = data, pos

    def take(self, n):
        if self.pos + n > len(self.data):
            raise StateFormatError("state ends early (inconsistent lengths)")
        out = self.data[self.pos:self.pos + n]
        self.pos += n
        return out

    def unpack(self, fmt):
        return struct.unpack(fmt, self.take(struct.calcsize(fmt)))[0]


def _tree_to_json(obj, arrays):
    if isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        if a.dtype.str not in _DTYPES:
            raise TypeError(f"an FMU state cannot hold arrays of dtype {a.dtype}")
        arrays.append(a)
        return {"__array__": len(arrays) - 1, "dtype": a.dtype.str, "shape": list(a.shape)}
    if isinstance(obj, dict):
        if not all(isinstance(k, str) for k in obj):
            raise TypeError("an FMU state's dict keys must be strings")
        if "__array__" in obj:
            raise TypeError("'__array__' is reserved in an FMU state")
        return {k: _tree_to_json(v, arrays) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_tree_to_json(v, arrays) for v in obj]
    if isinstance(obj, (bool, int, float, str)) or obj is None:
        return obj
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    raise TypeError(f"an FMU state cannot hold a {type(obj).__name__}")


def _tree_from_json(obj, blobs):
    if isinstance(obj, dict):
        if "__array__" in obj:
            return _array(obj, blobs)
        return {k: _tree_from_json(v, blobs) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_tree_from_json(v, blobs) for v in obj]
    return obj


def _array(spec, blobs):
    try:
        k, dtype, shape = int(spec["__array__"]), str(spec["dtype"]), tuple(int(n) for n in spec["shape"])
    except (KeyError, TypeError, ValueError):
        raise StateFormatError(f"state header: malformed array entry {spec!r}") from None
    if dtype not in _DTYPES:
        raise StateFormatError(f"state header: array dtype {dtype!r} is not allowed")
    if not 0 <= k < len(blobs):
        raise StateFormatError(f"state header: array {k} is missing ({len(blobs)} stored)")
    raw = blobs[k]
    size = math.prod(shape) * np.dtype(dtype).itemsize
    if min(shape, default=0) < 0 or size != len(raw):
        raise StateFormatError(f"state array {k}: {len(raw)} bytes do not hold shape {shape} "
                               f"of {dtype}")
    return np.frombuffer(raw, dtype=dtype).reshape(shape).copy()


def check_layout(new, reference, where="state"):
    """Raise StateFormatError unless ``new`` has the structure of ``reference`` (the instance's
    own snapshot): the same keys, list lengths, value kinds, array shapes and dtypes."""
    if isinstance(reference, np.ndarray):
        if not (isinstance(new, np.ndarray) and new.shape == reference.shape
                and new.dtype == reference.dtype):
            got = f"{new.dtype}{list(new.shape)}" if isinstance(new, np.ndarray) else type(new).__name__
            raise StateFormatError(f"{where}: expected an array {reference.dtype}"
                                   f"{list(reference.shape)}, got {got} (a state of another "
                                   "network or build)")
        return
    if isinstance(reference, dict):
        if not isinstance(new, dict) or set(new) != set(reference):
            missing = sorted(set(reference) - set(new)) if isinstance(new, dict) else "all"
            extra = sorted(set(new) - set(reference)) if isinstance(new, dict) else []
            raise StateFormatError(f"{where}: keys differ (missing {missing}, unexpected {extra})")
        for key in reference:
            check_layout(new[key], reference[key], f"{where}.{key}")
        return
    if isinstance(reference, (list, tuple)):
        if not isinstance(new, (list, tuple)) or len(new) != len(reference):
            raise StateFormatError(f"{where}: expected a list of {len(reference)} values")
        for k, (a, b) in enumerate(zip(new, reference)):
            check_layout(a, b, f"{where}[{k}]")
        return
    if _kind(new) != _kind(reference):
        raise StateFormatError(f"{where}: expected a {_kind(reference)}, got {_kind(new)}")


def _kind(value) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "boolean"
    if isinstance(value, (int, float, np.integer, np.floating)):
        return "number"
    if isinstance(value, str):
        return "string"
    return "null" if value is None else type(value).__name__


__all__ = ["encode_state", "decode_state", "check_layout", "StateFormatError", "MAGIC",
           "FORMAT_VERSION"]
