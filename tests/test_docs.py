"""docs/method.md maps each equation to the one function that implements it: every name it
gives must exist in the package (a renamed or removed function makes the map wrong)."""
from __future__ import annotations

import importlib
import re
from pathlib import Path

DOC = Path(__file__).resolve().parents[1] / "docs" / "method.md"
_NAME = re.compile(r"`((?:[a-z_]+\.)+[A-Za-z_][A-Za-z0-9_]*)`")


def _names():
    return sorted(set(_NAME.findall(DOC.read_text())))


def _resolve(dotted):
    parts = dotted.split(".")
    for k in range(len(parts) - 1, 0, -1):
        try:
            obj = importlib.import_module("hemo_fmu." + ".".join(parts[:k]))
        except ModuleNotFoundError:
            continue
        for attr in parts[k:]:
            obj = getattr(obj, attr)
        return obj
    raise ModuleNotFoundError(dotted)


def test_every_function_the_method_map_names_exists():
    names = _names()
    c_names = set(re.findall(r"c:`([A-Za-z_][A-Za-z0-9_]*)`", DOC.read_text()))
    assert len(names) + len(c_names) > 60  # the map is the whole method, not a few lines
    missing = []
    for name in names:
        try:
            _resolve(name)
        except (ModuleNotFoundError, AttributeError):
            missing.append(name)
    assert not missing, f"docs/method.md names what the package does not have: {missing}"


def test_every_c_function_the_method_map_names_is_defined_in_the_core():
    """The map's C column (c:`name`) names functions the core's sources define."""
    core = DOC.parents[1] / "native" / "core"
    source = "\n".join(f.read_text() for f in sorted(core.glob("*.[ch]")))
    names = sorted(set(re.findall(r"c:`([A-Za-z_][A-Za-z0-9_]*)`", DOC.read_text())))
    assert len(names) > 25
    missing = [n for n in names if not re.search(rf"\b{n}\s*\([^;]*\)\s*{{", source)]
    assert not missing, f"docs/method.md names C functions the core does not define: {missing}"
