"""Studies on a real two-worker Dask LocalCluster (no mocks): equality with direct runs,
failing samples, resume after a limit and after a hard kill."""
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import distributed  # a dependency of the study command: no skip when it is missing
import numpy as np
import pytest

from hemo_fmu.physics import MMHG
from hemo_fmu.scenario import model_from_dict
from hemo_fmu.simulation import Simulation
from hemo_fmu.study import (StudyError, feature_columns, probe_distance, read_table, read_waveforms,
                            run_study, sample_features)
from hemo_fmu.study.spec import PWVPair

ROOT = Path(__file__).resolve().parents[1]
CCA = ROOT / "scenarios" / "cca.toml"
COARSE = 'cell_size = 4.0e-3\nmax_cycles = 3\n'  # short runs; both sides of a comparison use them


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None, env={"NUMBA_NUM_THREADS": "1"})
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def _study(tmp_path, name, params, design="grid", run=COARSE, extra=""):
    text = f'[study]\nname = "{name}"\nbase = "{CCA}"\ndesign = "{design}"\n{extra}\n[run]\n{run}\n'
    for p in params:
        text += "[[parameters]]\n" + "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in p.items())
    text += '[[pwv]]\nname = "io"\nfrom = "inlet"\nto = "outlet"\n'
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


GRID = [{"name": "stiffness", "type": "E", "vessels": ["cca"], "values": [0.8, 1.25]},
        {"name": "R2_scale", "type": "R2", "ports": ["outlet"], "values": [0.8, 1.25]}]


def _strip(rows):
    return [{k: v for k, v in r.items() if k not in ("wall_time_s", "cpu_time_s")} for r in rows]


@pytest.mark.slow  # a two-worker Dask cluster
def test_grid_equals_direct_runs_of_the_modified_scenarios(tmp_path, client):
    path = _study(tmp_path, "grid", GRID)
    with distributed.get_task_stream(client) as ts:
        table = run_study(path, tmp_path / "out", client=client, progress=False)
    tasks = [t for t in ts.data if str(t["key"]).startswith("hemo-study")]
    # every sample ran as a task on the cluster's worker processes (not in this process);
    # how Dask shares four tasks between two workers depends on the load, so not asserted
    assert len(tasks) == 4
    assert {t["worker"] for t in tasks} <= set(client.scheduler_info()["workers"])
    assert table.complete and [r["id"] for r in table] == [0, 1, 2, 3]
    assert [(r["stiffness"], r["R2_scale"]) for r in table] == [(0.8, 0.8), (0.8, 1.25), (1.25, 0.8), (1.25, 1.25)]
    names = ["inlet", "mid", "outlet"]
    columns = feature_columns(names, [PWVPair("io", "inlet", "outlet")])
    waves = read_waveforms(tmp_path / "out")
    for k, row in enumerate(table):
        # the same change made in the scenario itself: E and R2 scaled in the TOML data
        data = tomllib.loads(CCA.read_text())
        data["vessels"][0]["E"] *= row["stiffness"]
        data["vessels"][0]["cell_size"] = 4.0e-3
        data["ports"][1]["R2"] *= row["R2_scale"]
        data["run"]["max_cycles"] = 3
        model = model_from_dict(data, str(CCA), CCA.parent)
        res = Simulation(model).run()
        S = res.samples
        direct = sample_features(res.times - res.times[0], S[:, :, 0], S[:, :, 1], names,
                                 [PWVPair("io", "inlet", "outlet")], lambda a, b: probe_distance(model, a, b))
        assert row["status"] == "ok" and row["cycles"] == res.cycles and row["converged"] == res.converged
        for c in columns:
            assert row[c] == pytest.approx(direct[c], rel=1e-10, abs=1e-12), c
        # and a feature computed here from the raw probe, not through the feature code
        assert row["mid.P_sys_mmHg"] == pytest.approx(np.max(res.probe("mid", "P")[:-1]) / MMHG, rel=1e-10)
        assert np.allclose(waves["P"][k].T, S[:, :, 0], rtol=1e-6)  # float32 storage
    # samples.csv holds the same numbers, exactly
    assert _strip(read_table(tmp_path / "out")) == _strip(table)
    assert table.column("stiffness").tolist() == [0.8, 0.8, 1.25, 1.25]


