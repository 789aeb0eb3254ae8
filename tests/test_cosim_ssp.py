"""SSP 1.0 files and validation: round trips, and every bad system is a named error before anything runs.

The systems here use the tiny test FMU of tests/support/linear_fmu.py (dx/dt = a x + b k u),
built once from scratch with pythonfmu.
"""
from __future__ import annotations

import dataclasses
import zipfile

import pytest

from hemo_fmu.cosim import (CapabilityError, Connection, Connector, ConnectorKindError,
                            DuplicateConnectionError, MasterSettingsError, MissingFMUError,
                            MissingParameterSetError, Parameter, ParameterBinding, SSDSyntaxError,
                            SSPError, TypeMismatchError, UnconnectedInputError,
                            UnknownComponentError, UnknownConnectorError, UnknownParameterError,
                            load_system, read_ssd, run_cosim, write_ssd, write_ssv)
from support.linear_fmu import build_linear_fmu, oscillator_system, strip_start


@pytest.fixture(scope="session")
def linear_fmu(tmp_path_factory):
    return build_linear_fmu(tmp_path_factory.mktemp("cosim_fmus") / "linear.fmu")


def _write(system, folder, name="system.ssd"):
    return write_ssd(system, folder / name)


def test_round_trip_keeps_everything(linear_fmu, tmp_path):
    s = oscillator_system(linear_fmu, step=2.5e-3, stop_time=0.5, algorithm="gauss-seidel",
                          order=["y", "x"], extrapolation="linear", iterate=True, tolerance=1e-9,
                          absolute_tolerance=1e-12, max_iterations=7, hold="end", output_interval=5e-3,
                          period=0.25, record=["x.steps", "y.positive"], start_inputs="zero")
    s.connections[0].extrapolate = False
    s.components[0].bindings.append(ParameterBinding([Parameter("k", "Integer", 3),
                                                      Parameter("enable", "Boolean", True)],
                                                     prefix="", name="second"))
    back = read_ssd(_write(s, tmp_path))
    assert back.name == s.name and back.start_time == s.start_time and back.stop_time == s.stop_time
    assert back.master == s.master
    assert [dataclasses.astuple(c) for c in back.connections] == [dataclasses.astuple(c) for c in s.connections]
    for a, b in zip(back.components, s.components):
        assert (a.name, a.source) == (b.name, b.source)
        assert a.connectors == b.connectors
        assert a.parameter_values() == b.parameter_values()
    text = (tmp_path / "system.ssd").read_text()
    # libcosim's parser matches these prefixed names literally
    for tag in ("<ssd:SystemStructureDescription", "<ssd:Component", "<ssc:Real", "<ssv:ParameterSet",
                "<osp:FixedStepAlgorithm baseStepSize=\"0.0025\"", "<hemo:Master"):
        assert tag in text, tag


def test_parameter_set_file_is_applied(linear_fmu, tmp_path):
    """An .ssv bound by source sets the start of x: x(t) = x0 + b t with u = 1 held."""
    s = oscillator_system(linear_fmu, step=0.01, stop_time=0.1)
    s.connections = []
    write_ssv(tmp_path / "x.ssv", "x-values", [Parameter("x0", "Real", 5.0), Parameter("b", "Real", 2.0),
                                                Parameter("u", "Real", 1.0)])
    s.components[0].bindings = [ParameterBinding(source="x.ssv")]
    s.components[0].connectors = [c for c in s.components[0].connectors if c.name == "x"]
    s.components[1].connectors = [c for c in s.components[1].connectors if c.name == "x"]
    s.master.record = ["x.x", "y.x"]
    r = run_cosim(_write(s, tmp_path), None, progress=False)
    assert r["x.x"][0] == 5.0
    assert abs(r["x.x"][-1] - (5.0 + 2.0 * 0.1)) < 1e-12


