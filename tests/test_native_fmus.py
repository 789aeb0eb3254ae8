"""The native FMUs (hemo-fmu build's default): the C core and native/fmi as the binary, no
Python on the host.

Each tree FMU runs exactly what TreeUnit runs (the same arrays, the same core), each lumped
FMU exactly what the Python model classes run (the same C functions), so the comparisons are
to the bit; FMI 3.0 against FMI 2.0 to the bit; a plain C host (gcc on Linux, mingw-w64 under
wine) exercises every call sequence FMI forbids and the state round trip; the other
platforms' binaries export every function of the official headers.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmpy import extract, read_model_description

from hemo_fmu.fmu import build_fmu, build_heart, build_venous_return, build_windkessel
from hemo_fmu.fmu.native_build import BINARY_DIR, PLATFORMS
from hemo_fmu.fmu.tree_unit import TreeUnit
from hemo_fmu.scenario import load_scenario
from support.fmu_host import FmuInstance
from support.fmus import WK, write_scenario

REPO = Path(__file__).resolve().parents[1]
HEADERS = REPO / "native" / "fmi" / "headers"
HOST_SOURCE = REPO / "tests" / "support" / "fmi2_host.c"
TREES = ["fmu_aortic_bifurcation", "fmu_circle_of_willis"]


def _inlet_pressure(t):
    """A ventricle-like source pressure [Pa]: a half sine of 16 kPa over 0.3 s a beat."""
    phase = t % 0.8
    return 1.6e4 * np.sin(np.pi * phase / 0.3) if phase < 0.3 else 0.0


@pytest.mark.parametrize("name", TREES)
def test_the_native_tree_is_tree_unit_to_the_bit(name, tmp_path):
    """Every output after every step equals TreeUnit's, with the inlet driven, cfl and the
    thread count changed mid-run and a state restored."""
    scenario = REPO / "scenarios" / f"{name}.toml"
    fmu = FmuInstance(build_fmu(scenario, tmp_path / f"{name}.fmu"), "tree").initialize()
    unit = TreeUnit(load_scenario(scenario))
    outputs = [v for v in unit.variables if v.kind == "output"]
    t, h, worst = 0.0, 1.0e-3, 0.0
    try:
        for k in range(120):
            p = _inlet_pressure(t)
            fmu.set(**{"inlet.P_src": p})
            unit.set("inlet.P_src", p)
            if k == 60:
                fmu.fmu.setReal([fmu.vr["cfl"]], [0.6])
                fmu.fmu.setInteger([fmu.vr["threads"]], [2])
                unit.set("cfl", 0.6)
                unit.set("threads", 2)
            assert fmu.step(t, h) == "ok", fmu.messages
            unit.step(t, h)
            t += h
            got = fmu.get_list([v.fmi_name for v in outputs])
            want = [unit.values[v.name] for v in outputs]
            worst = max(worst, max(abs(a - b) for a, b in zip(got, want)))
        assert worst == 0.0
        state = fmu.get_state()
        fmu.step(t, h)
        first = fmu.get_list([v.fmi_name for v in outputs])
        fmu.set_state(state)
        fmu.step(t, h)
        assert fmu.get_list([v.fmi_name for v in outputs]) == first
    finally:
        fmu.free()


def test_the_native_heart_windkessel_and_venous_return_are_the_python_models(tmp_path):
    """The lumped FMUs run the core's lumped models as the Python classes do: the same
    values after every step, to the bit."""
    from hemo_fmu.lumped import LeftHeart, Windkessel3
    from hemo_fmu.lumped.venous_return import VenousReturn

    h = 1.0e-3
    heart = FmuInstance(build_heart(tmp_path / "heart.fmu"), "heart").initialize()
    wk = FmuInstance(build_windkessel(tmp_path / "wk.fmu"), "wk").initialize(**WK)
    vr = FmuInstance(build_venous_return(tmp_path / "vr.fmu", n_inlets=2), "vr").initialize()
    ref_heart, ref_wk, ref_vr = LeftHeart(), Windkessel3(**WK), VenousReturn(n_inlets=2)
    try:
        for k in range(900):
            t = k * h
            q = max(0.0, 4e-4 * np.sin(np.pi * (t % 0.8) / 0.3)) if t % 0.8 < 0.3 else 0.0
            p_ao = 1.2e4
            heart.set(**{"aorta.Q": q, "aorta.P": p_ao})
            ref_heart.Q_ao, ref_heart.P_ao = q, p_ao
            wk.set(**{"inlet.Q": q})
            ref_wk.Q = q
            vr.set(Q_in_1=5e-5, Q_in_2=4e-5, Q_mv=8e-5)
            ref_vr.set_inflows([5e-5, 4e-5])
            ref_vr.Q_mv = 8e-5
            for fmu in (heart, wk, vr):
                assert fmu.step(t, h) == "ok", fmu.messages
            ref_heart.step(h)
            ref_wk.step(h)
            ref_vr.step(h)
            assert heart.get("P_lv", "V_lv", "Q_mv", "V_ao") == [ref_heart.P_lv, ref_heart.V_lv,
                                                                 ref_heart.state.Q_mv,
                                                                 ref_heart.state.V_ao]
            assert heart.get("aorta.open") == ref_heart.open
            assert wk.get("P_C", "Q_ven", "V_in") == [ref_wk.P_C, ref_wk.state.Q_ven, ref_wk.state.V_in]
            assert vr.get("P_la", "P_sv", "V_total") == [ref_vr.P_la, ref_vr.P_sv, ref_vr.total_volume]
    finally:
        for fmu in (heart, wk, vr):
            fmu.free()


def test_a_drained_ventricle_is_a_discard_with_the_state_unchanged(tmp_path):
    heart = FmuInstance(build_heart(tmp_path / "heart.fmu"), "heart").initialize()
    try:
        before = heart.get("V_lv")
        state = heart.get_state()
        heart.set(**{"aorta.Q": 10.0})
        assert heart.step(0.0, 0.1) == "discard"
        assert any(m[0] == "discard" and "fmi2DoStep discarded" in m[2] for m in heart.messages)
        assert heart.step(0.0, 1e-3) == "error"  # no step until a state is restored
        heart.set_state(state)
        heart.set(**{"aorta.Q": 1e-4})
        assert heart.step(0.0, 1e-3) == "ok"
        assert heart.get("V_lv") == pytest.approx(before - 1e-7, abs=1e-9)
    finally:
        heart.free()


def test_fmi3_is_fmi2_to_the_bit_and_gives_whole_vessel_fields(tmp_path):
    from fmpy.fmi3 import FMU3Slave

    scenario = REPO / "scenarios" / "fmu_aortic_bifurcation.toml"
    path3 = build_fmu(scenario, tmp_path / "tree3.fmu", fmi=3)
    md3 = read_model_description(str(path3))
    assert md3.fmiVersion == "3.0"
    v3 = {v.name: v for v in md3.modelVariables}
    fmu2 = FmuInstance(build_fmu(scenario, tmp_path / "tree2.fmu"), "tree").initialize()
    fmu3 = FMU3Slave(guid=md3.guid, unzipDirectory=extract(str(path3)),
                     modelIdentifier=md3.coSimulation.modelIdentifier, instanceName="tree3")
    fmu3.instantiate()
    fmu3.enterInitializationMode(startTime=0.0)
    fmu3.exitInitializationMode()
    unit = TreeUnit(load_scenario(scenario))
    outputs = [n for n, v in v3.items() if v.causality == "output" and not v.dimensions]
    t, h = 0.0, 1.0e-3
    try:
        for _ in range(60):
            p = _inlet_pressure(t)
            fmu2.set(**{"inlet.P_src": p})
            fmu3.setFloat64([v3["inlet.P_src"].valueReference], [p])
            unit.set("inlet.P_src", p)
            fmu2.step(t, h)
            fmu3.doStep(t, h)
            unit.step(t, h)
            t += h
            assert fmu3.getFloat64([v3[n].valueReference for n in outputs]) == fmu2.get_list(outputs)
        # the arrays: every cell of a vessel in one call, as the core has them
        lay = unit.sim.layout
        for vessel, cells in (("aorta", lay.cells_of("aorta")), ("iliac_1", lay.cells_of("iliac_1"))):
            var = v3[f"{vessel}.A_cells"]
            assert int(var.dimensions[0].start) == len(cells)
            A = fmu3.getFloat64([var.valueReference], nValues=len(cells))
            Q = fmu3.getFloat64([v3[f"{vessel}.Q_cells"].valueReference], nValues=len(cells))
            assert list(A) == list(unit.sim.A[cells]) and list(Q) == list(unit.sim.Q[cells])
        assert fmu3.getFloat64([v3["time"].valueReference])[0] == pytest.approx(t, abs=1e-15)
    finally:
        fmu2.free()
        fmu3.terminate()
        fmu3.freeInstance()
    with zipfile.ZipFile(path3) as z:
        names = set(z.namelist())
    assert {"sources/buildDescription.xml", "terminalsAndIcons/terminalsAndIcons.xml",
            "terminalsAndIcons/icon.png"} <= names
    assert {f"binaries/{p}/HemoTree_fmu_aortic_bifurcation{PLATFORMS[p][1]}"
            for p in ("x86_64-linux", "x86_64-windows", "x86_64-darwin", "aarch64-darwin",
                      "aarch64-linux")} <= names


@pytest.mark.parametrize("fmi", [2, 3])
def test_every_native_fmu_passes_fmpy_validate(fmi, tmp_path):
    from fmpy.validation import validate_fmu

    paths = [build_heart(tmp_path / "heart.fmu", fmi=fmi),
             build_windkessel(tmp_path / "wk.fmu", fmi=fmi),
             build_venous_return(tmp_path / "vr.fmu", fmi=fmi),
             build_fmu(REPO / "scenarios" / "fmu_circle_of_willis.toml", tmp_path / "cow.fmu", fmi=fmi)]
    for path in paths:
        assert validate_fmu(str(path)) == [], path


def test_the_model_description_declares_ranges_units_dependencies_and_documentation(tmp_path):
    path = build_fmu(REPO / "scenarios" / "fmu_aortic_bifurcation.toml", tmp_path / "t.fmu")
    md = read_model_description(str(path))
    v = {x.name: x for x in md.modelVariables}
    assert float(v["cfl"].max) == 0.9 and float(v["cfl"].min) == 0.0
    assert int(v["threads"].min) == 1 and int(v["threads"].max) == 256
    assert float(v["outlet_1.R"].min) == 0.0
    assert v["inlet.P"].nominal is not None and v["inlet.P"].unit == "Pa"
    assert md.coSimulation.needsExecutionTool is False
    # no output follows an input within a step: every Outputs entry has no dependency
    assert md.outputs and all(u.dependencies == [] for u in md.outputs)
    with zipfile.ZipFile(path) as z:
        html = z.read("documentation/index.html").decode()
        assert z.read("model.png")[:8] == b"\x89PNG\r\n\x1a\n"
    assert "<code>cfl</code>" in html and "(0, 0.9]" in html
    heart = read_model_description(str(build_heart(tmp_path / "h.fmu")))
    deps = {u.variable.name: [d.name for d in u.dependencies] for u in heart.outputs}
    assert deps["aorta.open"] == ["aorta.P"] and deps["P_lv"] == []


def test_two_builds_give_the_same_bytes_and_other_content_another_guid(tmp_path):
    scenario = REPO / "scenarios" / "fmu_aortic_bifurcation.toml"
    a = build_fmu(scenario, tmp_path / "a" / "t.fmu").read_bytes()
    b = build_fmu(scenario, tmp_path / "b" / "t.fmu").read_bytes()
    assert a == b
    h1 = read_model_description(str(build_heart(tmp_path / "h1.fmu"))).guid
    h2 = read_model_description(str(build_heart(tmp_path / "h2.fmu", E_max=3.0e8))).guid
    assert h1 != h2 and re.fullmatch(r"\{[0-9a-f]{8}(-[0-9a-f]{4}){3}-[0-9a-f]{12}\}", h1)


def test_a_value_out_of_range_is_refused_by_name_and_changes_nothing(tmp_path):
    fmu = FmuInstance(build_fmu(REPO / "scenarios" / "fmu_aortic_bifurcation.toml",
                                tmp_path / "t.fmu"), "tree")
    try:
        fmu.fmu.setupExperiment(startTime=0.0)
        fmu.fmu.enterInitializationMode()
        with pytest.raises(Exception):
            fmu.set(**{"outlet_1.R": -1.0})
        assert any("outside its range" in m[2] and "outlet_1.R" in m[2] for m in fmu.errors())
        fmu.fmu.exitInitializationMode()
        assert fmu.step(0.0, 1e-3) == "ok"  # the refused call did not poison the instance
    finally:
        fmu.free()


def _extract_fmu(path, folder):
    with zipfile.ZipFile(path) as z:
        z.extractall(folder)
    md = read_model_description(str(path))
    return md, {v.name: v.valueReference for v in md.modelVariables}


def _compile_host(out, cc="gcc", extra=()):
    proc = subprocess.run([cc, "-std=c11", "-O1", "-Wall", "-Wextra", "-Werror", f"-I{HEADERS}",
                           "-o", str(out), str(HOST_SOURCE), *extra], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return out


def test_a_c_host_finds_every_forbidden_call_refused(tmp_path):
    """Every call FMI 2.0 forbids in a state returns fmi2Error with a logged reason; refused
    calls change nothing; states left allocated are freed with their instance."""
    path = build_fmu(REPO / "scenarios" / "fmu_aortic_bifurcation.toml", tmp_path / "t.fmu")
    md, vr = _extract_fmu(path, tmp_path / "x")
    host = _compile_host(tmp_path / "host", extra=["-ldl"])
    lib = tmp_path / "x" / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    uri = (tmp_path / "x" / "resources").as_uri()
    args = [str(host), "conformance", str(lib), uri, md.guid, str(vr["inlet.P"]), str(vr["blood.rho"])]
    out = subprocess.run(args, capture_output=True, text=True, env={})
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.count("\nok ") >= 35 and "FAIL" not in out.stdout


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_the_c_host_under_valgrind_finds_no_error_and_no_leak(tmp_path):
    path = build_fmu(REPO / "scenarios" / "fmu_aortic_bifurcation.toml", tmp_path / "t.fmu")
    md, vr = _extract_fmu(path, tmp_path / "x")
    host = _compile_host(tmp_path / "host", extra=["-ldl"])
    lib = tmp_path / "x" / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    uri = (tmp_path / "x" / "resources").as_uri()
    for mode in (["conformance", str(lib), uri, md.guid, str(vr["inlet.P"]), str(vr["blood.rho"])],
                 ["run", str(lib), uri, md.guid, "20", "0.001", str(vr["inlet.P_src"]), "12000",
                  str(vr["inlet.P"])]):
        out = subprocess.run(["valgrind", "-q", "--error-exitcode=97", "--leak-check=full",
                              "--errors-for-leak-kinds=definite,indirect", str(host), *mode],
                             capture_output=True, text=True)
        assert out.returncode == 0, out.stderr[-3000:]


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("wine") is None or shutil.which("x86_64-w64-mingw32-gcc") is None,
                    reason="wine64 and gcc-mingw-w64-x86-64 (Debian's packages) run the win64 binary")
def test_the_win64_binary_under_wine_gives_the_linux64_results(tmp_path):
    """A mingw-built C host loads the FMU's win64 DLL under wine: instantiate, 40 steps with a
    state serialised, rolled back and restored half-way, free; every output equals the
    linux64 binary's to 1e-12 (measured: to the bit)."""
    path = build_fmu(REPO / "scenarios" / "fmu_aortic_bifurcation.toml", tmp_path / "t.fmu")
    md, vr = _extract_fmu(path, tmp_path / "x")
    ident = md.coSimulation.modelIdentifier
    outs = [str(vr[n]) for n in ("inlet.P", "inlet.Q", "outlet_1.P", "outlet_1.Q", "V_vessels")]
    common = ["40", "0.001", str(vr["inlet.P_src"]), "12000", *outs]
    linux = subprocess.run([str(_compile_host(tmp_path / "host", extra=["-ldl"])), "run",
                            str(tmp_path / "x" / "binaries" / "linux64" / f"{ident}.so"),
                            (tmp_path / "x" / "resources").as_uri(), md.guid, *common],
                           capture_output=True, text=True)
    assert linux.returncode == 0, linux.stderr
    exe = _compile_host(tmp_path / "host.exe", cc="x86_64-w64-mingw32-gcc")
    dll = tmp_path / "x" / "binaries" / "win64" / f"{ident}.dll"
    win_uri = "file:///Z:" + str(tmp_path / "x" / "resources")
    wine = subprocess.run(["wine", str(exe), "run", "Z:" + str(dll).replace("/", "\\"), win_uri,
                           md.guid, *common], capture_output=True, text=True, timeout=300,
                          env={"WINEDEBUG": "-all", "HOME": str(Path.home()),
                               "PATH": "/usr/bin:/bin"})
    assert wine.returncode == 0, wine.stderr[-2000:]
    a = np.array([[float(x) for x in line.split()] for line in linux.stdout.splitlines()])
    b = np.array([[float(x) for x in line.split()] for line in wine.stdout.splitlines()])
    assert a.shape == b.shape == (40, 5)
    assert np.max(np.abs(a - b) / np.maximum(np.abs(a), 1e-300)) <= 1e-12


