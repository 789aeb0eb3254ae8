"""`hemo-fmu ssp --all -o DIR`: every system's NAME.ssd and its archive NAME.ssp go into DIR
(not the archives into the FMU folder), each recorded, and a file hemo-fmu did not write
there is refused before anything is written."""
from __future__ import annotations

import zipfile

import pytest

from hemo_fmu.cosim.__main__ import main
from hemo_fmu.systems.bundled import BUNDLED_SYSTEMS, build_fmus, bundled_system

MINE = "my own notes, not hemo-fmu's\n"


@pytest.fixture(scope="module")
def fmu_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ssp_all_fmus")
    for name in BUNDLED_SYSTEMS:
        build_fmus(bundled_system(name), folder)
    return folder


def _files(folder):
    return sorted(p.name for p in folder.iterdir())


def test_ssp_all_with_o_writes_the_ssd_and_ssp_into_that_folder(fmu_dir, tmp_path, capsys):
    out = tmp_path / "systems"
    fmus_before = _files(fmu_dir)
    argv = ["ssp", "--all", "-o", str(out), "--fmu-dir", str(fmu_dir), "--cycles", "1"]
    assert main(argv) == 0
    printed = capsys.readouterr().out.split()
    expected = [str(out / f"{name}{ext}") for name in BUNDLED_SYSTEMS for ext in (".ssd", ".ssp")]
    assert printed == expected
    assert _files(fmu_dir) == fmus_before  # nothing written beside the FMUs
    names = {f"{name}{ext}" for name in BUNDLED_SYSTEMS for ext in (".ssd", ".ssp")}
    records = {f".{n}.hemo-fmu" for n in names}  # each file has its record beside it
    assert set(_files(out)) == names | records
    for name in BUNDLED_SYSTEMS:
        with zipfile.ZipFile(out / f"{name}.ssp") as zf:
            assert "SystemStructure.ssd" in zf.namelist() and f"resources/{name}.ssv" in zf.namelist()
    # a second run replaces its own files
    assert main(argv) == 0
    assert set(_files(out)) == names | records


def test_ssp_all_with_o_refuses_an_archive_it_did_not_write(fmu_dir, tmp_path, capsys):
    out = tmp_path / "systems"
    out.mkdir()
    last = list(BUNDLED_SYSTEMS)[-1]
    (out / f"{last}.ssp").write_text(MINE)
    assert main(["ssp", "--all", "-o", str(out), "--fmu-dir", str(fmu_dir), "--cycles", "1"]) == 2
    err = capsys.readouterr().err
    assert f"{last}.ssp: exists and hemo-fmu has no record" in err and "-o" in err, err
    # checked before anything was written: the user's file as it was, nothing else
    assert _files(out) == [f"{last}.ssp"] and (out / f"{last}.ssp").read_text() == MINE
