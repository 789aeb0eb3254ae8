"""Where the bundled scenarios and the built FMUs live.

The bundled scenarios ship inside the package (``hemo_fmu/scenarios``, package data of the
wheel; in a checkout the same files are the repository's ``scenarios/``), so
``hemo-fmu run cca`` works from any directory.  The project root (for ``fmus/`` and the
default place of ``hemo-fmu ssp``) is $HEMO_FMU_ROOT if set, else the working directory when
it holds a ``scenarios/`` folder (a checkout, as the README runs it), else the source tree of
an editable install.
"""
from __future__ import annotations

import os
from pathlib import Path

from .errors import HemoError, ScenarioError

_PACKAGE = Path(__file__).resolve().parent
_SOURCE_TREE = _PACKAGE.parents[1]


def _is_checkout(root: Path) -> bool:
    return (root / "scenarios").is_dir() and (root / "pyproject.toml").is_file()


def project_root() -> Path:
    env = os.environ.get("HEMO_FMU_ROOT")
    if env:
        return Path(env).resolve()
    if (Path.cwd() / "scenarios").is_dir():
        return Path.cwd().resolve()
    if _is_checkout(_SOURCE_TREE):
        return _SOURCE_TREE
    raise HemoError("no project checkout here (a folder with scenarios/ and fmus/). Fix: run from "
                    "the checkout, set HEMO_FMU_ROOT to it, or give the output path explicitly")


def bundled_scenarios_dir() -> Path:
    """The scenarios that come with the package (the wheel's copy, else the checkout's)."""
    packaged = _PACKAGE / "scenarios"
    if (packaged / "cca.toml").is_file():
        return packaged
    if (_SOURCE_TREE / "scenarios" / "cca.toml").is_file():
        return _SOURCE_TREE / "scenarios"
    raise HemoError("the bundled scenarios are missing from this installation. Fix: reinstall "
                    "hemo-fmu (pip install --force-reinstall hemo-fmu)")


def scenarios_dir() -> Path:
    """The project's scenarios/ (a checkout) or, outside one, the bundled copy."""
    env = os.environ.get("HEMO_FMU_ROOT")
    if env:
        return Path(env).resolve() / "scenarios"
    if (Path.cwd() / "scenarios").is_dir():
        return Path.cwd().resolve() / "scenarios"
    return bundled_scenarios_dir()


def systems_dir() -> Path:
    """Where ``hemo-fmu ssp`` writes by default: the checkout's scenarios/, else the working
    directory (never into the installed package)."""
    try:
        return project_root() / "scenarios"
    except HemoError:
        return Path.cwd()


def fmus_dir() -> Path:
    try:
        return project_root() / "fmus"
    except HemoError:
        return Path.cwd() / "fmus"


BUNDLED_SUFFIXES = (".toml", ".ssd")


def bundled_files() -> list[Path]:
    """Every bundled scenario, study and system file, sorted by name."""
    folder = bundled_scenarios_dir()
    return sorted(p for p in folder.iterdir() if p.suffix in BUNDLED_SUFFIXES)


def resolve_input(arg, suffixes=(".toml",)) -> Path:
    """A path as given, or a bundled file by name (``cca`` -> scenarios/cca.toml).

    A name is looked up only when no such file exists here, so a user's own ``cca.toml``
    in the working directory always wins; then the checkout's scenarios/ (when working in
    one: an edited scenario is what runs), then the copy installed with the package."""
    p = Path(arg)
    if p.exists() or os.sep in str(arg) or "/" in str(arg):
        return p
    folders = [scenarios_dir(), bundled_scenarios_dir()]
    for folder in folders:
        for c in [folder / str(arg)] + [folder / f"{arg}{s}" for s in suffixes]:
            if c.is_file():
                return c
    names = ", ".join(q.stem for q in bundled_files() if q.suffix in suffixes)
    raise ScenarioError(arg, "file", "does not exist here and is not the name of a bundled file",
                        f"give a path, or one of the bundled names ({names}); "
                        "`hemo-fmu scenarios` lists them")