def _declared_functions(header):
    return set(re.findall(r"FMI\d_Export\s+\w+TYPE\s+(fmi\d\w+);", (HEADERS / header).read_text()))


def _macho_exports(data: bytes) -> set:
    sys.path.insert(0, str(REPO / "tests"))
    from test_core_platforms import _macho_exports as read
    return read(data)


def _exports(path: Path) -> set:
    if path.suffix == ".dylib":
        return _macho_exports(path.read_bytes())
    if path.suffix == ".dll":
        out = subprocess.run(["objdump", "-p", str(path)], capture_output=True, text=True).stdout
        return set(re.findall(r"\]\s+(fmi\w+)", out))
    out = subprocess.run(["readelf", "--dyn-syms", "-W", str(path)], capture_output=True, text=True).stdout
    return {line.split()[-1] for line in out.splitlines() if " FUNC " in line and " GLOBAL " in line
            and " UND " not in line}


@pytest.mark.parametrize("platform", sorted(PLATFORMS))
def test_every_platform_binary_exports_every_fmi_function_and_nothing_else(platform):
    path = BINARY_DIR / platform / f"hemo_fmu{PLATFORMS[platform][1]}"
    assert path.is_file(), f"{path}: run native/build_binaries.py"
    declared = _declared_functions("fmi2Functions.h") | _declared_functions("fmi3Functions.h")
    assert len(declared) > 100
    exported = {name for name in _exports(path) if name.startswith(("fmi2", "fmi3", "hemo_"))}
    assert exported == declared, sorted(exported ^ declared)


