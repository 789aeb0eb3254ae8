"""Figures a modeller reads for networks (issue 25, item 4), tested as the data they draw.

* labels: a probe is named after its vessel when its name is generic (openBF's v1 ... v33),
  its own ``label`` when the scenario gives one; an openBF model's labels are its vessels;
* scales: the rows of probes.png hold probes whose peak flows are within a factor 4, so a
  1 mL/s probe's panel is below 10 mL/s beside the aorta's 470 mL/s; few probes of one scale
  (the CCA) keep the classic two-panel figure;
* network.png: one edge per vessel, the circle's communicating arteries the loops, colours
  that follow the midpoint pressures;
* cosim records the tree's probes by default, --record narrows, a pattern matching nothing
  is refused; the figures exist and are PNGs.
"""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib
import numpy as np
import pytest

from hemo_fmu import load_scenario
from hemo_fmu.cli import main
from hemo_fmu.errors import ScenarioError
from hemo_fmu.load import load_model
from hemo_fmu.plots import (Trace, classic_layout, flow_groups, is_generic_name, network_data,
                            network_graph, panel_limits, probe_labels, probe_pages, tree_layout,
                            vessel_pressures)
from hemo_fmu.scenario import model_from_dict
from hemo_fmu.simulation import Simulation
from hemo_fmu.units import MMHG

REPO = Path(__file__).resolve().parents[1]
SCEN = REPO / "scenarios"
PNG = b"\x89PNG\r\n\x1a\n"


def _is_png(path):
    data = Path(path).read_bytes()
    return data[:8] == PNG and len(data) > 1000 and data[-8:-4] == b"IEND"


@pytest.fixture(scope="module")
def willis():
    model = load_scenario(SCEN / "circle_of_willis.toml")
    return model, Simulation(model).run(max_cycles=2)


# ---------------------------------------------------------------------- labels
def test_generic_names_are_numbers_with_a_generic_prefix():
    for name in ("v1", "V33", "12", "p7", "probe_3", "vessel-2"):
        assert is_generic_name(name), name
    for name in ("mid", "inlet", "aorta", "l_mca", "iliac_1", "cca_mid"):
        assert not is_generic_name(name), name


def test_the_circle_of_willis_probes_are_named_after_their_vessels(willis):
    model, _ = willis
    labels = probe_labels(model)
    assert labels["v23"] == "l_mca" and labels["v1"] == "ascending_aorta" and labels["v22"] == "basilar"
    assert labels == {p.name: p.vessel for p in model.probes}


def test_an_openbf_model_is_labelled_by_its_vessels():
    model = load_model(SCEN / "data" / "boileau2015_adan56" / "adan56.yaml")
    labels = probe_labels(model)
    assert len(labels) == len(model.probes) == 77
    assert set(labels.values()) == {v.name for v in model.vessels}


def _scenario(probes, **extra):
    return {"scenario": {"name": "t"}, "run": {"period": 1.0},
            "vessels": [{"name": "aorta", "length": 0.2, "radius": 0.012, "E": 4e5, "h": 1.4e-3,
                         "cell_size": 5e-3}],
            "ports": [{"name": "in", "at": "aorta:proximal", "type": "flow",
                       "waveform": {"kind": "half_sine", "amplitude": 1e-4, "duration": 0.3}},
                      {"name": "out", "at": "aorta:distal", "type": "windkessel", "R1": 1e7,
                       "R2": 1e8, "C": 1e-8}],
            "probes": probes, **extra}


def test_a_probe_label_in_the_scenario_names_it_and_is_checked():
    model = model_from_dict(_scenario([
        {"name": "p1", "vessel": "aorta", "fraction": 0.25},
        {"name": "p2", "vessel": "aorta", "fraction": 0.75, "label": "Aorta, distal"},
        {"name": "mid", "vessel": "aorta", "fraction": 0.5}]))
    assert [p.label for p in model.probes] == [None, "Aorta, distal", None]
    # p1 is generic and alone of its kind on the vessel now that p2 has a label
    assert probe_labels(model) == {"p1": "aorta", "p2": "Aorta, distal", "mid": "mid"}
    assert "label" not in model.to_dict()["probes"][0]  # (unlabelled probes: written as before)
    assert model.to_dict()["probes"][1]["label"] == "Aorta, distal"
    for bad in ("", "   ", "x" * 61, "two\nlines", 3):
        with pytest.raises(ScenarioError, match="label"):
            model_from_dict(_scenario([{"name": "p", "vessel": "aorta", "fraction": 0.5, "label": bad}]))


def test_two_generic_probes_on_one_vessel_say_where():
    model = model_from_dict(_scenario([{"name": "v1", "vessel": "aorta", "fraction": 0.25},
                                       {"name": "v2", "vessel": "aorta", "fraction": 0.75}]))
    assert probe_labels(model) == {"v1": "aorta @ 25%", "v2": "aorta @ 75%"}


# ---------------------------------------------------------------------- scales
def _trace(name, peak, n=200):
    t = np.linspace(0.0, 1.0, n)
    return Trace(name, name, 80 + 40 * np.sin(np.pi * t), peak * np.sin(np.pi * t) ** 2 - 0.05 * peak)


