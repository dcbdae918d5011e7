"""Kernel binaries kept across processes (baker/device.py BinaryCache): a
program built once from source is loaded from its binary after, gives the
same pixels, and a binary that will not load is rebuilt; the folder is
trimmed to its size limit, the binaries used longest ago first."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from baker import device as D

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def binaries(cache) -> list[str]:
    folder = os.path.join(cache, "binaries")
    return sorted(n for n in os.listdir(folder) if n.endswith(".bin")) if os.path.isdir(
        folder) else []


@pytest.fixture
def loads(monkeypatch):
    """What each BinaryCache.load returned: True for a program, False for None."""
    seen: list[bool] = []
    real = D.BinaryCache.load

    def spy(self, context):
        prog = real(self, context)
        seen.append(prog is not None)
        return prog

    monkeypatch.setattr(D.BinaryCache, "load", spy)
    return seen


def test_a_program_built_once_loads_from_its_binary(tmp_path, monkeypatch, loads):
    monkeypatch.setenv("BAKER_CACHE_DIR", str(tmp_path))
    first = D.Device(None).program("raster.cl", {"BINARY_TEST": 1})
    kept = binaries(tmp_path)
    assert len(kept) == 1 and loads == [False]  # built from source, then kept
    second = D.Device(None).program("raster.cl", {"BINARY_TEST": 1})
    assert loads == [False, True]
    assert sorted(k.function_name for k in second.all_kernels()) == sorted(
        k.function_name for k in first.all_kernels())
    D.Device(None).program("raster.cl", {"BINARY_TEST": 2})  # other options: another binary
    assert loads == [False, True, False] and len(binaries(tmp_path)) == 2


def test_a_binary_that_will_not_load_is_rebuilt_and_replaced(tmp_path, monkeypatch, loads):
    monkeypatch.setenv("BAKER_CACHE_DIR", str(tmp_path))
    D.Device(None).program("raster.cl", {"BINARY_TEST": 3})
    (name,) = binaries(tmp_path)
    path = os.path.join(tmp_path, "binaries", name)
    good = open(path, "rb").read()
    with open(path, "wb") as fh:
        fh.write(b"not a binary")
    D.Device(None).program("raster.cl", {"BINARY_TEST": 3})
    assert loads == [False, False]
    assert open(path, "rb").read() == good  # the rebuilt program's binary, in its place
    D.Device(None).program("raster.cl", {"BINARY_TEST": 3})
    assert loads[-1] is True


def test_the_folder_is_trimmed_oldest_use_first(tmp_path, monkeypatch):
    monkeypatch.setenv("BAKER_CACHE_DIR", str(tmp_path))
    dev = D.Device(None)
    dev.program("raster.cl", {"BINARY_TEST": 4})
    (old,) = binaries(tmp_path)
    folder = os.path.join(tmp_path, "binaries")
    size = os.path.getsize(os.path.join(folder, old))
    os.utime(os.path.join(folder, old), (time.time() - 100, time.time() - 100))
    stale, fresh = os.path.join(folder, ".tmp-stale"), os.path.join(folder, ".tmp-fresh")
    for p in (stale, fresh):
        open(p, "wb").close()
    os.utime(stale, (time.time() - 2 * D.STALE_TEMP_SECONDS,) * 2)
    monkeypatch.setattr(D, "BINARY_CACHE_BYTES", size + size // 2)
    dev.program("raster.cl", {"BINARY_TEST": 5})  # the folder now holds two: over the limit
    (left,) = binaries(tmp_path)
    assert left != old
    assert not os.path.exists(stale) and os.path.exists(fresh)


def test_the_key_names_source_options_and_compiler(tmp_path, device):
    folder = str(tmp_path / "pyopencl")
    path = D.BinaryCache(folder, device.device, "a", ["-DX=1"]).path
    assert path.startswith(str(tmp_path / "binaries"))
    assert path == D.BinaryCache(folder, device.device, "a", ["-DX=1"]).path
    assert path != D.BinaryCache(folder, device.device, "b", ["-DX=1"]).path
    assert path != D.BinaryCache(folder, device.device, "a", ["-DX=2"]).path
    assert D.BinaryCache(None, device.device, "a", []).path is None  # no folder: no binaries


def test_bakes_from_binaries_give_the_same_pixels(tmp_path):
    """The second process loads every program from the first's binaries."""
    env = {**os.environ, "BAKER_CACHE_DIR": str(tmp_path / "cache")}
    outs = []
    for k in range(2):
        started = time.time()
        out = tmp_path / f"t{k}.exr"
        run = subprocess.run([sys.executable, "-m", "baker.cli",
                              os.path.join(ROOT, "meshes", "torus.obj"), "--out", str(out),
                              "--resolution", "64", "--aa", "analytic", "--no-cache",
                              "--no-mesh-out", "--quiet"],
                             env=env, capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr
        outs.append(out.read_bytes())
        kept = binaries(tmp_path / "cache")
        assert kept
    # each loaded binary is touched (BinaryCache.load): the second process
    # loaded them all
    folder = tmp_path / "cache" / "binaries"
    assert all(os.path.getmtime(folder / n) >= started - 1 for n in kept)
    assert outs[0] == outs[1]