def test_blood_stiffness_walls_and_throats_changed_in_the_fmu_are_tree_units(tmp_path):
    """The parameters that change the layout's numbers: blood.rho, blood.mu and a vessel's
    beta_scale before the run (TreeUnit rebuilds its network), a vessel's Gamma mid-run; the
    native FMU refills its rows with the core's fill and stays TreeUnit's to the bit."""
    scenario = write_scenario(tmp_path)
    fixed = {"blood.rho": 1100.0, "blood.mu": 3.5e-3, "aorta.beta_scale": 1.3}
    fmu = FmuInstance(build_fmu(scenario, tmp_path / "t.fmu"), "tree").initialize(**fixed)
    unit = TreeUnit(load_scenario(scenario), fixed=fixed)
    plain = TreeUnit(load_scenario(scenario))  # the same run with the built values
    outputs = [v for v in unit.variables if v.kind == "output"]
    t, h = 0.0, 1.0e-3
    try:
        for k in range(80):
            p = _inlet_pressure(t)
            fmu.set(**{"root.P_src": p})
            unit.set("root.P_src", p)
            if k == 40:
                fmu.set(**{"aorta.Gamma": 2.0e3})
                unit.set("aorta.Gamma", 2.0e3)
            plain.set("root.P_src", p)
            assert fmu.step(t, h) == "ok", fmu.messages
            unit.step(t, h)
            plain.step(t, h)
            t += h
            assert fmu.get_list([v.fmi_name for v in outputs]) == [unit.values[v.name] for v in outputs]
        # the parameters acted: a stiffer, denser run is another run
        assert abs(unit.values["mid.P"] - plain.values["mid.P"]) > 10.0
        # the viscous wall: the pressure holds its viscous part, P_elastic is P(A) alone;
        # on the elastic wall of the plain run they are one number
        assert abs(fmu.get("mid.P") - fmu.get("mid.P_elastic")) > 1e-3
        assert plain.values["mid.P"] == plain.values["mid.P_elastic"]
        assert plain.values["root.P"] == plain.values["root.P_elastic"]
    finally:
        fmu.free()


