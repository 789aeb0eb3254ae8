"""A manifest, not a marker; one writer per output (issue 26, items 1 and 2).

Every case puts a user's file where hemo-fmu writes and checks that it survives, that the
command refuses with exit 2 and one line naming it, or that what hemo-fmu itself left (a
killed run's staging folder, a stale lock, an FMU extraction) is cleaned.
"""
from __future__ import annotations

import errno
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hemo_fmu import lock, manifest as mf, owner
from hemo_fmu.cli import main
from hemo_fmu.outputs import MARKER, OutputError, check_output_file, clean_leftovers, open_manifest

REPO = Path(__file__).resolve().parents[1]
CCA = REPO / "scenarios" / "cca.toml"
MINE = "mine\n"


def _run(out, capsys=None, cycles="2"):
    code = main(["run", str(CCA), "--out", str(out), "--quiet", "--cycles", cycles])
    return code, (capsys.readouterr().err if capsys else "")


def _one_error_line(err):
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("hemo-fmu: error: ") and ". Fix: " in lines[0], err
    return lines[0]


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    """One complete `run` result, copied by the tests that need one."""
    out = tmp_path_factory.mktemp("runs") / "R"
    assert _run(out)[0] == 0
    return out


def _copy(result, dest):
    shutil.copytree(result, dest)
    return dest


def _dead_pid():
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


# ---------------------------------------------------------------------- the cases
def test_files_a_user_adds_to_a_result_are_never_deleted(result, tmp_path, capsys):
    out = _copy(result, tmp_path / "R")
    (out / "my_notes.txt").write_text(MINE)
    (out / "figs").mkdir()
    code, err = _run(out, capsys)
    assert code == 2
    assert "--out" in _one_error_line(err)
    assert (out / "my_notes.txt").read_text() == MINE and (out / "figs").is_dir()
    (out / "my_notes.txt").unlink()  # the folder alone is still a user's: refused
    code, err = _run(out, capsys)
    assert code == 2 and "figs/ is a folder hemo-fmu did not write" in err
    assert (out / "figs").is_dir()


def test_a_folder_that_only_looks_like_a_result_is_a_users(tmp_path, capsys):
    out = tmp_path / "U"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    code, err = _run(out, capsys)
    assert code == 2 and "summary.json" in _one_error_line(err)
    assert (out / "summary.json").read_text() == "{}"


def test_a_copied_manifest_does_not_make_a_folder_ours(result, tmp_path, capsys):
    out = tmp_path / "U"
    out.mkdir()
    (out / "summary.json").write_text("{}")  # a user's file of the same name as ours
    shutil.copy(result / MARKER, out / MARKER)
    code, err = _run(out, capsys)
    assert code == 2 and "summary.json was changed after hemo-fmu wrote it" in _one_error_line(err)
    assert (out / "summary.json").read_text() == "{}"


def test_a_changed_result_file_is_refused_and_an_unchanged_result_replaced(result, tmp_path, capsys):
    out = _copy(result, tmp_path / "R")
    assert _run(out, capsys, cycles="3")[0] == 0  # exactly ours: replaced
    assert json.loads((out / "summary.json").read_text())["cycles_run"] == 3
    text = (out / "probes.csv").read_text()
    (out / "probes.csv").write_text(text + "1,2,3\n")  # the user's edit
    code, err = _run(out, capsys)
    assert code == 2 and "probes.csv was changed after hemo-fmu wrote it" in _one_error_line(err)
    assert (out / "probes.csv").read_text().endswith("1,2,3\n")


# ---------------------------------------------------------------------- one writer per output
def _hold_lock(out):
    """A live process (this test's child) recorded as holding ``out``'s lock."""
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    held = {"pid": proc.pid, "host": owner.host(), "start": owner.process_start(proc.pid),
            "command": "hemo-fmu cosim", "since": "now"}
    lock.lock_path(out).parent.mkdir(parents=True, exist_ok=True)
    lock.lock_path(out).write_text(json.dumps(held))
    return proc


@pytest.mark.parametrize("command", ["run", "cosim", "study"])
def test_a_second_writer_into_one_out_refuses_at_once(tmp_path, capsys, command):
    out = tmp_path / "co"
    proc = _hold_lock(out)
    inputs = {"run": CCA, "cosim": REPO / "scenarios" / "heart_aortic_bifurcation.ssd",
              "study": REPO / "scenarios" / "study_cca.toml"}
    try:
        quiet = [] if command == "study" else ["--quiet"]
        assert main([command, str(inputs[command]), "--out", str(out)] + quiet) == 2
        line = _one_error_line(capsys.readouterr().err)
        assert f"another hemo-fmu cosim (pid {proc.pid}, started now) is writing there" in line
        assert line.endswith("Fix: wait for it, or give another --out")
        assert not out.exists() and lock.lock_path(out).exists()  # the other's lock is left alone
    finally:
        proc.kill()
        proc.wait()


