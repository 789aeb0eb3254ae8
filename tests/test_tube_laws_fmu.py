"""A tree FMU builds from a scenario whose vessels have the three tube laws, and its steps
through fmpy give what the same model gives in-process (the FMU carries the law fields)."""
import numpy as np

import hemo_fmu
from hemo_fmu.fmu import TreeUnit

SCENARIO = """
[scenario]
name = "mixed_laws"
units = "SI"

[blood]
rho = 1060.0
mu = 4.0e-3

[run]
end_time = 1.0
output_dt = 1.0e-3

[[vessels]]
name = "parent"
length = 0.1
radius = 6.0e-3
beta = 1.25e6
cell_size = 5.0e-3

[[vessels]]
name = "olu"
length = 0.08
radius = 4.0e-3
law = "olufsen"
cell_size = 5.0e-3

[[vessels]]
name = "pow"
length = 0.08
radius = 4.5e-3
beta = 2.0e6
law = "power"
P_collapse = -1500.0
cell_size = 5.0e-3

[[ports]]
name = "inlet"
at = "parent:proximal"
type = "flow"
waveform = { kind = "half_sine", amplitude = 1.5e-4, duration = 0.3 }

[[ports]]
name = "out_olu"
at = "olu:distal"
type = "windkessel"
R2 = 1.5e9
C = 4.0e-10

[[ports]]
name = "out_pow"
at = "pow:distal"
type = "windkessel"
R2 = 2.0e9
C = 3.0e-10

[[junctions]]
name = "split"
ends = ["parent:distal", "olu:proximal", "pow:proximal"]

[[probes]]
name = "olu_mid"
vessel = "olu"
position = 0.04

[[probes]]
name = "pow_mid"
vessel = "pow"
position = 0.04
"""


def test_tree_fmu_with_mixed_tube_laws_steps_like_the_model(tmp_path):
    from hemo_fmu.fmu import build_fmu
    from support.fmu_host import FmuInstance

    path = tmp_path / "mixed_laws.toml"
    path.write_text(SCENARIO)
    fmu = build_fmu(path, tmp_path / "mixed_laws.fmu")
    inst = FmuInstance(fmu, "mixed").initialize()
    try:
        for k in range(60):
            assert inst.step(k * 1e-3, 1e-3) == "ok"
        got = [inst.get("olu_mid.P"), inst.get("pow_mid.P")]
    finally:
        inst.free()
    ref = TreeUnit(hemo_fmu.load_scenario(path))
    assert [v.law for v in ref.model.vessels] == ["elastic", "olufsen", "power"]
    for k in range(60):
        ref.step(k * 1e-3, 1e-3)
    want = [ref.values["olu_mid.P"], ref.values["pow_mid.P"]]
    assert np.all(np.isfinite(got)) and min(want) > 10.0  # the pulse has reached both daughters
    assert got == want