@pytest.mark.parametrize("fmi", [2, 3])
def test_fmutool_finds_every_native_fmu_compliant(fmi, tmp_path):
    """fmu-manipulation-toolbox's checker (the XSD and its semantic checks) on each kind."""
    tool = shutil.which("fmutool") or str(Path(sys.executable).parent / "fmutool")
    if not Path(tool).is_file():
        pytest.skip("fmutool (fmu-manipulation-toolbox, the test extra) is not installed")
    paths = [build_heart(tmp_path / "heart.fmu", fmi=fmi),
             build_venous_return(tmp_path / "vr.fmu", fmi=fmi),
             build_fmu(REPO / "scenarios" / "fmu_aortic_bifurcation.toml", tmp_path / "t.fmu", fmi=fmi)]
    for path in paths:
        out = subprocess.run([tool, "-input", str(path), "-check"], capture_output=True, text=True)
        text = out.stdout + out.stderr
        assert f"seems to be compliant with FMI-{fmi}.0" in text, text
        assert f"No semantic error against the FMI-{fmi} standard" in text, text


def test_a_tampered_unit_file_is_refused_at_instantiate(tmp_path):
    """A damaged unit file fails its checksum; a crafted one (valid checksum, an index outside
    the network) fails the layout's checks: fmi2Instantiate returns NULL with the reason."""
    from hemo_fmu.fmu import unit_file

    path = build_fmu(REPO / "scenarios" / "fmu_aortic_bifurcation.toml", tmp_path / "t.fmu")

    def tampered(change, name):
        out = tmp_path / name
        with zipfile.ZipFile(path) as old, zipfile.ZipFile(out, "w") as new:
            for info in old.infolist():
                data = old.read(info)
                if info.filename == "resources/unit.bin":
                    data = change(data)
                new.writestr(info, data)
        return out

    def flip(data):
        return data[:200] + bytes([data[200] ^ 1]) + data[201:]

    def crafted(data):
        sections = unit_file.decode(data)
        sections["node_end"] = sections["node_end"] + 1000
        return unit_file.encode(sections)

    for change, words in ((flip, "checksum"), (crafted, "an index outside its array")):
        with pytest.raises(RuntimeError) as info:
            FmuInstance(tampered(change, f"{change.__name__}.fmu"), "tampered")
        assert "fmi2Instantiate failed" in str(info.value) and words in str(info.value)
        assert "Fix: rebuild the FMU" in str(info.value)