def test_a_stale_lock_is_taken_over(tmp_path, capsys):
    out = tmp_path / "R"
    dead = _dead_pid()
    lock.lock_path(out).write_text(json.dumps({"pid": dead, "host": owner.host(), "start": None}))
    code, err = _run(out, capsys)
    assert code == 0
    assert f"hemo-fmu: note: --out {out}: took over the lock of hemo-fmu (pid {dead}, started ?), " \
           "which is no longer running" in err.splitlines()
    assert not lock.lock_path(out).exists()  # released at the end
    assert sorted(p.name for p in tmp_path.iterdir()) == ["R"]


def test_a_lock_is_one_writer_even_in_one_process_tree(tmp_path):
    out = tmp_path / "R"
    with lock.holding(out, "first"):
        with lock.holding(out, "again"):  # the same process may take it again (CLI + library)
            pass
        assert lock.lock_path(out).exists()
        child = subprocess.run([sys.executable, "-c", (
            "import sys; from hemo_fmu import lock\n"
            "try:\n lock.acquire(sys.argv[1], 'second')\nexcept Exception as e:\n print(e); sys.exit(2)")
            , str(out)], capture_output=True, text=True, timeout=60)
        assert child.returncode == 2 and f"pid {os.getpid()}" in child.stdout
    assert not lock.lock_path(out).exists()


# ---------------------------------------------------------------------- staging folders
def test_a_killed_runs_staging_folder_is_cleaned_and_a_users_is_kept(tmp_path, result):
    out = _copy(result, tmp_path / "R")
    killed = tmp_path / ".R.partial-abc"
    m = open_manifest(killed, "run")
    m.write("probes.csv", b"t\n")  # a run died here: manifest "writing"
    data = json.loads((killed / MARKER).read_text())
    data["owner"] = {"pid": _dead_pid(), "host": owner.host(), "start": None}
    (killed / MARKER).write_text(json.dumps(data))
    user = tmp_path / ".R.partial-x"  # a user's folder of that name, with a copied manifest
    user.mkdir()
    (user / "thesis.tex").write_text(MINE)
    shutil.copy(out / MARKER, user / MARKER)
    live = tmp_path / ".R.partial-live"  # another live run's staging folder
    open_manifest(live, "run")
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        data = json.loads((live / MARKER).read_text())
        data["owner"] = {"pid": other.pid, "host": owner.host(), "start": owner.process_start(other.pid)}
        (live / MARKER).write_text(json.dumps(data))
        lines = clean_leftovers(out, "run")
    finally:
        other.kill()
        other.wait()
    assert not killed.exists() and len(lines) == 1
    assert (user / "thesis.tex").read_text() == MINE
    assert live.exists()


def test_extraction_folders_of_killed_cosims_are_cleaned(tmp_path, monkeypatch):
    import tempfile

    from hemo_fmu.cosim.master import extraction_dir
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    dead = tmp_path / "hemo-cosim-dead"
    dead.mkdir()
    (dead / "owner.json").write_text(json.dumps({"pid": _dead_pid(), "host": owner.host(), "start": None}))
    (dead / "fmu0").mkdir()
    foreign = tmp_path / "hemo-cosim-someone"  # no owner record: not known to be ours
    foreign.mkdir()
    mine = extraction_dir()
    assert not dead.exists() and foreign.exists()
    assert owner.is_me(json.loads((Path(mine) / "owner.json").read_text()))


# ---------------------------------------------------------------------- single files
def test_an_edited_generated_file_is_refused(tmp_path):
    ssd = tmp_path / "system.ssd"
    mf.write_file(ssd, "ssd", data=b"<ssd/>\n")
    assert check_output_file(ssd, ".ssd") == ssd  # unchanged: may be replaced
    mf.write_file(ssd, "ssd", data=b"<ssd v2/>\n")
    ssd.write_text("<ssd edited/>\n")
    with pytest.raises(OutputError, match="was changed after hemo-fmu wrote it"):
        check_output_file(ssd, ".ssd")
    with pytest.raises(OutputError):
        mf.write_file(ssd, "ssd", data=b"<ssd v3/>\n")
    assert ssd.read_text() == "<ssd edited/>\n"


def test_ssp_refuses_an_edited_ssd_and_a_users_ssp_archive(tmp_path, capsys):
    ssd = tmp_path / "system.ssd"
    mf.write_file(ssd, "ssd", data=b"<ssd/>\n")
    ssd.write_text("<edited/>")
    assert main(["ssp", "heart_aortic_bifurcation", "-o", str(ssd), "--fmu-dir", str(tmp_path)]) == 2
    assert "system.ssd: was changed" in _one_error_line(capsys.readouterr().err)
    archive = tmp_path / "F" / "heart_aortic_bifurcation.ssp"
    archive.parent.mkdir()
    archive.write_text(MINE)
    assert main(["ssp", "heart_aortic_bifurcation", "-o", str(tmp_path / "new.ssd"),
                 "--fmu-dir", str(archive.parent)]) == 2
    assert "heart_aortic_bifurcation.ssp: exists and hemo-fmu has no record" in _one_error_line(
        capsys.readouterr().err)
    assert archive.read_text() == MINE and not (tmp_path / "new.ssd").exists()


