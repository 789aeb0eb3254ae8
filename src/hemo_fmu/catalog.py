"""The bundled inputs by name: what ``hemo-fmu scenarios`` lists, and ``--copy NAME DIR``.

Four kinds, each run by name from any directory (a file of that name in the working
directory wins):

* scenarios (``scenarios/*.toml`` with [[vessels]]): ``hemo-fmu run NAME``;
* openBF models (``scenarios/data/<folder>/<model>.yaml``, named after the folder, e.g.
  ``boileau2015_cca``: the files' own stems are the TOML scenarios' names): ``hemo-fmu run NAME``;
* co-simulation systems (``hemo_fmu.systems.registry``): ``hemo-fmu cosim NAME``, their FMUs
  and .ssd built once into the user cache (``hemo_fmu.systems.cache``);
* studies (``scenarios/*.toml`` with [study]): ``hemo-fmu study NAME``.

``copy_bundled(name, dest)`` copies one out with every file it reads, keeping their layout
relative to it (``cca`` -> DEST/cca.toml and DEST/data/boileau2015_cca/cca_inlet.dat, beside
the data's licence), so that the copy runs, and can be edited, anywhere; a study brings its
base scenario along; a system is written as DEST/NAME.ssd with its FMUs in DEST/fmus/.
DEST may be any folder (the working directory too): every target is checked before anything
is written, and a file there that hemo-fmu did not write (or that was changed since it wrote
it) is refused, never overwritten; a copy hemo-fmu made before is replaced.

Listing reads only the TOML files' heads (no numpy: ``hemo-fmu scenarios`` starts fast).
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from .errors import OutputError, ScenarioError
from .paths import bundled_files, bundled_openbf_models, bundled_scenarios_dir

KINDS = ("scenario", "openbf", "system", "study")
KIND_TITLES = {"scenario": "scenarios", "openbf": "openBF models",
               "system": "co-simulation systems", "study": "parameter studies"}
KIND_COMMANDS = {"scenario": "hemo-fmu run NAME --out DIR", "openbf": "hemo-fmu run NAME --out DIR",
                 "system": "hemo-fmu cosim NAME --out DIR", "study": "hemo-fmu study NAME --out DIR"}
DATA_LICENCE = "data/LICENSE_openBF_Apache-2.0.txt"


@dataclass
class Item:
    name: str
    kind: str  # one of KINDS
    path: Path | None  # the bundled file (None for a system: its .ssd is built on first use)
    description: str = ""


def _toml_head(path: Path):
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return None, ""
    if isinstance(data.get("study"), dict):
        head = data["study"]
        return "study", str(head.get("description") or f"a study on {head.get('base', '?')}")
    if "vessels" in data:
        head = data.get("scenario", {})
        return "scenario", str(head.get("description", "")) if isinstance(head, dict) else ""
    return None, ""


def bundled_items() -> list[Item]:
    """Every bundled input, by kind (KINDS order), then by name."""
    from .systems.registry import BUNDLED_SYSTEMS
    items = []
    for p in bundled_files():
        if p.suffix != ".toml":
            continue  # the checkout's .ssd files are `hemo-fmu ssp` outputs: systems are listed by name
        kind, description = _toml_head(p)
        if kind:
            items.append(Item(p.stem, kind, p, description))
    for name, p in bundled_openbf_models().items():
        items.append(Item(name, "openbf", p, f"openBF's {p.stem} model, "
                          f"{p.relative_to(bundled_scenarios_dir()).as_posix()}"))
    for name, bs in BUNDLED_SYSTEMS.items():
        items.append(Item(name, "system", None, bs.description))
    return sorted(items, key=lambda i: (KINDS.index(i.kind), i.name))


def find_item(name) -> Item:
    for item in bundled_items():
        if item.name == name or (item.path is not None and item.path.name == name):
            return item
    names = ", ".join(i.name for i in bundled_items())
    raise ScenarioError(name, "--copy NAME", "is not the name of a bundled input",
                        f"give one of: {names} (`hemo-fmu scenarios` lists them)")


def _toml_files(path: Path, data) -> list[Path]:
    """The files a TOML scenario reads: every ``file = "..."`` (waveform tables), relative to it."""
    found = []

    def walk(value):
        if isinstance(value, dict):
            for k, v in value.items():
                if k == "file" and isinstance(v, str):
                    found.append((path.parent / v).resolve())
                else:
                    walk(v)
        elif isinstance(value, list):
            for v in value:
                walk(v)
    walk(data)
    return found


def files_of(item: Item) -> list[Path]:
    """The bundled files ``item`` reads, itself first (a study: its base and the base's files)."""
    from .reader import read_toml
    path = item.path.resolve()
    if item.kind == "openbf":
        import yaml
        data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        inlet = data.get("inlet_file") or f"{data.get('project_name', path.stem)}_inlet.dat"
        return [path, (path.parent / str(inlet)).resolve()]
    data = read_toml(path)
    files = [path] + _toml_files(path, data)
    if item.kind == "study":
        base = (path.parent / str(data.get("study", {}).get("base", ""))).resolve()
        if base.is_file() and base.suffix == ".toml":
            files += [f for f in [base] + _toml_files(base, read_toml(base)) if f not in files]
    return files


def _copy_plan(item: Item, dest: Path) -> list[tuple[Path, Path]]:
    """[(bundled file, target)] keeping each file's place relative to the item's folder."""
    folder = item.path.resolve().parent
    plan = []
    licence = (bundled_scenarios_dir() / DATA_LICENCE).resolve()
    files = files_of(item)
    if licence.is_file() and any(f.is_relative_to(licence.parent) for f in files):
        files.append(licence)  # openBF's data are Apache-2.0: their licence goes with them
    for f in files:
        if not f.is_file():
            raise ScenarioError(item.path, "file", f"the bundled file {f} it reads is missing",
                                "reinstall hemo-fmu (pip install --force-reinstall hemo-fmu)")
        rel = f.relative_to(folder) if f.is_relative_to(folder) else Path(f.name)
        plan.append((f, dest / rel))
    return plan


def _check_target(target: Path):
    """A copy may replace only a file hemo-fmu wrote there and nobody changed since."""
    from .outputs import check_output_file
    from .manifest import file_is_ours
    why = file_is_ours(target)
    if why:
        raise OutputError(target, why, "copy into another folder, or move that file away (hemo-fmu "
                          "never overwrites what it did not write)", "--copy")
    check_output_file(target, target.suffix.lower(), option="--copy")  # a directory, an unwritable folder


def copy_bundled(name, dest, report=None) -> list[Path]:
    """Copy the bundled input ``name`` into the folder ``dest`` with the files it reads (see
    the module docstring); returns the files written.  Nothing is written when any target is
    a file hemo-fmu did not write (OutputError, option --copy)."""
    from .outputs import write_output_file
    item = find_item(name)
    dest = Path(dest).expanduser()
    if not str(dest).strip() or (dest.exists() and not dest.is_dir()):
        raise OutputError(dest, "is a file, not a folder" if dest.exists() else "is empty",
                          "give the folder to copy into (it is created), e.g. --copy cca my_cca", "--copy")
    if item.kind == "system":
        return _copy_system(item.name, dest, report)
    plan = _copy_plan(item, dest)
    for _, target in plan:  # every target before any is written
        _check_target(target)
    for source, target in plan:
        write_output_file(target, "copy", data=source.read_bytes())
    return [target for _, target in plan]


def _copy_system(name, dest: Path, report=None) -> list[Path]:
    """DEST/NAME.ssd with its FMUs in DEST/fmus/, copied from the user cache (built there
    first when missing): a system of the user's, with paths relative to DEST."""
    from .outputs import write_output_file
    from .systems.cache import _say, cached_system, fmu_plan
    from .systems.bundled import bundled_system, write_ssp
    ssd = dest / f"{name}.ssd"
    bs = bundled_system(name)
    plan = fmu_plan(bs)
    targets = [dest / "fmus" / fname for fname, _, _ in plan.values()]
    for t in [*targets, ssd]:
        _check_target(t)
    cached = cached_system(name, report=report if report is not None else _say)
    root = cached.parents[2]
    for (fname, key, _), target in zip(plan.values(), targets):
        write_output_file(target, "fmu", data=(root / "fmus" / key / fname).read_bytes())
    write_ssp(name, ssd, fmu_dir=dest / "fmus")
    return [ssd, *targets]


__all__ = ["Item", "bundled_items", "find_item", "files_of", "copy_bundled", "KINDS",
           "KIND_TITLES", "KIND_COMMANDS"]
