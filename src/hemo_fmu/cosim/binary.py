"""Is an FMU's binary a whole shared library for this machine?  Checked before it is loaded:
a truncated library is mapped by the loader and faults (SIGBUS) when a missing page is
touched, and a foreign one (another processor) fails with a raw OSError.

Reads the headers of the three formats FMUs ship (ELF, PE, Mach-O, 64-bit little-endian)
and checks that every segment / section they declare lies inside the file, and that the
processor is this machine's."""
from __future__ import annotations

import platform
import struct

# processor names -> (ELF e_machine, PE Machine, Mach-O cputype)
_MACHINES = {"x86_64": (62, 0x8664, 0x01000007), "aarch64": (183, 0xAA64, 0x0100000C)}
_ALIASES = {"amd64": "x86_64", "x64": "x86_64", "arm64": "aarch64"}


def host_machine() -> str:
    m = platform.machine().lower()
    return _ALIASES.get(m, m)


def binary_problem(data: bytes, machine: str | None = None) -> str | None:
    """Why ``data`` is not a whole 64-bit shared library for ``machine`` (default this one),
    or None."""
    machine = machine or host_machine()
    codes = _MACHINES.get(machine)
    try:
        if data[:4] == b"\x7fELF":
            return _elf(data, codes)
        if data[:2] == b"MZ":
            return _pe(data, codes)
        if data[:4] == b"\xcf\xfa\xed\xfe":
            return _macho(data, codes)
    except struct.error:
        return "it ends inside its headers (truncated)"
    return "it is not a shared library (no ELF, PE or Mach-O header)"


def _beyond(end, size):
    return f"it is truncated: it declares data up to byte {end}, the file has {size}"


def _elf(d, codes):
    if d[4] != 2 or d[5] != 1:
        return "it is not a 64-bit little-endian ELF library"
    (e_type, e_machine, _, _, e_phoff, e_shoff, _, _, e_phentsize, e_phnum, e_shentsize,
     e_shnum) = struct.unpack_from("<HHIQQQIHHHHH", d, 16)[:12]
    if codes and e_machine != codes[0]:
        return f"it is for another processor (ELF machine {e_machine}, this one is {codes[0]})"
    if e_type != 3:
        return "it is an ELF file but not a shared library"
    for k in range(e_phnum):
        p_type, _, p_offset, _, _, p_filesz = struct.unpack_from("<IIQQQQ", d, e_phoff + k * e_phentsize)
        if p_type == 1 and p_offset + p_filesz > len(d):  # PT_LOAD
            return _beyond(p_offset + p_filesz, len(d))
    if e_shnum and e_shoff + e_shnum * e_shentsize > len(d):
        return _beyond(e_shoff + e_shnum * e_shentsize, len(d))
    return None


def _pe(d, codes):
    (lfanew,) = struct.unpack_from("<I", d, 0x3C)
    if d[lfanew:lfanew + 4] != b"PE\0\0":
        return "it is not a PE library (no PE signature)"
    machine, n_sections, _, symbols, n_symbols, opt_size, _ = struct.unpack_from("<HHIIIHH", d, lfanew + 4)
    if codes and machine != codes[1]:
        return f"it is for another processor (PE machine {machine:#x}, this one is {codes[1]:#x})"
    table = lfanew + 24 + opt_size
    for k in range(n_sections):
        raw_size, raw_ptr = struct.unpack_from("<II", d, table + 40 * k + 16)
        if raw_ptr + raw_size > len(d):
            return _beyond(raw_ptr + raw_size, len(d))
    if symbols:  # a COFF symbol table, then its string table (its size first)
        end = symbols + 18 * n_symbols
        if end + 4 > len(d):
            return _beyond(end + 4, len(d))
        (strings,) = struct.unpack_from("<I", d, end)
        if end + strings > len(d):
            return _beyond(end + strings, len(d))
    return None


def _macho(d, codes):
    _, cputype, _, _, ncmds, sizeofcmds, _, _ = struct.unpack_from("<IiiIIIII", d, 0)
    if codes and cputype != codes[2]:
        return f"it is for another processor (Mach-O cputype {cputype:#x}, this one is {codes[2]:#x})"
    if 32 + sizeofcmds > len(d):
        return _beyond(32 + sizeofcmds, len(d))
    at = 32
    for _ in range(ncmds):
        cmd, size = struct.unpack_from("<II", d, at)
        if cmd == 0x19:  # LC_SEGMENT_64
            fileoff, filesize = struct.unpack_from("<QQ", d, at + 40)
            if fileoff + filesize > len(d):
                return _beyond(fileoff + filesize, len(d))
        at += size
    return None