def test_instances_stepping_in_parallel_threads_give_the_serial_results(tmp_path):
    """No global state in the binary: two instances of one FMU and one of another, stepped
    at once from three threads (ctypes releases the GIL in the calls), end where each ends
    alone."""
    import threading

    tree_path = build_fmu(REPO / "scenarios" / "fmu_aortic_bifurcation.toml", tmp_path / "t.fmu")
    heart_path = build_heart(tmp_path / "h.fmu")

    def run(fmu, inputs, names, out, key):
        t = 0.0
        for _ in range(150):
            fmu.set(**inputs)
            assert fmu.step(t, 1e-3) == "ok"
            t += 1e-3
        out[key] = fmu.get_list(names)

    cases = [("a", tree_path, {"inlet.P_src": 1.2e4}, ["inlet.P", "inlet.Q", "V_vessels"]),
             ("b", tree_path, {"inlet.P_src": 0.9e4}, ["inlet.P", "inlet.Q", "V_vessels"]),
             ("c", heart_path, {"aorta.Q": 1e-4}, ["P_lv", "V_lv"])]
    serial, parallel = {}, {}
    for key, path, inputs, names in cases:
        fmu = FmuInstance(path, f"serial-{key}").initialize()
        run(fmu, inputs, names, serial, key)
        fmu.free()
    fmus_ = {key: FmuInstance(path, f"parallel-{key}").initialize() for key, path, _, _ in cases}
    threads = [threading.Thread(target=run, args=(fmus_[key], inputs, names, parallel, key))
               for key, _, inputs, names in cases]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for fmu in fmus_.values():
        fmu.free()
    assert parallel == serial and serial["a"] != serial["b"]