def test_build_refuses_a_zip_that_merely_looks_like_an_fmu_of_ours(tmp_path, capsys):
    import zipfile
    target = tmp_path / "x.fmu"
    with zipfile.ZipFile(target, "w") as z:
        z.writestr("resources/hemo_fmu/unit.json", "{}")  # the old test of "ours"
    before = target.read_bytes()
    assert main(["build", str(CCA), "-o", str(target)]) == 2
    assert "no record of writing it" in _one_error_line(capsys.readouterr().err)
    assert target.read_bytes() == before


def _full_disk(monkeypatch):
    real = os.fsync

    def fsync(fd):
        real(fd)
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(mf.os, "fsync", fsync)


@pytest.mark.parametrize("how", ["atomic_write", "write_file"])
def test_a_full_disk_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch, how):
    path = tmp_path / "a.ssd"
    write = (lambda data: mf.atomic_write(path, data)) if how == "atomic_write" else (
        lambda data: mf.write_file(path, "ssd", data=data))
    write(b"old content\n")
    before = sorted(os.listdir(tmp_path))
    _full_disk(monkeypatch)
    with pytest.raises(OutputError, match="the disk is full"):
        write(b"new content that does not fit\n")
    assert path.read_bytes() == b"old content\n"
    assert sorted(os.listdir(tmp_path)) == before  # no .a.ssd.tmp-* or .partial-* left
    monkeypatch.undo()
    if how == "write_file":
        assert mf.file_is_ours(path) is None  # the record still allows replacing it


# ---------------------------------------------------------------------- cosim
@pytest.fixture(scope="module")
def linear_fmu(tmp_path_factory):
    from support.linear_fmu import build_linear_fmu
    return build_linear_fmu(tmp_path_factory.mktemp("cosim_fmus") / "linear.fmu")


def _osc(linear_fmu, tmp_path, name, fail=False):
    from hemo_fmu.cosim import Parameter, write_ssd
    from support.linear_fmu import oscillator_system
    system = oscillator_system(linear_fmu, step=0.01, stop_time=1.0)
    if fail:
        system.components[1].bindings[0].parameters += [Parameter("fail_at", "Real", 0.5),
                                                        Parameter("fail_mode", "Integer", 1)]
    return write_ssd(system, tmp_path / name)


def test_a_failed_cosim_keeps_the_earlier_complete_result(linear_fmu, tmp_path, capsys):
    out = tmp_path / "co"
    assert main(["cosim", str(_osc(linear_fmu, tmp_path, "ok.ssd")), "--out", str(out), "--quiet"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    capsys.readouterr()
    assert main(["cosim", str(_osc(linear_fmu, tmp_path, "bad.ssd", fail=True)), "--out", str(out),
                 "--quiet"]) == 1
    err = capsys.readouterr().err  # (an FMU failure's message quotes the FMU's log)
    assert err.startswith("hemo-fmu: error: FMU 'y' failed") and f"the earlier result in {out} is kept" in err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    failed = json.loads((tmp_path / "co.failed" / "summary.json").read_text())
    assert failed["status"] == "failed"
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".co")) == []
    # the next complete run replaces the result (exactly ours), the user's file beside stays
    (tmp_path / "co.failed" / "notes.txt").write_text(MINE)
    assert main(["cosim", str(_osc(linear_fmu, tmp_path, "ok.ssd")), "--out", str(out), "--quiet"]) == 0
    assert (tmp_path / "co.failed" / "notes.txt").read_text() == MINE


def test_a_killed_cosims_folder_counts_as_ours_and_a_users_file_in_it_does_not(linear_fmu, tmp_path, capsys):
    out = tmp_path / "co"
    ssd = _osc(linear_fmu, tmp_path, "ok.ssd")
    assert main(["cosim", str(ssd), "--out", str(out), "--quiet"]) == 0
    data = json.loads((out / MARKER).read_text())  # as a SIGKILL mid-run leaves it:
    data["state"] = "writing"  # "writing", results.csv grown past the last checkpoint
    data["owner"] = {"pid": _dead_pid(), "host": owner.host(), "start": None}
    data["files"]["results.csv"] = dict(data["files"]["results.csv"], appending=True)
    (out / MARKER).write_text(json.dumps(data))
    with open(out / "results.csv", "a") as fh:
        fh.write("1.01,0,0\n")
    assert main(["cosim", str(ssd), "--out", str(out), "--quiet"]) == 0
    (out / "mine.txt").write_text(MINE)
    capsys.readouterr()
    assert main(["cosim", str(ssd), "--out", str(out), "--quiet"]) == 2
    assert "mine.txt is not a file hemo-fmu wrote" in _one_error_line(capsys.readouterr().err)
    assert (out / "mine.txt").read_text() == MINE
