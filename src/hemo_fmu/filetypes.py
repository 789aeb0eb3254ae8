"""What kind of input file a path is, so that each command can name a wrong one as such.

A user who hands ``build`` an openBF YAML model should read "this is an openBF YAML model;
build takes a TOML scenario", not "is not valid TOML".  The sniffing is cheap and never
raises: a file that cannot be read is "unknown" and the command's own reader reports it.

``check_input_file`` is asked before any input file is read: only a regular file of at most
``MAX_INPUT_BYTES`` is read (a FIFO would block the read for ever, ``/dev/zero`` or a
multi-GB file would be read whole into memory).
"""
from __future__ import annotations

import math
import os
import stat
import tomllib
from pathlib import Path

from .errors import ScenarioError

DESCRIPTIONS = {
    "scenario": "a TOML scenario (a network: [[vessels]], [[ports]])",
    "study": "a study file (a [study] table)",
    "openbf": "an openBF YAML model",
    "ssp": "an SSP system (.ssd/.ssp)",
    "fmu": "an FMU (.fmu)",
}
# the command that takes each kind
COMMAND_FOR = {"scenario": "hemo-fmu run (or build, for a tree FMU)", "study": "hemo-fmu study",
               "openbf": "hemo-fmu run", "ssp": "hemo-fmu cosim", "fmu": "an SSP system (hemo-fmu cosim)"}


# The largest bundled input is ~50 kB; a text input (scenario, study, openBF model, .ssd/.ssv,
# waveform table) of more than 16 MiB is no hand-written model but a mistake, and reading
# and parsing it would cost seconds and hundreds of MB.
MAX_INPUT_BYTES = 16 * 2**20

_KINDS = ((stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"), (stat.S_ISDIR, "a directory"))


def _size(n):
    return f"{n / 2**30:.3g} GiB" if n >= 2**30 else f"{n / 2**20:.3g} MiB"


def input_problem(path, limit=MAX_INPUT_BYTES) -> str | None:
    """Why ``path`` must not be read (not a regular file, larger than ``limit`` bytes), or
    None.  Only stat is asked (it never blocks; opening a FIFO would)."""
    try:
        st = os.stat(path)
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"
    for test, what in _KINDS:
        if test(st.st_mode):
            return f"is {what}, not a file"
    if not stat.S_ISREG(st.st_mode):
        return "is not a regular file"
    if st.st_size > limit:  # st_size of a sparse file counts its holes: they are read as zeros
        return f"is {_size(st.st_size)}, more than an input file of {_size(limit)} can be"
    return None


def check_input_file(path, what="an input file", error=ScenarioError, limit=MAX_INPUT_BYTES,
                     source=None, field="file"):
    """Raise ``error(source or path, field, ...)`` when ``path`` is no regular file of at most
    ``limit`` bytes (see ``input_problem``)."""
    problem = input_problem(path, limit)
    if problem is not None:
        where = f"{path} " if source is not None else ""
        raise error(source if source is not None else path, field, where + problem,
                    f"give the path of {what} (a regular file of at most {_size(limit)})")


def file_kind(path) -> str:
    """One of scenario | study | openbf | ssp | fmu | unknown."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in (".yaml", ".yml"):
        return "openbf"
    if suffix in (".ssd", ".ssp"):
        return "ssp"
    if suffix == ".fmu":
        return "fmu"
    if input_problem(p) is not None:
        return "unknown"  # never opened: the command's check names the problem
    try:
        with open(p, "rb") as fh:
            head = fh.read(65536)
    except OSError:
        return "unknown"
    if head.lstrip().startswith(b"<"):
        return "ssp" if b"SystemStructureDescription" in head else "unknown"
    if head.startswith(b"PK"):
        return "fmu"
    if suffix == ".toml":
        try:
            data = tomllib.loads(p.read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError, OSError):
            return "unknown"
        if "study" in data:
            return "study"
        return "scenario"
    return "unknown"


def require_kind(path, command: str, accepted: tuple, what: str):
    """Raise a named ScenarioError when ``path`` is a known kind ``command`` does not take."""
    p = Path(path)
    if not p.exists():
        raise ScenarioError(path, "file", "does not exist", f"give the path of {what}")
    if p.is_dir():
        raise ScenarioError(path, "file", "is a directory", f"give the path of {what}")
    # an archive (.ssp, .fmu) is never read whole: its members are bounded where it is opened
    archive = p.suffix.lower() in (".ssp", ".fmu")
    check_input_file(p, what, limit=math.inf if archive else MAX_INPUT_BYTES)
    kind = file_kind(p)
    if kind in accepted or kind == "unknown":
        return kind
    raise ScenarioError(path, "file", f"this is {DESCRIPTIONS[kind]}; `{command}` takes {what}",
                        f"run it with {COMMAND_FOR[kind]}, or give {what}")