# --------------------------------------------------------------------------- named errors
def _case(name, linear_fmu, tmp_path):
    """A bad variant of the oscillator system and the error it must raise."""
    s = oscillator_system(linear_fmu, step=0.01, stop_time=0.1)
    if name == "missing_fmu":
        s.components[1].source = str(tmp_path / "nowhere.fmu")
        return s, MissingFMUError, "nowhere.fmu"
    if name == "not_an_fmu":
        (tmp_path / "junk.fmu").write_text("not a zip")
        s.components[1].source = str(tmp_path / "junk.fmu")
        return s, MissingFMUError, "not an FMU"
    if name == "unknown_connector_in_connection":
        s.connections.append(Connection("x", "xx", "y", "u"))
        return s, UnknownConnectorError, "'xx'"
    if name == "connector_not_in_fmu":
        s.components[0].connectors.append(Connector("velocity", "output", "Real"))
        return s, UnknownConnectorError, "'velocity'"
    if name == "unknown_component":
        s.connections.append(Connection("z", "x", "y", "k"))
        return s, UnknownComponentError, "'z'"
    if name == "type_mismatch_connection":
        s.connections.append(Connection("x", "positive", "y", "k"))  # Boolean -> Integer
        return s, TypeMismatchError, "Boolean"
    if name == "type_mismatch_declaration":
        s.components[0].connectors[0] = Connector("u", "input", "Integer")
        return s, TypeMismatchError, "declared Integer"
    if name == "unit_mismatch":
        s.components[0].connectors[3] = Connector("x", "output", "Real", "Pa")
        s.components[1].connectors[0] = Connector("u", "input", "Real", "m3/s")
        return s, TypeMismatchError, "unit"
    if name == "type_mismatch_parameter":
        s.components[0].bindings[0].parameters.append(Parameter("k", "Real", 2.0))
        return s, TypeMismatchError, "Integer"
    if name == "input_to_input":
        s.connections.append(Connection("x", "u", "y", "u"))
        return s, ConnectorKindError, "kind 'input'"
    if name == "input_fed_twice":
        s.connections.append(Connection("y", "x", "y", "u"))
        return s, DuplicateConnectionError, "already fed"
    if name == "unknown_parameter":
        s.components[0].bindings[0].parameters.append(Parameter("omega", "Real", 1.0))
        return s, UnknownParameterError, "'omega'"
    if name == "output_as_parameter":
        s.components[0].bindings[0].parameters.append(Parameter("x", "Real", 1.0))
        return s, UnknownParameterError, "cannot be set"
    if name == "unconnected_input_without_start":
        stripped = strip_start(linear_fmu, "u", tmp_path / "nostart.fmu")
        s.components[1].source = str(stripped)
        s.connections = [c for c in s.connections if c.end_element != "y"]
        return s, UnconnectedInputError, "'u'"
    if name == "order_unknown_component":
        s.master.order = ["x", "y", "q"]
        return s, UnknownComponentError, "'q'"
    if name == "order_incomplete":
        s.master.order = ["x"]
        return s, MasterSettingsError, "not in the order"
    if name == "output_interval_not_multiple":
        s.master.output_interval = 0.015
        return s, MasterSettingsError, "not a multiple"
    if name == "stop_not_multiple_of_step":
        s.stop_time = 0.105
        return s, MasterSettingsError, "whole number of steps"
    if name == "record_unknown_variable":
        s.master.record = ["x.speed"]
        return s, UnknownConnectorError, "'speed'"
    if name == "iterate_without_state":
        nostate = tmp_path / "nostate.fmu"
        with zipfile.ZipFile(linear_fmu) as zin, zipfile.ZipFile(nostate, "w") as zout:
            for item in zin.infolist():
                data = zin.read(item.filename)
                if item.filename == "modelDescription.xml":
                    data = data.replace(b'canGetAndSetFMUstate="true"', b'canGetAndSetFMUstate="false"')
                zout.writestr(item, data)
        s.components[1].source = str(nostate)
        s.master.iterate = True
        return s, CapabilityError, "canGetAndSetFMUstate"
    raise KeyError(name)


CASES = ["missing_fmu", "not_an_fmu", "unknown_connector_in_connection", "connector_not_in_fmu",
         "unknown_component", "type_mismatch_connection", "type_mismatch_declaration", "unit_mismatch",
         "type_mismatch_parameter", "input_to_input", "input_fed_twice", "unknown_parameter",
         "output_as_parameter", "unconnected_input_without_start", "order_unknown_component",
         "order_incomplete", "output_interval_not_multiple", "stop_not_multiple_of_step",
         "record_unknown_variable",
         "iterate_without_state"]


@pytest.mark.parametrize("case", CASES)
def test_bad_system_is_a_named_error_before_anything_runs(case, linear_fmu, tmp_path):
    system, error, text = _case(case, linear_fmu, tmp_path)
    path = _write(system, tmp_path)
    with pytest.raises(error) as info:
        load_system(path)
    assert text in str(info.value), str(info.value)
    assert "Fix:" in str(info.value)
    out = tmp_path / "out"
    with pytest.raises(error):
        run_cosim(path, out, progress=False)
    assert not out.exists(), "a system that failed validation wrote results"


def test_the_good_system_validates(linear_fmu, tmp_path):
    vs = load_system(_write(oscillator_system(linear_fmu), tmp_path))
    assert vs.order == ["x", "y"] and set(vs.inputs) == {"x.u", "y.u"}


@pytest.mark.parametrize("text,error,fragment", [
    ("<not xml", SSDSyntaxError, "well-formed"),
    ('<?xml version="1.0"?><root/>', SSDSyntaxError, "ssd:SystemStructureDescription"),
    ('<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
     'version="1.0" name="s"><ssd:System name="s"><ssd:Elements/></ssd:System>'
     '</ssd:SystemStructureDescription>', SSDSyntaxError, "no components"),
])
def test_unreadable_ssd(tmp_path, text, error, fragment):
    path = tmp_path / "bad.ssd"
    path.write_text(text)
    with pytest.raises(error) as info:
        load_system(path)
    assert fragment in str(info.value)


def test_missing_parameter_set_file(linear_fmu, tmp_path):
    s = oscillator_system(linear_fmu)
    s.components[0].bindings = [ParameterBinding(source="absent.ssv")]
    with pytest.raises(MissingParameterSetError, match="absent.ssv"):
        load_system(_write(s, tmp_path))


def test_bad_master_settings(linear_fmu, tmp_path):
    path = _write(oscillator_system(linear_fmu), tmp_path)
    text = path.read_text()
    for old, new, fragment in (('algorithm="gauss-seidel"', 'algorithm="newton"', "algorithm"),
                               ('stepSize="0.01"', 'stepSize="-1"', "stepSize"),
                               ('hold="mean"', 'hold="start"', "hold"),
                               ('hold="mean"', 'hold="mean" startInputs="none"', "startInputs")):
        assert old in text
        path.write_text(text.replace(old, new))
        with pytest.raises(MasterSettingsError, match=fragment):
            load_system(path)
    assert issubclass(MasterSettingsError, SSPError)
