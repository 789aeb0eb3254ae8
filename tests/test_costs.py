"""Every cost is bounded before it is paid (issue 26, items 3 and 6).

Each case is refused before any work with one line on stderr in the house form
``hemo-fmu: error: <where>: <what>. Fix: <how>``, exit code 2 and nothing written; a
study sample over budget fails by itself (status "invalid", the estimate in its message)
and the study goes on; an FMU step over budget is fmi2Error with the reason logged; a
tampered model.json inside an FMU is refused at fmi2Instantiate.  No assertion depends on
wall-clock time: the subprocess timeouts are hang guards only.
"""
from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import threading
import zipfile
from pathlib import Path

import pytest

from support.fmus import WK, fmus  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
HANG_GUARD_S = 120  # a hang fails the test instead of blocking the suite; never a measure


def hemo(args, cwd, env=None):
    """``hemo-fmu ARGS`` in ``cwd``: (exit code, stdout, stderr)."""
    proc = subprocess.run([sys.executable, "-m", "hemo_fmu", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=HANG_GUARD_S,
                          env={**os.environ, **(env or {})})
    return proc.returncode, proc.stdout, proc.stderr


def assert_refused(result, *words, cwd=None, before=None):
    """Exit 2, one stderr line in the house form holding ``words``; with ``cwd`` and
    ``before`` (its listing before the command) nothing was written there."""
    code, _, err = result
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1, err
    line = lines[0]
    assert line.startswith("hemo-fmu: error: ") and ". Fix: " in line, line
    for w in words:
        assert w in line, line
    if cwd is not None:
        assert sorted(os.listdir(cwd)) == before, "the refused command wrote something"
    return line


def listing(folder):
    return sorted(os.listdir(folder))


# ---------------------------------------------------------------------- input files
@pytest.fixture
def cca_here(tmp_path):
    """cca.toml and its inflow table copied into tmp_path (a base for studies)."""
    shutil.copy(SCENARIOS / "cca.toml", tmp_path)
    shutil.copytree(SCENARIOS / "data", tmp_path / "data")
    return tmp_path


@pytest.mark.parametrize("command", [["run", "{f}", "--out", "o"], ["build", "{f}", "-o", "o.fmu"],
                                     ["study", "{f}", "--out", "o"]])
def test_a_fifo_named_like_an_input_is_refused_unread(tmp_path, command):
    fifo = tmp_path / "x.toml"
    os.mkfifo(fifo)
    before = listing(tmp_path)
    result = hemo([a.format(f=fifo.name) for a in command], tmp_path)
    assert_refused(result, "x.toml", "FIFO", cwd=tmp_path, before=before)


def test_a_fifo_named_like_a_system_is_refused_unread(tmp_path):
    os.mkfifo(tmp_path / "x.ssd")
    before = listing(tmp_path)
    assert_refused(hemo(["cosim", "x.ssd", "--out", "o"], tmp_path), "x.ssd", "FIFO",
                   cwd=tmp_path, before=before)


def test_a_device_is_refused_unread(tmp_path):
    before = listing(tmp_path)
    assert_refused(hemo(["run", "/dev/zero", "--out", "o"], tmp_path), "/dev/zero",
                   "character device", cwd=tmp_path, before=before)


@pytest.mark.parametrize("name", ["big.toml", "big.yaml", "big.ssd"])
def test_a_multi_gigabyte_sparse_file_is_refused_by_its_size(tmp_path, name):
    with open(tmp_path / name, "wb") as fh:
        fh.truncate(3 * 2**30)  # sparse: no disk used, but reading it would fill the memory
    before = listing(tmp_path)
    command = ["cosim", name, "--out", "o"] if name.endswith(".ssd") else ["run", name, "--out", "o"]
    assert_refused(hemo(command, tmp_path), name, "3 GiB", "16 MiB", cwd=tmp_path, before=before)


def test_a_fifo_as_a_waveform_table_is_refused_unread(cca_here):
    table = cca_here / "data" / "boileau2015_cca" / "cca_inlet.dat"
    table.unlink()
    os.mkfifo(table)
    before = listing(cca_here)
    assert_refused(hemo(["run", "cca.toml", "--out", "o"], cca_here), "waveform", "FIFO",
                   cwd=cca_here, before=before)


# ---------------------------------------------------------------------- study costs
def write_study(folder, *, design="grid", head="", run="", values="values = [1.0]", name="s.toml"):
    text = (f'[study]\nbase = "cca.toml"\ndesign = "{design}"\n{head}\n'
            f'{"[run]" if run else ""}\n{run}\n'
            f'[[parameters]]\nname = "stiffness"\ntype = "E"\nvessels = ["cca"]\n{values}\n')
    (folder / name).write_text(text)
    return name


@pytest.mark.parametrize("run, field, words", [
    ("cell_size = 1e-10", "run.cell_size", ["cells", "above the limit"]),
    ("max_cycles = 1000000000", "run.max_cycles", ["cell-steps", "days of CPU"]),
])
def test_study_run_overrides_are_costed_before_anything_runs(cca_here, run, field, words):
    study = write_study(cca_here, run=run)
    before = listing(cca_here)
    assert_refused(hemo(["study", study, "--out", "o", "--workers", "0"], cca_here),
                   f"s.toml: {field}: with the study's [run] overrides", *words,
                   cwd=cca_here, before=before)


@pytest.mark.parametrize("design, head, values, field", [
    ("random", "samples = 1000000000000\nseed = 1",
     'distribution = { kind = "uniform", low = 0.9, high = 1.1 }', "study.samples"),
    ("sobol", "samples = 65536\nseed = 1",
     'distribution = { kind = "uniform", low = 0.9, high = 1.1 }', "study.samples"),
    ("grid", "", "grid = { low = 0.9, high = 1.1, n = 1000000000 }", "parameters[0].grid.n"),
])
def test_a_design_too_large_to_run_is_refused_before_it_is_built(cca_here, design, head, values,
                                                                  field):
    study = write_study(cca_here, design=design, head=head, values=values)
    before = listing(cca_here)
    assert_refused(hemo(["study", study, "--out", "o", "--workers", "0"], cca_here),
                   f"s.toml: {field}:", "more than a study can run", cwd=cca_here, before=before)


def test_a_sample_over_budget_fails_by_itself_and_the_study_goes_on(cca_here):
    from hemo_fmu.study.execute import run_study
    study = write_study(cca_here, values="values = [1.0, 1e300]")
    table = run_study(cca_here / study, cca_here / "out", workers=0, progress=False)
    ok, huge = table
    assert ok["status"] == "ok" and ok["converged"]
    assert huge["status"] == "invalid"
    assert huge["message"].startswith("not run, over budget:")
    assert "wave speed" in huge["message"] and "time step would be" in huge["message"]
    assert huge["cycles"] is None  # refused before it ran


def test_workers_above_the_cores_are_capped_with_one_line(monkeypatch, capsys):
    from hemo_fmu.study import execute
    monkeypatch.setattr(execute, "default_workers", lambda: 2)
    assert execute.usable_workers(100000) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["hemo-fmu: note: --workers 100000 is more than the 2 usable cores; starting 2 workers"]
    assert execute.usable_workers(None) == 2 and execute.usable_workers(1) == 1
    assert capsys.readouterr().err == ""


# ---------------------------------------------------------------------- FMU steps and model.json
def _free(inst):
    """fmi2FreeInstance alone: after fmi2Error FMI 2.0 allows no fmi2Terminate."""
    inst.fmu.fmi2FreeInstance(inst.fmu.component)


@pytest.mark.parametrize("name, values, words", [
    ("aorta_test", {}, ["cells x", "time steps"]),
    ("heart", {}, ["sub-steps of dt_max"]),
])
def test_an_fmu_step_over_the_limit_is_an_error_with_the_reason(fmus, name, values, words):
    from support.fmu_host import FmuInstance
    inst = FmuInstance(fmus[name], f"{name}-cost").initialize(**values)
    try:
        assert inst.step(0.0, 1.0e6) == "error"
        message = inst.errors()[-1][2]
        assert "refused: the step h = 1e+06 s would take about" in message
        assert "above the limit of 1 min per fmi2DoStep" in message  # cost.MAX_STEP_SECONDS
        assert "Fix: take shorter communication steps" in message
        for w in words:
            assert w in message
    finally:
        _free(inst)


def test_an_fmu_step_within_the_limit_still_runs(fmus):
    from support.fmu_host import FmuInstance
    heart = FmuInstance(fmus["heart"], "heart-ok").initialize()
    try:
        assert heart.step(0.0, 1.0e-3) == "ok"
    finally:
        heart.free()


def _tampered(fmus, tmp_path, change):
    """A copy of the (pythonfmu) tree FMU whose model.json ``change(data)`` rewrote (a
    native FMU's unit file: tests/test_native_fmus.py)."""
    src = fmus["aorta_test"]
    out = tmp_path / "tampered.fmu"
    with zipfile.ZipFile(src) as old, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as new:
        for info in old.infolist():
            data = old.read(info.filename)
            if info.filename.endswith("hemo_fmu/model.json"):
                model = json.loads(data)
                change(model)
                data = json.dumps(model).encode()
            new.writestr(info, data)
    return out


@pytest.mark.parametrize("change, words", [
    (lambda m: m["vessels"][0].update(n_cells=10**9), ["cells", "above the limit of 1e+06"]),
    (lambda m: m["vessels"][0].update(length=-0.2), ["positive length"]),
    (lambda m: m.update(format="something else"), ["is not a model hemo-fmu wrote"]),
])
def test_a_tampered_model_json_is_refused_at_instantiate(python_fmus, tmp_path, change, words):
    from support.fmu_host import FmuInstance
    path = _tampered(python_fmus, tmp_path, change)
    with pytest.raises(RuntimeError) as info:
        FmuInstance(path, "tampered")
    message = str(info.value)
    assert "fmi2Instantiate failed" in message and "resources/hemo_fmu/model.json" in message
    for w in words:
        assert w in message, message


# ---------------------------------------------------------------------- FMU archives
SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0" name="one">
  <ssd:System name="one">
    <ssd:Elements>
      <ssd:Component name="heart" type="application/x-fmu-sharedlibrary" source="bomb.fmu"/>
    </ssd:Elements>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="0.01"/>
</ssd:SystemStructureDescription>
"""


def _bomb(fmus, path, declared=3_300_000_000):
    """The heart FMU plus a small member whose central-directory entry declares ``declared``
    bytes: what a 3 MB archive of a 3.3 GB file of zeros declares (the size extraction would
    write), without the minutes of compressing one."""
    shutil.copy(fmus["heart"], path)
    with zipfile.ZipFile(path, "a", zipfile.ZIP_STORED) as z:
        z.writestr("resources/zeros.bin", b"\0" * 1000)
    data = bytearray(path.read_bytes())
    entry = data.rindex(b"PK\x01\x02")  # the central entry of the last member: zeros.bin
    assert data[entry + 46:entry + 46 + 19] == b"resources/zeros.bin"
    data[entry + 24:entry + 28] = declared.to_bytes(4, "little")  # uncompressed size
    path.write_bytes(bytes(data))
    return path


def test_an_fmu_that_would_unpack_to_gigabytes_is_refused_before_extraction(fmus, tmp_path):
    from hemo_fmu.cosim.validate import MAX_FMU_UNPACKED_BYTES
    _bomb(fmus, tmp_path / "bomb.fmu")
    assert 3_300_000_000 > MAX_FMU_UNPACKED_BYTES
    (tmp_path / "one.ssd").write_text(SSD)
    env = {"TMPDIR": str(tmp_path / "tmp")}
    (tmp_path / "tmp").mkdir()
    before = listing(tmp_path)
    line = assert_refused(hemo(["cosim", "one.ssd", "--out", "o"], tmp_path, env=env),
                          "component 'heart'", "would unpack to 3.07 GiB", "'resources/zeros.bin'",
                          cwd=tmp_path, before=before)
    assert "above the limit of 1 GiB" in line
    assert listing(tmp_path / "tmp") == []  # nothing extracted


# ---------------------------------------------------------------------- --scheduler
STUDY = SCENARIOS / "study_cca.toml"


@pytest.mark.parametrize("address, words", [
    ("tcp://10.1.2.3:8786", ["plain tcp:// to another machine", "--insecure", "tls://"]),
    ("10.1.2.3:8786", ["plain tcp:// to another machine"]),
    ("tcp://scheduler.example.org:8786", ["plain tcp:// to another machine"]),
    ("http://127.0.0.1:8786", ["the scheme 'http' is not supported"]),
    ("tcp://127.0.0.1:port", ["is not an address"]),
    ("tcp://[::1", ["is not an address"]),
    ("tcp://127.0.0.1", ["is not of the form scheme://host:port"]),
    ("tls://127.0.0.1:8786", ["tls:// needs --tls-ca-file"]),
])
def test_scheduler_addresses_that_are_not_trusted_or_not_addresses_are_refused(tmp_path, address,
                                                                               words):
    before = listing(tmp_path)
    assert_refused(hemo(["study", STUDY, "--out", "o", "--scheduler", address], tmp_path),
                   f"--scheduler {address}: ", *words, cwd=tmp_path, before=before)


def test_certificates_for_a_plain_tcp_address_are_refused(tmp_path):
    (tmp_path / "ca.pem").write_text("not used")
    before = listing(tmp_path)
    assert_refused(hemo(["study", STUDY, "--out", "o", "--scheduler", "tcp://127.0.0.1:8786",
                         "--tls-ca-file", "ca.pem"], tmp_path),
                   "--tls-ca-file is given but tcp:// is not encrypted", cwd=tmp_path, before=before)


def test_a_missing_certificate_file_is_named(tmp_path):
    before = listing(tmp_path)
    assert_refused(hemo(["study", STUDY, "--out", "o", "--scheduler", "tls://127.0.0.1:8786",
                         "--tls-ca-file", "nope.pem", "--tls-cert", "nope.pem"], tmp_path),
                   "--scheduler tls://127.0.0.1:8786: --tls-ca-file:", "nope.pem",
                   cwd=tmp_path, before=before)


def test_insecure_allows_plain_tcp_to_another_machine():
    from hemo_fmu.study.scheduler import security_for
    assert security_for("tcp://10.1.2.3:8786", insecure=True) is None
    assert security_for("tcp://127.0.0.1:8786") is None and security_for("localhost:8786") is None
    assert security_for("tcp://[::1]:8786") is None


@pytest.fixture
def silent_server():
    """A TCP server on loopback that accepts connections and never answers (no Dask)."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    held = []

    def accept():
        while True:
            try:
                held.append(server.accept()[0])
            except OSError:
                return

    threading.Thread(target=accept, daemon=True).start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    server.close()
    for conn in held:
        conn.close()


def test_a_server_that_is_no_dask_scheduler_ends_in_one_line(tmp_path, silent_server):
    before = listing(tmp_path)
    # Dask's connect timeout bounds the first contact; 2 s keeps the test short
    env = {"DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "2s"}
    assert_refused(hemo(["study", STUDY, "--out", "o", "--scheduler", silent_server], tmp_path, env),
                   f"--scheduler {silent_server}: no answer from a Dask scheduler within 2 s",
                   cwd=tmp_path, before=before)


def test_a_loopback_dask_scheduler_is_accepted_by_the_probe():
    import distributed
    from hemo_fmu.study.scheduler import probe_scheduler
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster:
        assert probe_scheduler(cluster.scheduler_address, timeout=30)["type"] == "Scheduler"


def _certificates(folder):
    """A CA and a certificate signed by it for 127.0.0.1 (scheduler and client share it)."""
    def run(*args):
        subprocess.run(["openssl", *args], cwd=folder, check=True, capture_output=True,
                       timeout=HANG_GUARD_S)
    run("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.pem",
        "-days", "2", "-subj", "/CN=hemo-test-ca")
    run("req", "-newkey", "rsa:2048", "-nodes", "-keyout", "key.pem", "-out", "req.csr",
        "-subj", "/CN=localhost")
    (folder / "ext.cnf").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
    run("x509", "-req", "-in", "req.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial",
        "-out", "cert.pem", "-days", "2", "-extfile", "ext.cnf")
    return folder / "ca.pem", folder / "cert.pem", folder / "key.pem"


@pytest.mark.skipif(shutil.which("openssl") is None, reason="needs openssl to make certificates")
def test_a_tls_scheduler_is_reached_with_certificates_and_plain_tcp_is_not(tmp_path):
    import distributed
    from distributed.security import Security
    from hemo_fmu.study.scheduler import SchedulerError, probe_scheduler, security_for
    ca, cert, key = _certificates(tmp_path)
    server = Security(tls_ca_file=str(ca), tls_scheduler_cert=str(cert), tls_scheduler_key=str(key),
                      tls_client_cert=str(cert), tls_client_key=str(key), require_encryption=True)
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None,
                                  protocol="tls://", host="127.0.0.1", security=server) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tls://")
        security = security_for(address, tls_ca_file=str(ca), tls_cert=str(cert), tls_key=str(key))
        assert probe_scheduler(address, security, timeout=30)["type"] == "Scheduler"
        with pytest.raises(SchedulerError, match="cannot reach a Dask scheduler there|no answer"):
            probe_scheduler(address.replace("tls://", "tcp://"), None, timeout=5)