def test_the_fmus_own_sources_build_a_binary_that_gives_its_results(tmp_path):
    """A user on a platform we do not ship builds the FMU from its sources/ with the command
    documentation/index.html gives: the library gives the shipped binary's outputs."""
    path = build_fmu(REPO / "scenarios" / "fmu_aortic_bifurcation.toml", tmp_path / "t.fmu")
    md, vr = _extract_fmu(path, tmp_path / "x")
    sources = tmp_path / "x" / "sources"
    built = tmp_path / "from_sources.so"
    cc = subprocess.run(["cc", "-std=c11", "-O2", "-shared", "-fPIC", "-fvisibility=hidden",
                         "fmi/hemo_fmu.c", "-o", str(built), "-lm", "-lpthread"], cwd=sources,
                        capture_output=True, text=True)
    assert cc.returncode == 0, cc.stderr
    host = _compile_host(tmp_path / "host", extra=["-ldl"])
    uri = (tmp_path / "x" / "resources").as_uri()
    args = [uri, md.guid, "30", "0.001", str(vr["inlet.P_src"]), "12000", str(vr["inlet.P"]),
            str(vr["V_vessels"])]
    shipped = tmp_path / "x" / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    a = subprocess.run([str(host), "run", str(shipped), *args], capture_output=True, text=True)
    b = subprocess.run([str(host), "run", str(built), *args], capture_output=True, text=True)
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    assert a.stdout == b.stdout and len(a.stdout.splitlines()) == 30


