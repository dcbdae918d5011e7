"""Charting one piece: the pieces' own pack and the stretch it leaves."""

from __future__ import annotations

import numpy as np

from baker.io.mesh import build_mesh
from baker.samples import torus
from baker.unwrap.charts import _piece_input
from baker.unwrap.partition import partition_faces
from baker.unwrap.quality import anisotropy
from baker.unwrap.worker import chart_one, unstretch


def grid_patch(n: int, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """A flat n x n grid of unit squares (2 n^2 triangles) at x = offset:
    positions (V, 3) float64, faces (F, 3) int64."""
    y, x = np.mgrid[0:n + 1, 0:n + 1].astype(np.float64)
    pos = np.stack([x.ravel() + offset, y.ravel(), np.zeros(x.size)], axis=1)
    i = np.arange(n * (n + 1)).reshape(n, n + 1)[:, :n].ravel()
    faces = np.concatenate([np.stack([i, i + 1, i + n + 2], 1),
                            np.stack([i, i + n + 2, i + n + 1], 1)])
    return pos, faces


def two_charts(stretch_a: tuple[float, float], stretch_b: tuple[float, float]):
    """Two flat charts laid out isometrically, then stretched along u and v
    as xatlas' pack does (chart b also turned by 90 degrees first)."""
    pa, fa = grid_patch(4, 0.0)
    pb, fb = grid_patch(3, 10.0)
    ua = pa[:, :2] * stretch_a
    ub = (pb[:, :2] - (10.0, 0.0))[:, ::-1] * stretch_b + (20.0, 0.0)
    uvs = np.concatenate([ua, ub])
    positions = np.concatenate([pa, pb])
    faces = np.concatenate([fa, fb + pa.shape[0]])
    chart = np.repeat([0, 1], [fa.shape[0], fb.shape[0]])
    return uvs, faces, chart, positions


def test_unstretch_undoes_a_rounding_stretch_exactly():
    # 4 units stretched to 4.4 texels: within what rounding 4.x -> 5 can do
    uvs, faces, chart, pos = two_charts((1.1, 1.0), (1.0, 1.2))
    before = anisotropy(uvs, faces, pos)
    assert before.min() > 1.09
    out = unstretch(uvs, faces, chart, pos)
    assert np.allclose(anisotropy(out, faces, pos), 1.0, atol=1e-9)
    # each chart keeps its lower-left corner and its area
    for c in (0, 1):
        v = np.unique(faces[chart == c])
        assert np.allclose(out[v].min(axis=0), uvs[v].min(axis=0))


def test_unstretch_does_no_more_than_rounding_can_have_done():
    # 4 units stretched by 1.5 into 6 texels: rounding 5.x up to 6 stretches
    # by less than 6 / 5, so only that much is undone
    uvs, faces, chart, pos = two_charts((1.5, 1.0), (1.0, 1.0))
    out = unstretch(uvs, faces, chart, pos)
    a = anisotropy(out, faces, pos)[chart == 0]
    assert np.allclose(a, 1.5 / 1.2, rtol=1e-9)
    assert np.allclose(anisotropy(out, faces, pos)[chart == 1], 1.0)


def test_faces_outside_every_chart_are_left_alone():
    uvs, faces, chart, pos = two_charts((1.1, 1.0), (1.0, 1.0))
    chart = np.where(chart == 1, -1, chart)
    out = unstretch(uvs, faces, chart, pos)
    v1 = np.unique(faces[chart == -1])
    assert np.array_equal(out[v1], uvs[v1])


def test_a_piece_charted_on_a_small_pack_keeps_its_charts_undistorted():
    p, n, f = torus(48, 24)
    mesh = build_mesh(p, f, n)
    piece = _piece_input(mesh, partition_faces(mesh.positions, mesh.faces, 600)[0])

    def mean_aniso(opts):
        r = chart_one(piece["positions"], piece["faces"], piece["normals"], opts)
        a = anisotropy(r["uvs"], r["faces"], piece["positions"][r["vmapping"]])
        return float(a.mean())

    kept = mean_aniso({"max_iterations": 0, "piece_resolution": 16, "keep_stretch": True})
    fixed = mean_aniso({"max_iterations": 0, "piece_resolution": 16})
    large = mean_aniso({"max_iterations": 0, "piece_resolution": 512, "keep_stretch": True})
    assert fixed < kept
    assert fixed <= large + 0.005