def test_rows_hold_flows_of_one_scale_and_a_1_ml_probe_reads_below_10_ml():
    traces = [_trace("aorta", 470.0), _trace("subclavian", 60.0), _trace("carotid", 9.0),
              _trace("ica", 4.5), _trace("mca", 2.8), _trace("aca", 1.0), _trace("pcoa", 0.3)]
    groups = flow_groups(traces)
    assert sorted(t.name for g in groups for t in g) == sorted(t.name for t in traces)
    for g in groups:
        peaks = [t.flow_scale for t in g]
        assert peaks == sorted(peaks, reverse=True) and max(peaks) <= 4.0 * min(peaks) + 1e-12
        lo, hi = panel_limits([t.Q for t in g])
        assert all(lo <= t.Q.min() and t.Q.max() <= hi for t in g)  # the range holds its flows
    small = next(g for g in groups if any(t.name == "aca" for t in g))
    assert "aorta" not in [t.name for t in small]
    assert panel_limits([t.Q for t in small])[1] < 10.0
    pages, drawn = probe_pages(traces)
    assert len(pages) == 1 and not classic_layout(pages) and len(drawn) == len(traces)


def test_few_probes_of_one_scale_keep_the_classic_figure():
    traces = [_trace("inlet", 13.3), _trace("mid", 12.4), _trace("outlet", 11.5)]
    pages, _ = probe_pages(traces)
    assert classic_layout(pages) and [t.name for t in pages[0][0]] == ["inlet", "mid", "outlet"]


def test_large_models_are_paged_and_capped():
    peaks = np.geomspace(500.0, 0.05, 77)
    pages, drawn = probe_pages([_trace(f"v{k}", p) for k, p in enumerate(peaks)])
    assert 2 <= len(pages) <= 4 and all(len(p) <= 8 for p in pages)
    assert all(len(g) <= 5 for p in pages for g in p) and len(drawn) == 77
    pages, drawn = probe_pages([_trace(f"v{k}", p) for k, p in enumerate(np.geomspace(1e4, 1e-6, 200))])
    assert len(pages) <= 4 and len(drawn) < 200  # a subset, spread over the probes


# ---------------------------------------------------------------------- network.png
def test_the_network_graph_has_one_edge_per_vessel_and_the_circle_closes_by_its_communicating_arteries(willis):
    model, _ = willis
    graph = network_graph(model)
    assert [v for v, _, _ in graph.edges] == [v.name for v in model.vessels]
    assert graph.root == "port:inlet"
    layout = tree_layout(graph)
    assert set(layout.pos) == set(graph.nodes)
    # a spanning tree of the connected graph: nodes - 1 tree edges, the rest close loops
    assert len(graph.edges) - len(layout.loops) == len(graph.nodes) - 1
    assert set(layout.loops) <= {"l_pcoa", "r_pcoa", "acoa", "l_vertebral", "r_vertebral"}
    assert {"l_pcoa", "r_pcoa", "acoa"} <= set(layout.loops) and len(layout.loops) == 4


def test_a_tree_without_loops_and_a_stenosis_node():
    model = load_scenario(SCEN / "cca_stenosis.toml")
    graph = network_graph(model)
    assert len(graph.edges) == len(model.vessels) == 2
    assert [k for k in graph.kind.values()].count("stenosis") == 1
    assert tree_layout(graph).loops == []


def test_network_colours_follow_the_midpoint_pressures(willis):
    model, result = willis
    pressures = vessel_pressures(result, model)
    assert set(pressures) == {v.name for v in model.vessels}
    # the probes of this scenario sit at the midpoints: the same mean as at the probe
    k = result.probe_names.index("v23")
    assert pressures["l_mca"]["mean"] == pytest.approx(result.samples[:-1, k, 0].mean() / MMHG, rel=1e-12)
    for quantity in ("mean", "pulse"):
        data = network_data(model, result, quantity)
        assert len(data["segments"]) == len(model.vessels)
        lo, hi = data["limits"]
        cmap = matplotlib.colormaps["viridis"]
        values = {v: value for v, _, value, _, _ in data["segments"]}
        assert lo == min(values.values()) and hi == max(values.values())
        for vessel, pts, value, colour, how in data["segments"]:
            assert value == pytest.approx(pressures[vessel][quantity])
            assert np.allclose(colour, cmap((value - lo) / (hi - lo)))
        ranked = sorted(data["segments"], key=lambda s: s[2])  # lowest pressure: the map's start
        assert np.allclose(ranked[0][3], cmap(0.0)) and np.allclose(ranked[-1][3], cmap(1.0))
    assert pressures["ascending_aorta"]["mean"] > pressures["l_aca_a2"]["mean"]


# ---------------------------------------------------------------------- run --plot
def test_run_plot_of_a_network_writes_its_figures(tmp_path, capsys):
    out = tmp_path / "willis"
    assert main(["run", str(SCEN / "circle_of_willis.toml"), "--out", str(out), "--cycles", "1",
                 "--plot", "--quiet"]) == 0
    names = sorted(p.name for p in out.glob("*.png"))
    assert names[0] == "network.png" and "probes.png" in names and "space_time.png" in names
    assert all(_is_png(out / n) for n in names)