@pytest.mark.parametrize("unit", ["heart", "windkessel", "venous_return"])
def test_fmus_readme_lists_the_lumped_fmus_variables(unit, tmp_path):
    """fmus/README.md's table of each lumped FMU names every variable of the table the
    model description and documentation/index.html are written from (native_vars)."""
    from hemo_fmu.fmu.native_lumped import heart_unit, venous_return_unit, windkessel_unit
    from hemo_fmu.lumped import HeartParameters, WindkesselParameters
    from hemo_fmu.lumped.venous_return import VenousReturnParameters

    made = {"heart": lambda: heart_unit(HeartParameters(), "HemoHeart"),
            "windkessel": lambda: windkessel_unit(WindkesselParameters(), "HemoWindkessel"),
            "venous_return": lambda: venous_return_unit(VenousReturnParameters(), "X", 2)}[unit]()
    readme = (REPO / "fmus" / "README.md").read_text()
    section = readme[readme.index(f"## {unit}.fmu"):]
    section = section[:section.index("\n## ", 3)]
    listed = set(re.findall(r"`([A-Za-z_][\w.]*)`", section))
    for v in made.variables:
        name = re.sub(r"_\d+$", "_1", v.name)  # the inlets: Q_in_1 ... Q_in_n
        assert name in listed or v.name in listed, f"{unit}: {v.name} is not in fmus/README.md"


@pytest.mark.parametrize("which", ["heart", "windkessel", "venous_return", "aorta_test"])
def test_native_and_python_fmus_have_the_same_variables(native_fmus, python_fmus, which):
    """hemo-fmu build and build --python: the same names, causalities, variabilities, types,
    units and start values (the native ones add ranges and nominal values; pythonfmu writes
    a start value with 15 significant digits, the native writer exactly: 346638207.279 and
    346638207.27900004 for the heart's E_max)."""
    def table(path):
        md = read_model_description(str(path))
        return {v.name: (v.causality, v.variability, v.type, v.unit,
                         None if v.start is None else str(v.start))
                for v in md.modelVariables}

    native, python = table(native_fmus[which]), table(python_fmus[which])
    assert set(native) == set(python)
    for name in native:
        n, p = native[name], python[name]
        assert n[:4] == p[:4], name
        if n[0] in ("parameter", "input"):
            if n[2] == "Real":
                assert float(n[4]) == pytest.approx(float(p[4]), rel=1e-14, abs=0.0), name
            else:
                assert n[4] == p[4], name


def test_fmi3_terminals_and_build_description_are_schema_valid(tmp_path):
    """terminalsAndIcons.xml and sources/buildDescription.xml against the FMI 3.0 XSDs that
    fmpy ships (fmpy validate checks the model description only)."""
    import fmpy
    from lxml import etree

    schemas = Path(fmpy.__file__).parent / "schema" / "fmi3"
    path = build_fmu(REPO / "scenarios" / "fmu_aortic_bifurcation.toml", tmp_path / "t.fmu", fmi=3)
    with zipfile.ZipFile(path) as z:
        for member, xsd in (("terminalsAndIcons/terminalsAndIcons.xml", "fmi3TerminalsAndIcons.xsd"),
                            ("sources/buildDescription.xml", "fmi3BuildDescription.xsd")):
            schema = etree.XMLSchema(etree.parse(str(schemas / xsd)))
            doc = etree.fromstring(z.read(member))
            assert schema.validate(doc), (member, schema.error_log)
        terminals = etree.fromstring(z.read("terminalsAndIcons/terminalsAndIcons.xml"))
    names = {t.get("name"): {m.get("variableName") for m in t} for t in terminals.iter("Terminal")}
    assert names["inlet"] == {"inlet.P_src", "inlet.R", "inlet.open", "inlet.Q", "inlet.P",
                              "inlet.P_elastic"}


