"""A study's base may be any model file hemo-fmu reads: an openBF YAML model runs in a
study exactly as it runs on its own (SSP bases: tests/test_study_ssp.py)."""
from pathlib import Path

import numpy as np
import pytest

from hemo_fmu.openbf import load_openbf
from hemo_fmu.simulation import Simulation
from hemo_fmu.errors import ScenarioError
from hemo_fmu.study import feature_columns, run_study, sample_features
from hemo_fmu.study.runners import probe_distance
from hemo_fmu.study.storage import ResultStore

ROOT = Path(__file__).resolve().parents[1]
YAML = ROOT / "scenarios" / "data" / "boileau2015_cca" / "cca.yaml"
PROBE = "common_carotid_artery"  # openBF's midpoint probe of its one vessel


def _study(tmp_path, base, stiffness):
    path = tmp_path / "study_openbf.toml"
    path.write_text(f'[study]\nname = "openbf_cca"\nbase = "{base}"\ndesign = "list"\n\n'
                    f'[run]\nmax_cycles = 2\n\n'
                    f'[[parameters]]\nname = "stiffness"\ntype = "E"\nvalues = {stiffness!r}\n\n'
                    f'[[parameters]]\nname = "R2_scale"\ntype = "R2"\nvalues = {[1.0] * len(stiffness)!r}\n')
    return path


def test_a_study_of_an_openbf_model_runs_sample_0_as_the_model_runs_alone(tmp_path):
    table = run_study(_study(tmp_path, YAML, [1.0, 1.2]), tmp_path / "out", workers=0, progress=False)
    assert table.complete and [r["status"] for r in table] == ["ok", "ok"]
    model = load_openbf(YAML)
    model.run.max_cycles = 2  # the study's [run] override
    direct = Simulation(model).run()
    # sample 0 (every scale 1): bit for bit the YAML run alone, waveforms and features
    _, waves = ResultStore(tmp_path / "out").load(0)
    assert np.array_equal(waves["t"], direct.times - direct.times[0])
    for k, q in enumerate("PQA"):
        assert np.array_equal(waves[q], direct.samples[:, :, k].astype(np.float32)), q
    features = sample_features(direct.times - direct.times[0], direct.samples[:, :, 0],
                               direct.samples[:, :, 1], [PROBE], [], lambda a, b: probe_distance(model, a, b))
    for column in feature_columns([PROBE], []):
        assert table[0][column] == features[column], column
    assert table[0]["cycles"] == direct.cycles
    # the parameters act on the YAML's vessel: a 20 % stiffer wall raises the pulse pressure
    assert table[1][f"{PROBE}.PP_mmHg"] > table[0][f"{PROBE}.PP_mmHg"] * 1.01


def test_a_study_base_of_another_kind_is_named_before_anything_runs(tmp_path):
    other = tmp_path / "other_study.toml"
    other.write_text('[study]\nname = "x"\nbase = "cca.toml"\ndesign = "grid"\n')
    with pytest.raises(ScenarioError) as err:
        run_study(_study(tmp_path, other, [1.0]), tmp_path / "out", workers=0, progress=False)
    assert str(other) in str(err.value) and "this is a study file" in str(err.value)
    assert not (tmp_path / "out").exists()  # refused before the results folder is made
