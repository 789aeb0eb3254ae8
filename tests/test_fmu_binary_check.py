"""A truncated or foreign FMU binary is named before it is loaded (hemo_fmu.cosim.binary): a
truncated library is mapped by the loader and faults the process (SIGBUS) when a missing
page is touched; a foreign one fails with a raw OSError."""
from __future__ import annotations

import zipfile

import pytest

from hemo_fmu.cosim.binary import binary_problem, host_machine
from hemo_fmu.fmu.native_build import BINARY_DIR, PLATFORMS

MACHINE = {"x86_64-linux": "x86_64", "x86_64-windows": "x86_64", "x86_64-darwin": "x86_64",
           "aarch64-darwin": "aarch64", "aarch64-linux": "aarch64"}


@pytest.mark.parametrize("platform", sorted(PLATFORMS))
def test_every_shipped_binary_is_whole_and_for_its_processor(platform):
    data = (BINARY_DIR / platform / f"hemo_fmu{PLATFORMS[platform][1]}").read_bytes()
    assert binary_problem(data, MACHINE[platform]) is None
    other = "aarch64" if MACHINE[platform] == "x86_64" else "x86_64"
    assert "another processor" in binary_problem(data, other)
    # cut anywhere after the headers: the declared data runs past the end
    for keep in (len(data) // 2, len(data) - 100):
        assert "truncated" in binary_problem(data[:keep], MACHINE[platform])
    assert "truncated" in binary_problem(data[:40], MACHINE[platform])


def test_a_text_file_is_no_library():
    assert "not a shared library" in binary_problem(b"#!/bin/sh\necho hi\n" * 10)


def test_cosim_names_a_truncated_binary_before_loading_it(tmp_path):
    from hemo_fmu.cosim.validate import _check_binary
    from hemo_fmu.errors import HemoError
    from hemo_fmu.fmu import build_heart
    import fmpy

    if host_machine() != "x86_64" or fmpy.platform != "linux64":
        pytest.skip("the damaged binary is made from the linux64 one")
    good = build_heart(tmp_path / "heart.fmu")
    bad = tmp_path / "bad.fmu"
    member = "binaries/linux64/HemoHeart.so"
    with zipfile.ZipFile(good) as old, zipfile.ZipFile(bad, "w") as new:
        for info in old.infolist():
            data = old.read(info)
            new.writestr(info, data[: len(data) // 3] if info.filename == member else data)
    _check_binary("sys.ssd", "component 'heart'", good, "HemoHeart")
    with pytest.raises(HemoError) as info:
        _check_binary("sys.ssd", "component 'heart'", bad, "HemoHeart")
    assert "truncated" in str(info.value) and "Fix:" in str(info.value)
