"""What kind of input file a path is, so that each command can name a wrong one as such.

A user who hands ``build`` an openBF YAML model should read "this is an openBF YAML model;
build takes a TOML scenario", not "is not valid TOML".  The sniffing is cheap and never
raises: a file that cannot be read is "unknown" and the command's own reader reports it.
"""
from __future__ import annotations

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
    try:
        head = p.read_bytes()[:65536]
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
    kind = file_kind(p)
    if kind in accepted or kind == "unknown":
        return kind
    raise ScenarioError(path, "file", f"this is {DESCRIPTIONS[kind]}; `{command}` takes {what}",
                        f"run it with {COMMAND_FOR[kind]}, or give {what}")