@pytest.mark.slow  # a two-worker Dask cluster
def test_failing_sample_is_recorded_and_the_others_complete(tmp_path, client):
    params = [{"name": "stiffness", "type": "E", "values": [1.0, 0.01, -1.0, 1.1]},
              {"name": "inflow", "type": "inflow", "values": [1.0, 10.0, 1.0, 1.0]}]
    # from rest, where the 10x inflow's front into the 100x softer vessel is supersonic (its mean
    # state, a vessel inflated by the mean pressure, carries the flow)
    path = _study(tmp_path, "fail", params, design="list", run=COARSE + 'initial = "rest"\n')
    table = run_study(path, tmp_path / "out", client=client, progress=False)
    assert [r["status"] for r in table] == ["ok", "failed", "invalid", "ok"]
    assert "supersonic" in table[1]["message"] and "cca" in table[1]["message"]
    assert "> 0" in table[2]["message"]
    assert table[1]["mid.P_sys_mmHg"] is None and table[1]["wall_time_s"] > 0
    assert np.isfinite(table[0]["mid.P_sys_mmHg"]) and np.isfinite(table[3]["mid.P_sys_mmHg"])
    rows = read_table(tmp_path / "out")
    assert [r["status"] for r in rows] == ["ok", "failed", "invalid", "ok"]
    waves = read_waveforms(tmp_path / "out")
    assert np.all(np.isnan(waves["P"][1])) and np.all(np.isfinite(waves["P"][0]))
    # a failed sample is a result: a rerun has nothing to do and changes nothing
    stat = os.stat(tmp_path / "out" / "samples" / "000001.npz").st_mtime_ns
    again = run_study(path, tmp_path / "out", client=client, progress=False)
    assert _strip(again) == _strip(table)
    assert os.stat(tmp_path / "out" / "samples" / "000001.npz").st_mtime_ns == stat


def _stats(out):
    return {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in (out / "samples").glob("[0-9]*.npz")}


@pytest.mark.slow  # a two-worker Dask cluster
def test_resume_after_a_sample_limit(tmp_path, client):
    path = _study(tmp_path, "limit", GRID)
    part = run_study(path, tmp_path / "out", client=client, progress=False, max_samples=2)
    assert [r["id"] for r in part] == [0, 1] and not part.complete
    assert len(read_table(tmp_path / "out")) == 2
    before = _stats(tmp_path / "out")
    full = run_study(path, tmp_path / "out", client=client, progress=False)
    after = _stats(tmp_path / "out")
    assert all(after[name] == st for name, st in before.items())  # not run again
    ref = run_study(path, tmp_path / "ref", client=client, progress=False)
    assert _strip(full) == _strip(ref) and _strip(read_table(tmp_path / "out")) == _strip(ref)