def test_run_plot_of_one_vessel_has_no_network_figure(tmp_path, capsys):
    out = tmp_path / "cca"
    assert main(["run", "cca", "--out", str(out), "--cycles", "1", "--plot", "--quiet"]) == 0
    assert sorted(p.name for p in out.glob("*.png")) == ["probes.png", "space_time.png"]
    assert all(_is_png(p) for p in out.glob("*.png"))


# ---------------------------------------------------------------------- cosim
@pytest.fixture(scope="module")
def willis_ssd(tmp_path_factory):
    from hemo_fmu.systems.bundled import build_fmus, bundled_system, write_ssp
    folder = tmp_path_factory.mktemp("willis_fmus")
    build_fmus(bundled_system("heart_circle_of_willis"), folder)
    return write_ssp("heart_circle_of_willis", folder / "heart_circle_of_willis.ssd", fmu_dir=folder,
                     cycles=1)


def _short(ssd, stop=0.02):
    from hemo_fmu.cosim import load_system
    vs = load_system(ssd)
    vs.system.stop_time = stop
    return vs


def test_cosim_records_the_tree_probes_by_default_and_record_narrows(willis_ssd, tmp_path):
    from hemo_fmu.cosim import run_cosim
    from hemo_fmu.cosim.errors import MasterSettingsError
    model = load_scenario(SCEN / "fmu_circle_of_willis.toml")
    vs = _short(willis_ssd)
    before = list(vs.system.master.record)
    from hemo_fmu.systems.probe_models import tree_models
    models = tree_models(vs)
    assert list(models) == ["tree"]
    r = run_cosim(None, tmp_path / "all", system=vs, tree_models=models)
    assert vs.system.master.record == before  # the caller's system is not changed
    for p in model.probes:
        assert f"tree.{p.name}.P" in r.columns and f"tree.{p.name}.Q" in r.columns
    assert "tree.inlet.Q" in r.columns and "heart.P_lv" in r.columns  # and what it recorded before
    summary = json.loads((tmp_path / "all" / "summary.json").read_text())
    assert summary["record"] is None and summary["signal_labels"]["tree.v23.P"] == "l_mca"

    run_cosim(None, tmp_path / "bare", system=_short(willis_ssd))  # no models: the probes' names
    bare = json.loads((tmp_path / "bare" / "summary.json").read_text())["signal_labels"]
    assert bare["tree.v23.P"] == "v23"
    r = run_cosim(None, None, system=_short(willis_ssd), record=["tree.v2*.Q", "heart.P_lv"])
    assert r.columns == ["t"] + [f"tree.v{k}.Q" for k in [2] + list(range(20, 30))] + ["heart.P_lv"]
    assert np.all(np.isfinite(r.data)) and r["tree.v2.Q"].max() > 0.0
    with pytest.raises(MasterSettingsError, match="'tree.nope' matches no output"):
        run_cosim(None, None, system=_short(willis_ssd), record="tree.nope")


def test_cosim_plot_shows_the_cerebral_arteries(willis_ssd, tmp_path, capsys):
    out = tmp_path / "plot"
    assert main(["cosim", str(willis_ssd), "--out", str(out), "--plot", "--quiet"]) == 0
    assert _is_png(out / "results.png") and _is_png(out / "probes.png")
    from hemo_fmu.cosim.plots import probe_traces
    from hemo_fmu.cosim.run import CosimResult
    import csv
    with open(out / "results.csv") as fh:
        columns = next(csv.reader(fh))
    data = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)
    summary = json.loads((out / "summary.json").read_text())
    traces = probe_traces(CosimResult(columns, data, summary, out))
    labels = {t.label for t in traces}
    assert {"l_mca", "r_mca", "basilar", "acoa", "l_pcoa"} <= labels and len(traces) == 33
    groups = flow_groups(traces)
    mca = next(g for g in groups if any(t.label == "l_mca" for t in g))
    assert "ascending_aorta" not in {t.label for t in mca}
    assert panel_limits([t.Q for t in mca])[1] < 10.0  # mL/s: read beside the aorta's hundreds

    narrow = tmp_path / "narrow"
    assert main(["cosim", str(willis_ssd), "--out", str(narrow), "--record", "tree.v23.*",
                 "--record", "heart.P_lv", "--quiet"]) == 0
    with open(narrow / "results.csv") as fh:
        # every output of probe v23: P, Q and the elastic pressure P_elastic (fmus/README.md)
        assert next(csv.reader(fh)) == ["t", "tree.v23.P", "tree.v23.Q", "tree.v23.P_elastic", "heart.P_lv"]
    capsys.readouterr()
    assert main(["cosim", str(willis_ssd), "--out", str(tmp_path / "bad"), "--record", "nope.*",
                 "--quiet"]) == 2
    assert "--record: 'nope.*' matches no output" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()
