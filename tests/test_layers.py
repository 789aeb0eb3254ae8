"""The package's layers, checked on its import graph drawn from the code (tools/import_graph.py,
every import statement, lazy ones inside functions too).

* no import cycle anywhere in hemo_fmu;
* the command line (hemo_fmu.cli) is on top: only it and the ``__main__`` entry points
  import it;
* the solver core imports nothing above it (no files, FMUs, master or studies);
* the co-simulation package is SSP files and the master over fmpy: it imports neither the
  solver, nor the FMU builders, nor the project's own systems, nor the studies.
"""
import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"

_spec = importlib.util.spec_from_file_location("import_graph", ROOT / "tools" / "import_graph.py")
import_graph = importlib.util.module_from_spec(_spec)
sys.modules["import_graph"] = import_graph
_spec.loader.exec_module(import_graph)

# physics, ports, stenosis -> core (the C solver through ctypes) -> network -> simulation, with the plain model
CORE = {"physics", "ports", "stenosis", "core", "network", "partition", "simulation", "failures", "controller", "steady",
        "model", "profiles", "units", "rows", "integrators", "errors"}
CLI = "hemo_fmu.cli"


def _graph():
    return import_graph.import_graph(SRC)


def _short(name):
    return name.removeprefix("hemo_fmu.")


def _under(module, package):
    return module == package or module.startswith(package + ".")


def test_the_package_has_no_import_cycle():
    assert import_graph.cycles(_graph()) == []


def test_only_the_entry_points_import_the_command_line():
    graph = _graph()
    offenders = sorted(f"{_short(m)} -> {_short(t)}" for m, targets in graph.items() for t in targets
                       if _under(t, CLI) and not _under(m, CLI) and not m.endswith(".__main__"))
    assert offenders == []
    # and the command line does import the subsystems it drives
    below = {t for m, targets in graph.items() if _under(m, CLI) for t in targets if not _under(t, CLI)}
    for used in ("hemo_fmu.simulation", "hemo_fmu.cosim.run", "hemo_fmu.study.execute", "hemo_fmu.fmu.build",
                 "hemo_fmu.systems.bundled", "hemo_fmu.load"):
        assert used in below, used


def test_the_solver_core_imports_nothing_above_it():
    graph = _graph()
    core = {f"hemo_fmu.{m}" for m in CORE}
    assert core <= set(graph)
    outside = sorted(f"{_short(m)} -> {_short(t)}" for m in core for t in graph[m] if t not in core)
    assert outside == []


def test_cosim_knows_ssp_and_fmus_only():
    graph = _graph()
    above = ("hemo_fmu.simulation", "hemo_fmu.core", "hemo_fmu.network", "hemo_fmu.scenario",
             "hemo_fmu.openbf", "hemo_fmu.load", "hemo_fmu.fmu", "hemo_fmu.systems", "hemo_fmu.study",
             "hemo_fmu.lumped")
    offenders = sorted(f"{_short(m)} -> {_short(t)}" for m, targets in graph.items()
                       if _under(m, "hemo_fmu.cosim") and not m.endswith(".__main__")
                       for t in targets if any(_under(t, a) for a in above))
    assert offenders == []


def test_the_graph_sees_lazy_imports_and_finds_a_cycle_through_them(tmp_path):
    """The checks above could pass by missing edges: on a tiny package with a cycle closed by
    an import inside a function (as cosim.run once imported the CLI's progress bar), the
    graph has the edge and the cycle is found."""
    pkg = tmp_path / "hemo_fmu"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "top.py").write_text("from .sub import run\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "run.py").write_text("def bar():\n    from ..top import thing\n    return thing\n")
    (pkg / "alone.py").write_text("import hemo_fmu.sub.run\n")
    graph = import_graph.import_graph(tmp_path)
    assert graph["hemo_fmu.sub.run"] == {"hemo_fmu.top"}
    assert graph["hemo_fmu.alone"] == {"hemo_fmu.sub.run"}
    assert import_graph.cycles(graph) == [["hemo_fmu.sub.run", "hemo_fmu.top"]]