@pytest.mark.slow
def test_resume_after_the_study_process_is_killed(tmp_path, client):
    values = [0.9, 0.95, 1.0, 1.05, 1.1, 1.15]
    params = [{"name": "stiffness", "type": "E", "values": values}]
    path = _study(tmp_path, "kill", params, design="list", run="max_cycles = 3\n")  # ~0.7 s a sample
    out = tmp_path / "out"
    log = open(tmp_path / "log.txt", "w")
    proc = subprocess.Popen([sys.executable, "-m", "hemo_fmu.study", str(path), "--out", str(out),
                             "--workers", "1", "--no-progress"], stdout=log, stderr=log,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 300  # a kernel recompile under load is slow
        while len(list((out / "samples").glob("[0-9]*.npz"))) < 2:
            assert proc.poll() is None, (tmp_path / "log.txt").read_text()
            assert time.monotonic() < deadline, "the study did not persist 2 samples in time"
            time.sleep(0.02)
        os.killpg(proc.pid, signal.SIGKILL)  # the study process and its Dask workers, no cleanup
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        log.close()
    before = _stats(out)
    assert 2 <= len(before) < len(values), "the kill came too late to test a resume"
    assert not (out / "samples.csv").exists()  # it is written only when a run ends
    resumed = run_study(path, out, client=client, progress=False)
    assert all(_stats(out)[name] == st for name, st in before.items())
    rows = read_table(out)
    assert [r["id"] for r in rows] == list(range(len(values)))  # every sample once
    ref = run_study(path, tmp_path / "ref", client=client, progress=False)
    assert _strip(rows) == _strip(ref) == _strip(resumed)


def test_a_changed_study_is_not_mixed_with_old_results(tmp_path):
    path = _study(tmp_path, "changed", GRID)
    run_study(path, tmp_path / "out", workers=0, progress=False, max_samples=0)
    path.write_text(path.read_text().replace("[0.8, 1.25]", "[0.7, 1.25]", 1))
    with pytest.raises(StudyError, match="another study"):
        run_study(path, tmp_path / "out", workers=0, progress=False)


def test_cli_hook_exit_codes_and_outputs(tmp_path, capsys):
    import argparse
    from hemo_fmu.cli.study import add_study_arguments, study_main
    parser = argparse.ArgumentParser(prog="hemo-fmu")
    sub = parser.add_subparsers(dest="command")
    add_study_arguments(sub.add_parser("study"))  # as hemo_fmu.cli wires it
    path = _study(tmp_path, "cli", GRID, run='cell_size = 4.0e-3\nmax_cycles = 1\n')
    out = tmp_path / "out"
    argv = ["study", str(path), "--out", str(out), "--workers", "0", "--no-progress"]
    assert study_main(parser.parse_args(argv + ["--max-samples", "1"])) == 1  # samples remain
    assert study_main(parser.parse_args(argv + ["--plot"])) == 0
    assert len(read_table(out)) == 4
    assert {p.name for p in out.glob("*.png")} == {"hist_inlet.png", "hist_mid.png", "hist_outlet.png", "hist_pwv.png"}
    bad = tmp_path / "bad.toml"
    bad.write_text(path.read_text().replace('type = "E"', 'type = "Young"'))
    assert study_main(parser.parse_args(["study", str(bad), "--out", str(tmp_path / "o2")])) == 2  # bad input
    err = capsys.readouterr().err
    assert err.startswith("hemo-fmu: error: ") and "parameters[0].type" in err
    with pytest.raises(SystemExit):  # --workers and --scheduler exclude each other
        parser.parse_args(argv + ["--scheduler", "tcp://127.0.0.1:1"])


def test_an_unexpected_error_is_listed_and_runs_again(tmp_path, monkeypatch):
    # not a mock of Dask: the in-process path (workers=0) with a runner that breaks once
    from hemo_fmu.study import runners
    path = _study(tmp_path, "err", GRID[:1], run='cell_size = 4.0e-3\nmax_cycles = 1\n')
    real = runners.ScenarioRunner.run_sample

    def broken(self, values):
        if values["stiffness"] == 1.25:
            raise RuntimeError("disk on fire")
        return real(self, values)

    monkeypatch.setattr(runners.ScenarioRunner, "run_sample", broken)
    first = run_study(path, tmp_path / "out", workers=0, progress=False)
    assert [r["status"] for r in first] == ["ok", "error"] and "disk on fire" in first[1]["message"]
    assert not first.complete
    stat = os.stat(tmp_path / "out" / "samples" / "000000.npz").st_mtime_ns
    monkeypatch.setattr(runners.ScenarioRunner, "run_sample", real)
    second = run_study(path, tmp_path / "out", workers=0, progress=False)
    assert [r["status"] for r in second] == ["ok", "ok"] and second.complete
    assert os.stat(tmp_path / "out" / "samples" / "000000.npz").st_mtime_ns == stat  # not rerun
    assert sorted(p.name for p in (tmp_path / "out" / "samples").iterdir()) == ["000000.npz", "000001.npz"]
