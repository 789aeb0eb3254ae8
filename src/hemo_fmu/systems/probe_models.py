"""The tree Models behind a system's tree FMUs, to name their probes after their vessels.

A native tree FMU carries its layout, not its scenario: its probes are known by name only
(``v23``).  The scenario of the FMU's model name (``fmu_circle_of_willis``: the bundled
``fmu_circle_of_willis.toml``, or the one in the working directory's scenarios/) names the
vessel of each probe; it is used only when its probes are exactly the FMU's.  This lives
above the co-simulation (which knows SSP and FMUs only, tests/test_layers.py): the command
line passes the result to ``run_cosim(tree_models=...)``.
"""
from __future__ import annotations

import re
from pathlib import Path


def tree_models(vsys) -> dict:
    """{component: Model} for the tree FMUs whose scenario is found (see the module's text)."""
    from ..cosim.record import probe_names
    from ..paths import bundled_scenarios_dir, scenarios_dir
    from ..scenario import load_scenario
    out = {}
    for comp, probes in probe_names(vsys).items():
        name = getattr(vsys.descriptions.get(comp), "modelName", None)
        if not name or not re.fullmatch(r"[A-Za-z0-9_.\-]+", name):
            continue
        for folder in dict.fromkeys((scenarios_dir(), bundled_scenarios_dir())):
            path = Path(folder) / f"{name}.toml"
            try:
                model = load_scenario(path) if path.is_file() else None
            except Exception:  # a figure's names are not worth a failed run
                model = None
            if model is not None and {p.name for p in model.probes} == set(probes.values()):
                out[comp] = model
                break
    return out
