"""The default device passes over one that cannot build a program (PoCL from
pip on a CPU its LLVM does not know, beside a system PoCL), the probe is
kept, and a device that cannot compile for the CPU is one clear line."""

from __future__ import annotations

import os
from types import SimpleNamespace

import pyopencl as cl
import pytest

import baker.device as device_mod
from baker.errors import BakeInputError


def _fake(kind):
    return SimpleNamespace(type=kind)


def test_a_device_that_cannot_build_is_passed_over(monkeypatch):
    broken, working = _fake(cl.device_type.CPU), _fake(cl.device_type.CPU)
    monkeypatch.setattr(device_mod, "list_devices", lambda: [
        ("0:0", "pip PoCL / cpu", broken), ("1:0", "system PoCL / cpu", working)])
    monkeypatch.setattr(device_mod, "device_builds", lambda dev: dev is working)
    monkeypatch.delenv("BAKER_DEVICE", raising=False)
    assert device_mod.pick_device(None) is working
    # a spec names the device whatever it can build (the user asked for it)
    assert device_mod.pick_device("0:0") is broken


def test_a_gpu_that_builds_comes_first_and_none_that_builds_gives_the_first(monkeypatch):
    cpu, gpu = _fake(cl.device_type.CPU), _fake(cl.device_type.GPU)
    monkeypatch.setattr(device_mod, "list_devices", lambda: [
        ("0:0", "a / cpu", cpu), ("1:0", "b / gpu", gpu)])
    monkeypatch.delenv("BAKER_DEVICE", raising=False)
    monkeypatch.setattr(device_mod, "device_builds", lambda dev: True)
    assert device_mod.pick_device(None) is gpu
    monkeypatch.setattr(device_mod, "device_builds", lambda dev: dev is cpu)
    assert device_mod.pick_device(None) is cpu
    # nothing builds: the usual first choice, whose first build then says why
    monkeypatch.setattr(device_mod, "device_builds", lambda dev: False)
    assert device_mod.pick_device(None) is gpu


def test_a_lone_device_is_not_probed(monkeypatch):
    only = _fake(cl.device_type.CPU)
    monkeypatch.setattr(device_mod, "list_devices", lambda: [("0:0", "a / cpu", only)])
    monkeypatch.delenv("BAKER_DEVICE", raising=False)

    def probe(dev):
        raise AssertionError("a lone device needs no probe: it is the only choice")

    monkeypatch.setattr(device_mod, "device_builds", probe)
    assert device_mod.pick_device(None) is only


def _working_device():
    for _, _, dev in device_mod.list_devices():
        if device_mod.device_builds(dev):
            return dev
    pytest.skip("no OpenCL device here builds a program")


def test_the_probe_is_kept_per_device(tmp_path, monkeypatch):
    monkeypatch.setenv("BAKER_CACHE_DIR", str(tmp_path))
    dev = _working_device()
    kept = os.listdir(tmp_path / "devices")
    assert kept and all(not name.startswith(".") for name in kept)
    assert all((tmp_path / "devices" / n).read_text().strip() in ("builds", "cannot build")
               for n in kept)

    class NoBuild:
        def __init__(self, *args):
            raise AssertionError("a kept answer is read, not probed again")

    monkeypatch.setattr(cl, "Program", NoBuild)
    assert device_mod.device_builds(dev)
    # a kept "cannot build" is believed as well (the key holds the driver's
    # version: a new PoCL is probed afresh)
    for name in os.listdir(tmp_path / "devices"):
        (tmp_path / "devices" / name).write_text("cannot build\n")
    assert not device_mod.device_builds(dev)


def test_a_cpu_the_compiler_does_not_know_is_one_clear_line(tmp_path, monkeypatch):
    monkeypatch.setenv("BAKER_CACHE_DIR", str(tmp_path))
    d = device_mod.Device()

    class UnknownCpu:
        def __init__(self, *args):
            pass

        def build(self, *args, **kwargs):
            # what PoCL 3.0 from pip says on an AMD Zen 5
            raise cl.RuntimeError("clBuildProgram failed: BUILD_PROGRAM_FAILURE\n\n"
                                  "error: unknown target CPU 'generic'\n")

    monkeypatch.setattr(device_mod.BinaryCache, "load", lambda self, context: None)
    monkeypatch.setattr(d.cl, "Program", UnknownCpu)
    with pytest.raises(BakeInputError) as got:
        d.program("raster.cl")
    msg = str(got.value)
    assert "\n" not in msg
    assert "cannot compile for this CPU" in msg and "pocl-opencl-icd" in msg
    assert d.device.name.strip() in msg
