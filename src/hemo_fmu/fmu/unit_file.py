"""The unit file a native FMU carries (``resources/unit.bin``): named arrays, read by
native/fmi/unit_file.c (its header describes the layout; this is its only writer).

Sections are float64, int64 or text; the file ends with a checksum of all that precedes it
(``checksum``), so a damaged or truncated file is refused at instantiate.
"""
from __future__ import annotations

import struct

import numpy as np

MAGIC = b"HEMOUNIT"
VERSION = 1
F64, I64, TEXT = 1, 2, 3
NAME_BYTES = 32


def checksum(body: bytes) -> tuple[int, int]:
    """(sum of the 64-bit words, sum of (k + 1) x word k), both mod 2^64: what unit_file.c
    checks (a Fletcher-style sum: any damaged word or two swapped words change it)."""
    words = np.frombuffer(body, dtype="<u8")
    with np.errstate(over="ignore"):
        a = int(words.sum(dtype=np.uint64))
        b = int((words * np.arange(1, words.size + 1, dtype=np.uint64)).sum(dtype=np.uint64))
    return a, b


def encode(sections: dict) -> bytes:
    """{name: ndarray (float64 / int64) | str} -> the unit file's bytes, in the dict's order."""
    parts = [MAGIC, struct.pack("<II", VERSION, len(sections))]
    for name, value in sections.items():
        raw_name = name.encode("ascii")
        if len(raw_name) > NAME_BYTES:
            raise ValueError(f"unit file section name {name!r} is longer than {NAME_BYTES} bytes")
        if isinstance(value, str):
            data = value.encode("utf-8")
            kind, count = TEXT, len(data)
            data += b"\0" * (-len(data) % 8)
        else:
            arr = np.asarray(value)
            if arr.dtype.kind in "iub":
                arr, kind = np.ascontiguousarray(arr, dtype="<i8"), I64
            else:
                arr, kind = np.ascontiguousarray(arr, dtype="<f8"), F64
            data, count = arr.tobytes(), arr.size
        parts.append(raw_name.ljust(NAME_BYTES, b"\0") + struct.pack("<IIQ", kind, 0, count))
        parts.append(data)
    body = b"".join(parts)
    return body + struct.pack("<QQ", *checksum(body))


def decode(data: bytes) -> dict:
    """The sections of a unit file (for tests and `hemo-fmu doctor`); ValueError if damaged."""
    if data[:8] != MAGIC or len(data) < 32 or len(data) % 8:
        raise ValueError("not a unit file")
    if struct.unpack("<QQ", data[-16:]) != checksum(data[:-16]):
        raise ValueError("unit file checksum does not match")
    version, n = struct.unpack("<II", data[8:16])
    if version != VERSION:
        raise ValueError(f"unit file version {version}, expected {VERSION}")
    at, out = 16, {}
    for _ in range(n):
        name = data[at:at + NAME_BYTES].rstrip(b"\0").decode("ascii")
        kind, _, count = struct.unpack("<IIQ", data[at + 32:at + 48])
        at += 48
        if kind == TEXT:
            out[name] = data[at:at + count].decode("utf-8")
            at += count + (-count % 8)
        else:
            out[name] = np.frombuffer(data, dtype="<f8" if kind == F64 else "<i8", count=count,
                                      offset=at).copy()
            at += 8 * count
    return out
