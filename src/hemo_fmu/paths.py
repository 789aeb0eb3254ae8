"""Where the bundled scenarios, the built FMUs and the user cache live.

The bundled scenarios ship inside the package (``hemo_fmu/scenarios``, package data of the
wheel: the TOML files and data/, not the checkout's .ssd files; in a checkout the same files
are the repository's ``scenarios/``), so ``hemo-fmu run cca`` works from any directory
(``resolve_input``: scenarios and studies by stem, openBF models by their data/ folder's
name).  The bundled systems' FMUs and .ssd are built into the user cache (``cache_dir``,
hemo_fmu.systems.cache).  The project root (for ``fmus/`` and the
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


OPENBF_SUFFIXES = (".yaml", ".yml")


def bundled_openbf_models() -> dict:
    """{name: path} of the bundled openBF models: each folder of scenarios/data/ with one YAML
    model, named after its folder (``boileau2015_cca`` -> data/boileau2015_cca/cca.yaml: the
    files' own stems, ``cca``, are the TOML scenarios' names)."""
    data = bundled_scenarios_dir() / "data"
    found = {}
    for folder in sorted(p for p in data.iterdir() if p.is_dir()) if data.is_dir() else []:
        models = sorted(q for q in folder.iterdir() if q.suffix in OPENBF_SUFFIXES)
        if len(models) == 1:
            found[folder.name] = models[0]
    return found


def _is_plain_name(arg) -> bool:
    text = str(arg)
    return bool(text) and os.sep not in text and "/" not in text and text not in (".", "..")


def _bundled_candidates(arg, suffixes):
    """Where a name (or a path relative to scenarios/, e.g. data/boileau2015_cca/cca.yaml)
    may be in the checkout's scenarios/ and in the installed copy, in that order."""
    folders = []
    for folder in (scenarios_dir(), bundled_scenarios_dir()):
        if folder not in folders:
            folders.append(folder)
    for folder in folders:
        if not _is_plain_name(arg):
            yield folder / str(arg)
            continue
        yield folder / str(arg)
        for s in suffixes:
            yield folder / f"{arg}{s}"
        if any(s in OPENBF_SUFFIXES for s in suffixes):
            models = sorted(q for q in (folder / "data" / str(arg)).glob("*")
                            if q.suffix in OPENBF_SUFFIXES) if (folder / "data" / str(arg)).is_dir() else []
            if len(models) == 1:
                yield models[0]


def resolve_input(arg, suffixes=(".toml",)) -> Path:
    """A path as given, or a bundled file by name (``cca`` -> scenarios/cca.toml; with the
    YAML suffixes also an openBF model by its folder's name, ``boileau2015_cca`` ->
    scenarios/data/boileau2015_cca/cca.yaml).

    A name is looked up only when no such file exists here, so a user's own ``cca.toml``
    in the working directory always wins; then the checkout's scenarios/ (when working in
    one: an edited scenario is what runs), then the copy installed with the package.  A
    relative path that does not exist here (``data/boileau2015_cca/cca.yaml``) is looked up
    under those folders too."""
    p = Path(arg)
    if p.exists() or p.is_absolute() or not str(arg):
        return p
    for c in _bundled_candidates(arg, suffixes):
        if c.is_file():
            return c
    if not _is_plain_name(arg):
        return p  # a path of the user's that does not exist: the reader names it
    names = ", ".join(bundled_names(suffixes))
    raise ScenarioError(arg, "file", "does not exist here and is not the name of a bundled file",
                        f"give a path, or one of the bundled names ({names}); "
                        "`hemo-fmu scenarios` lists them")


def bundled_names(suffixes=(".toml",)) -> list:
    """The names ``resolve_input`` takes for these suffixes."""
    names = [q.stem for q in bundled_files() if q.suffix in suffixes]
    if any(s in OPENBF_SUFFIXES for s in suffixes):
        names += list(bundled_openbf_models())
    return names


def cache_dir() -> Path:
    """The user cache of hemo-fmu (the FMUs and .ssd files of the bundled systems):
    $HEMO_FMU_CACHE if set, else $XDG_CACHE_HOME/hemo-fmu (an absolute XDG_CACHE_HOME only,
    as the XDG spec says), else %LOCALAPPDATA%\\hemo-fmu\\cache on Windows, else
    ~/.cache/hemo-fmu."""
    env = os.environ.get("HEMO_FMU_CACHE")
    if env:
        return Path(env).expanduser().absolute()
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg and Path(xdg).is_absolute():
        return Path(xdg) / "hemo-fmu"
    if os.name == "nt" and os.environ.get("LOCALAPPDATA"):
        return Path(os.environ["LOCALAPPDATA"]) / "hemo-fmu" / "cache"
    return Path.home() / ".cache" / "hemo-fmu"