def test_doctor_says_a_native_fmu_needs_no_python_and_names_a_broken_binary(tmp_path):
    from hemo_fmu.fmu.doctor import diagnose

    good = build_heart(tmp_path / "heart.fmu")
    ok, line = diagnose(good, python="/no/such/python")  # no Python is asked
    assert ok and "needs no Python" in line and "linux64" in line
    bad = tmp_path / "bad.fmu"
    with zipfile.ZipFile(good) as old, zipfile.ZipFile(bad, "w") as new:
        for info in old.infolist():
            data = old.read(info)
            new.writestr(info, data[:1000] if info.filename.startswith("binaries/linux64/") else data)
    ok, line = diagnose(bad)
    assert not ok and "truncated" in line and "Fix:" in line


def test_fmi3_refuses_what_its_state_machine_forbids(tmp_path):
    """The FMI 3.0 layer over the same instance layer: forbidden calls are fmi3Error (fmpy
    raises) and change nothing; a wrong instantiation token is refused."""
    from fmpy.fmi3 import FMU3Slave

    path = build_fmu(REPO / "scenarios" / "fmu_aortic_bifurcation.toml", tmp_path / "t3.fmu", fmi=3)
    md = read_model_description(str(path))
    v = {x.name: x.valueReference for x in md.modelVariables}
    unzipped = extract(str(path))

    def instance(token):
        s = FMU3Slave(guid=token, unzipDirectory=unzipped,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="i")
        s.instantiate()
        return s

    with pytest.raises(Exception):
        instance("{00000000-0000-0000-0000-000000000000}")
    s = instance(md.guid)
    try:
        with pytest.raises(Exception):
            s.doStep(0.0, 1e-3)  # before initialisation
        with pytest.raises(Exception):
            s.getFloat64([v["inlet.P"]])  # instantiated: no getter
        s.enterInitializationMode(startTime=0.0)
        s.exitInitializationMode()
        with pytest.raises(Exception):
            s.setFloat64([v["inlet.P"]], [1.0])  # an output
        with pytest.raises(Exception):
            s.setFloat64([v["blood.rho"]], [1100.0])  # fixed, after initialisation
        with pytest.raises(Exception):
            s.getFloat64([v["aorta.A_cells"]], nValues=3)  # the array has 86 values
        s.doStep(0.0, 1e-3)  # the refusals left it able to step
        assert s.getFloat64([v["time"]])[0] == pytest.approx(1e-3)
        s.terminate()
        with pytest.raises(Exception):
            s.doStep(1e-3, 1e-3)  # after terminate
    finally:
        s.freeInstance()


_ONE_COMPONENT_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0" name="one">
  <ssd:System name="one">
    <ssd:Elements>
      <ssd:Component name="heart" type="application/x-fmu-sharedlibrary" source="resources/heart.fmu">
        <ssd:Connectors><ssd:Connector name="P_lv" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
  </ssd:System>
</ssd:SystemStructureDescription>
"""


@pytest.mark.slow
def test_ecos_runs_the_fmi3_heart_as_fmpy_runs_the_fmi2_one(tmp_path):
    """Ecos (ecospy) is the other FMI 3.0 host that installs here (libcosimpy 0.0.6 loads no
    FMI 3.0 FMU: measured): the FMI 3.0 heart in it equals the FMI 2.0 heart in fmpy."""
    import ctypes
    import importlib.util

    if importlib.util.find_spec("ecospy") is None:
        pytest.skip("ecospy (the test extra) is not installed")
    tbb = Path(sys.prefix) / "lib" / "libtbb.so.12"  # pip's tbb, which ecospy's library links
    if tbb.is_file():
        ctypes.CDLL(str(tbb), mode=ctypes.RTLD_GLOBAL)
    from ecospy import EcosSimulation

    archive = tmp_path / "one.ssp"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("SystemStructure.ssd", _ONE_COMPONENT_SSD)
        z.write(build_heart(tmp_path / "heart3.fmu", fmi=3), "resources/heart.fmu")
    sim = EcosSimulation(ssp_path=str(archive), step_size=1e-3)
    sim.init()
    theirs = []
    try:
        for _ in range(150):
            sim.step()
            theirs.append(sim.get_real("heart::P_lv"))
    finally:
        sim.terminate()
    fmu = FmuInstance(build_heart(tmp_path / "heart2.fmu"), "heart").initialize()
    ours, t = [], 0.0
    try:
        for _ in range(150):
            fmu.step(t, 1e-3)
            t += 1e-3
            ours.append(fmu.get("P_lv"))
    finally:
        fmu.free()
    assert theirs == ours and max(ours) > 1.0e4
