"""xatlas' worker processes for charting and packing: which CPU each keeps
to (baker.charts.worker_cpus), and the joint density search of
baker.pack._JointSearch (two pack workers side by side, seeded from both
NumPy packers), with its fall-back to the per-seed searches."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest
from test_unwrap_partition import PIECE, RES, chart_labels, min_chart_gap

import baker.pack as pack_mod
from baker.charts import chart_mesh, usable_cpus, worker_command, worker_cpus
from baker.mesh import build_mesh
from baker.pack import PACK_TRIES, pack_charts
from baker.reference import raster_coverage_count
from baker.samples import torus


@pytest.fixture(scope="module")
def charts():
    """The charts of a 4,608-face torus cut in 8 pieces (44 charts)."""
    p, n, f = torus(64, 36)
    return chart_mesh(build_mesh(p, f, n), piece_faces=PIECE, jobs=2)


def test_workers_keep_to_one_cpu_each_only_when_they_fill_them(monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {3, 5})
    assert worker_cpus(2) == [3, 5]
    assert worker_cpus(3) == [3, 5, 3]
    assert worker_cpus(1) == [None]  # one worker: xatlas' threads may use the other CPU
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2, 3})
    assert worker_cpus(2) == [None, None]  # CPUs to spare: not pinned
    assert usable_cpus() == [0, 1, 2, 3]  # the affinity, not os.cpu_count()
    assert worker_command(["--serve"], None)[2:] == ["--serve"]
    assert worker_command(["--serve"], 5)[2:] == ["--cpu", "5", "--serve"]


@pytest.mark.skipif(not hasattr(os, "sched_getaffinity") or not os.path.exists("/proc/self/status"),
                    reason="needs Linux CPU affinity")
def test_a_worker_started_with_a_cpu_keeps_to_it():
    cpu = max(os.sched_getaffinity(0))
    proc = subprocess.Popen(worker_command(["--pack-serve"], cpu), stdin=subprocess.PIPE)
    try:
        allowed, deadline = None, time.monotonic() + 30.0
        while time.monotonic() < deadline:
            with open(f"/proc/{proc.pid}/status") as f:
                line = next(x for x in f if x.startswith("Cpus_allowed_list:"))
            allowed = line.split(":")[1].strip()
            if allowed == str(cpu):
                break
            time.sleep(0.05)
        assert allowed == str(cpu)
    finally:
        proc.stdin.close()
        assert proc.wait(timeout=30) == 0


def _valid(packed, charts, margin):
    count = raster_coverage_count(packed.uvs, charts.faces, RES, RES)
    labels = chart_labels(packed.uvs, charts.faces, charts.chart, RES, RES)
    return count.max() == 1 and min_chart_gap(labels, 2 * margin + 1) >= 2 * margin + 1


@pytest.mark.parametrize("margin", [2, 4])
def test_the_joint_search_answers_as_the_per_seed_searches(charts, margin, monkeypatch):
    # meshes past SMALL_MESH_FACES take the joint search; this one is small
    monkeypatch.setattr(pack_mod, "SMALL_MESH_FACES", 0)
    numpy_best, rows = pack_mod._numpy_pack(charts, RES, RES, margin, [])
    seeds = sorted({numpy_best.texels_per_unit, rows}, reverse=True)
    expected = numpy_best
    for f in seeds:  # one after another, each in its own process, as before
        got, notes = pack_mod._xatlas_pack(charts, RES, RES, margin, 300.0, f)
        assert not notes
        if got is not None and got.texels_per_unit > expected.texels_per_unit:
            expected = got
    assert expected.packer == "xatlas"  # on this torus xatlas beats the boxes
    a = pack_charts(charts, RES, RES, margin)
    assert (a.packer, a.texels_per_unit) == (expected.packer, expected.texels_per_unit)
    assert a.uvs.tobytes() == expected.uvs.tobytes()
    assert not a.notes
    assert 1 <= a.packs <= len(seeds) * PACK_TRIES
    assert _valid(a, charts, margin)


def test_a_failing_joint_search_falls_back_to_the_per_seed_searches(charts, monkeypatch):
    monkeypatch.setattr(pack_mod, "SMALL_MESH_FACES", 0)
    real = pack_mod.worker_command

    def broken(mode, cpu):  # the joint search's workers die at once
        if mode == ["--pack-serve"]:
            return [sys.executable, "-c", "raise SystemExit(1)"]
        return real(mode, cpu)

    monkeypatch.setattr(pack_mod, "worker_command", broken)
    packed = pack_charts(charts, RES, RES, 2)
    assert any("searched per seed instead" in n for n in packed.notes)
    assert packed.packer == "xatlas"  # the per-seed searches still ran
    assert _valid(packed, charts, 2)
