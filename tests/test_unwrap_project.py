"""Charting by projection (baker/unwrap/project.py): the exact overlap test
against brute force on hostile surfaces, atlases without a texel claimed
twice, determinism, and how the method is chosen."""

import numpy as np
import pytest
import trimesh

from baker.io.mesh import build_mesh, mesh_from_trimesh
from baker.reference.kernels import raster_coverage_count
from baker.unwrap.pack import pack_charts
from baker.unwrap.project import overlapping, project_charts
from baker.unwrap.quality import mean_anisotropy


def _grid(nu: int, nv: int) -> np.ndarray:
    """(2 nu nv, 3) int64 triangles of a (nu + 1) x (nv + 1) vertex grid."""
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a = (i * (nv + 1) + j).reshape(-1)
    b, c, d = a + nv + 1, a + nv + 2, a + 1
    return np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def _brute_overlap(uv: np.ndarray, faces: np.ndarray) -> bool:
    """Whether two triangles (not sharing an edge or vertex) overlap: dense
    sampling of every triangle's interior against every other one."""
    t = uv[faces]
    w = np.random.default_rng(0).dirichlet([1, 1, 1], 400)
    w = w * 0.999 + 0.001 / 3  # strictly inside
    pts = np.einsum("sk,fkd->fsd", w, t)  # (F, S, 2)
    for f in range(t.shape[0]):
        p = pts[f]
        a, b, c = t[:, 0], t[:, 1], t[:, 2]

        def side(u, v, p=p):
            return ((v[:, None, 0] - u[:, None, 0]) * (p[None, :, 1] - u[:, None, 1])
                    - (v[:, None, 1] - u[:, None, 1]) * (p[None, :, 0] - u[:, None, 0]))

        inside = (side(a, b) > 0) & (side(b, c) > 0) & (side(c, a) > 0)
        inside[f] = False
        if inside.any():
            return True
    return False


def _one_chart(uv: np.ndarray, faces: np.ndarray) -> bool:
    return bool(overlapping(uv, faces, np.zeros(faces.shape[0], np.int64))[0])


def _strip(n: int, angle_of) -> tuple[np.ndarray, np.ndarray]:
    """A strip of n quads whose centre line turns by angle_of(s), s in [0, 1]."""
    s = np.linspace(0.0, 1.0, n + 1)
    theta = angle_of(s)
    step = np.diff(s, prepend=0.0)[:, None] * np.stack([np.cos(theta), np.sin(theta)], 1)
    centre = np.cumsum(step, axis=0) * 4.0
    normal = np.stack([-np.sin(theta), np.cos(theta)], 1) * 0.05
    uv = np.stack([centre - normal, centre + normal], 1).reshape(-1, 2)
    return uv, _grid(n, 1)


@pytest.mark.parametrize("turns", [0.3, 0.9, 1.02, 1.5, 2.5])
def test_a_spiral_strip_overlaps_exactly_when_it_comes_back_over_itself(turns):
    uv, faces = _strip(200, lambda s: 2 * np.pi * turns * s)
    assert _one_chart(uv, faces) == _brute_overlap(uv, faces)


@pytest.mark.parametrize("fold", [0.0, 0.5, 0.99, 1.01, 1.5])
def test_a_folded_strip_overlaps_when_folded_back(fold):
    # a strip folded at its middle: its second half turns by fold * pi;
    # past pi the halves lie over each other (their triangles still turn one way)
    uv, faces = _strip(40, lambda s: np.where(s > 0.5, fold * np.pi, 0.0))
    assert _one_chart(uv, faces) == _brute_overlap(uv, faces)


def test_a_fan_wrapped_twice_around_its_vertex_overlaps():
    # 12 triangles around one inner vertex, 60 degrees each: 720 degrees,
    # every triangle counter-clockwise, no boundary edge crossing another's
    # interior, one boundary loop: only the turn around the vertex sees it
    k = 12
    ang = np.radians(60.0) * np.arange(k)
    rim = np.stack([np.cos(ang), np.sin(ang)], 1) * (1.0 + 0.01 * np.arange(k))[:, None]
    uv = np.vstack([[0.0, 0.0], rim])
    faces = np.stack([np.zeros(k, np.int64), 1 + np.arange(k), 1 + (np.arange(k) + 1) % k], 1)
    assert _brute_overlap(uv, faces)
    assert _one_chart(uv, faces)
    assert not _one_chart(uv, faces[:5])


def test_an_annulus_wrapping_twice_overlaps_and_once_does_not():
    # a band around a circle: once is a proper annulus (two loops, one
    # counter-clockwise); twice (the projection of a helical ramp) overlaps
    for turns, expect in ((1, False), (2, True)):
        n = 60 * turns
        ang = 2 * np.pi * turns * np.arange(n) / n
        radius = 1.0 + 0.001 * np.arange(n) * (turns > 1)
        inner = np.stack([np.cos(ang), np.sin(ang)], 1) * radius[:, None]
        uv = np.vstack([inner, inner * 1.5])
        i = np.arange(n)
        j = (i + 1) % n
        faces = np.concatenate([np.stack([i, n + i, n + j], 1), np.stack([i, n + j, j], 1)])
        assert _one_chart(uv, faces) == expect
        assert _brute_overlap(uv, faces) == expect


def test_random_wrapped_grids_agree_with_brute_force():
    # a grid wound round a centre by 0.5 to 1.6 turns, its radius growing
    # along the turn: its triangles all turn one way, and it overlaps
    # itself exactly when a lap comes back over the one before
    rng = np.random.default_rng(7)
    faces = _grid(40, 3)[:, ::-1]  # counter-clockwise once wound (x runs round)
    seen = set()
    for _ in range(16):
        turns, growth = rng.uniform(0.5, 1.6), rng.uniform(0.0, 1.2)
        x, y = np.meshgrid(np.linspace(0, 1, 41), np.linspace(0, 1, 4), indexing="ij")
        theta = 2 * np.pi * turns * x
        r = 1.0 + 0.5 * y + growth * x
        uv = np.stack([r * np.cos(theta), r * np.sin(theta)], -1).reshape(-1, 2)
        expect = _brute_overlap(uv, faces)
        assert _one_chart(uv, faces) == expect, (turns, growth)
        seen.add(expect)
    assert seen == {True, False}


def _hostile_meshes():
    """Meshes whose projections fold, wrap and spiral."""
    torus = trimesh.creation.torus(major_radius=1.0, minor_radius=0.4, major_sections=64,
                                   minor_sections=32)
    yield "torus", mesh_from_trimesh(torus)
    # a shallow helicoid ramp of three turns: its normals all near the axis,
    # so it starts as one chart, and every turn projects over the others
    r, t = np.meshgrid(np.linspace(0.3, 1.0, 8), np.linspace(0, 6 * np.pi, 240), indexing="ij")
    pos = np.stack([r * np.cos(t), r * np.sin(t), 0.005 * t], -1).reshape(-1, 3)
    yield "helicoid", build_mesh(pos, _grid(7, 239), source="helicoid")
    # a displaced sphere (scan-like bumps)
    s = trimesh.creation.icosphere(subdivisions=4)
    v = np.asarray(s.vertices)
    d = 0.15 * np.sin(7 * v[:, 0]) * np.sin(9 * v[:, 1]) * np.sin(5 * v[:, 2])
    yield "bumpy", build_mesh(v * (1 + d[:, None]), np.asarray(s.faces), source="bumpy")


@pytest.mark.parametrize("name,mesh", list(_hostile_meshes()))
def test_projection_atlases_claim_no_texel_twice(name, mesh):
    charts = project_charts(mesh)
    assert sorted(np.unique(charts.chart)) == list(range(charts.n_charts))
    assert charts.faces.shape == mesh.faces.shape
    assert not overlapping(charts.uvs, charts.faces, charts.chart).any()
    pos = mesh.positions[charts.vmapping]
    for res in (256, 1024, 2048):
        packed = pack_charts(charts, res, res, 4, xatlas=False)
        assert packed.packer in ("skyline", "shelf")
        assert not (raster_coverage_count(packed.uvs, charts.faces, res, res) > 1).any(), res
    # (coarse, strongly curved test meshes: 1.12-1.14 on the torus and the
    # bumpy sphere, 1.07 on the 100k-face skull.obj)
    assert mean_anisotropy(packed.uvs, charts.faces, pos) < 1.15


def test_projection_charts_are_deterministic():
    mesh = dict(_hostile_meshes())["bumpy"]
    a, b = project_charts(mesh), project_charts(mesh)
    for k in ("uvs", "faces", "chart", "vmapping"):
        assert np.array_equal(getattr(a, k), getattr(b, k))


@pytest.mark.parametrize("name", ["bumpy", "helicoid"])
def test_the_rounds_on_threads_give_the_charts_of_one_pass(name, monkeypatch):
    """Whole charts split over threads (ROUND_GROUPS) give the same charts,
    byte for byte, as one pass over every face."""
    import baker.unwrap.project as project

    mesh = dict(_hostile_meshes())[name]
    monkeypatch.setattr(project, "PARALLEL_FACES", 0)
    got = {}
    for groups in (1, 2, 3):
        monkeypatch.setattr(project, "ROUND_GROUPS", groups)
        if groups > 1:
            assert len(project._chart_groups(
                project._initial_labels(*_labels_input(mesh)))[1]) == groups
        got[groups] = project_charts(mesh)
    for k in ("uvs", "faces", "chart", "vmapping"):
        assert np.array_equal(getattr(got[1], k), getattr(got[2], k)), k
        assert np.array_equal(getattr(got[1], k), getattr(got[3], k)), k


def _labels_input(mesh):
    """_initial_labels' arguments, as project_charts makes them."""
    import baker.unwrap.project as project

    tri = mesh.positions[mesh.faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = np.linalg.norm(cross, axis=1)
    fn = cross / np.maximum(area, 1e-300)[:, None]
    a, b = project.face_adjacency(mesh.faces, mesh.positions.shape[0])
    smooth = mesh.normals[mesh.faces].sum(axis=1)
    d = project.fitted_directions(smooth, area)
    label = project._direction_labels(project.labelling_normals(smooth, fn, a, b), fn, d,
                                      project.MAX_ANGLE)
    return (mesh.n_faces, fn, a, b, d, project.MAX_ANGLE, project.SMALL_CHART, label)


def test_every_chart_lies_in_its_smallest_box_wider_than_tall():
    from baker.unwrap.layouts import chart_sides

    mesh = dict(_hostile_meshes())["bumpy"]
    charts = project_charts(mesh)
    sides, _ = chart_sides(charts)
    assert (sides[:, 0] >= sides[:, 1] * (1 - 1e-9)).all()
    # no turn of any chart gives a box 1 % smaller
    vchart = np.zeros(charts.uvs.shape[0], np.int64)
    vchart[charts.faces.reshape(-1)] = np.repeat(charts.chart, 3)
    for c in range(charts.n_charts):
        p = charts.uvs[vchart == c]
        for th in np.radians(np.arange(0.0, 90.0, 1.0)):
            r = p @ np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
            area = np.prod(r.max(axis=0) - r.min(axis=0))
            assert area >= 0.99 * np.prod(sides[c])


def test_the_method_is_chosen_by_flag_default_and_manifest():
    from baker.params import UNWRAP_METHODS, make_params
    from baker.unwrap.atlas import PROJECT_FACES, auto_method, choose_uvs
    from baker.unwrap.partition import MID_MESH_FACES

    assert UNWRAP_METHODS[0] == "auto" and "project" in UNWRAP_METHODS
    assert make_params().unwrap_method == "auto"
    assert make_params(unwrap_method="project").unwrap_method == "project"
    assert auto_method(PROJECT_FACES + 1) == "project"
    assert auto_method(PROJECT_FACES) == "partitioned"
    assert auto_method(PROJECT_FACES + 1, PROJECT_FACES) == "partitioned"  # facets: xatlas
    # a mid-size mesh on a big texture: xatlas; a bigger mesh still the projection
    assert auto_method(PROJECT_FACES + 1, texels=2048 * 2048) == "project"
    assert auto_method(PROJECT_FACES + 1, texels=4096 * 4096) == "partitioned"
    assert auto_method(MID_MESH_FACES, texels=4096 * 4096) == "partitioned"
    assert auto_method(MID_MESH_FACES + 1, texels=4096 * 4096) == "project"
    mesh = dict(_hostile_meshes())["bumpy"]
    report: dict = {}
    choose_uvs(mesh, "unwrap", 256, 256, 2, 60.0, [], method="project", report=report)
    assert report["method"] == "project" and report["packer"] in ("skyline", "shelf")
    with pytest.raises(Exception, match="unwrap method"):
        choose_uvs(mesh, "unwrap", 256, 256, 2, 60.0, [], method="nope")


@pytest.mark.parametrize("name,mesh", list(_hostile_meshes())[::2])
def test_the_projection_stops_once_it_knows_it_has_too_many_charts(name, mesh):
    """max_charts: None where the first labelling already has more charts
    (the rounds only cut charts, so the answer would have more), else the
    charts it gives without a limit, to the byte."""
    charts = project_charts(mesh)
    assert project_charts(mesh, max_charts=0) is None
    limited = project_charts(mesh, max_charts=charts.n_charts)
    assert limited is not None
    for got, want in ((limited.uvs, charts.uvs), (limited.faces, charts.faces),
                      (limited.chart, charts.chart), (limited.vmapping, charts.vmapping)):
        assert got.tobytes() == want.tobytes()


def test_auto_leaves_a_mesh_of_many_facets_to_xatlas_without_charting_it_all(monkeypatch):
    """auto on a mesh past PROJECT_FACES whose projection has too many
    charts: xatlas' charting, and the projection stopped at its first
    labelling (its charts neither kept nor cached)."""
    from baker.unwrap import atlas
    from baker.unwrap import project as project_mod

    # 300 separate triangles, each its own chart whatever the projection
    rng = np.random.default_rng(3)
    tris = rng.random((300, 3, 3)) * 0.2 + 2.0 * np.arange(300)[:, None, None] * [1, 0, 0]
    mesh = build_mesh(tris.reshape(-1, 3), np.arange(900).reshape(-1, 3), source="facets")
    monkeypatch.setattr(atlas, "PROJECT_FACES", 100)
    answers = []
    real = project_mod.project_charts
    monkeypatch.setattr(project_mod, "project_charts",
                        lambda m, **kw: answers.append(real(m, **kw)) or answers[-1])
    uvm = atlas.choose_uvs(mesh, "unwrap", 256, 256, 1, 60.0, [], method="auto")
    assert uvm.report["method"] == "partitioned" and answers == [None]
    assert atlas._LAST is None


def test_auto_chooses_for_the_texture_it_bakes(monkeypatch):
    """auto weighs the texels of the texture baked: --resolution's, or the
    side a --texel-density asks for."""
    from baker.unwrap import atlas

    mesh = dict(_hostile_meshes())["bumpy"]  # 5,120 faces
    monkeypatch.setattr(atlas, "PROJECT_FACES", 1000)
    monkeypatch.setattr(atlas, "PROJECT_MAX_TEXELS", 128 * 128)

    def method(**kw):
        report: dict = {}
        atlas.choose_uvs(mesh, "unwrap", kw.pop("res", 64), kw.pop("res2", 64), 1, 60.0, [],
                         method="auto", report=report, **kw)
        return report["method"]

    assert method() == "project"
    assert method(res=256, res2=128) == "partitioned"
    assert method(texel_density=4.0) == "project"  # a side of a few dozen texels
    assert method(texel_density=200.0) == "partitioned"


def test_the_flag_and_a_manifest_reach_the_unwrap(tmp_path):
    from baker.cli import main

    mesh = dict(_hostile_meshes())["bumpy"]
    obj = tmp_path / "bumpy.obj"
    trimesh.Trimesh(mesh.positions, mesh.faces, process=False).export(obj)
    out = tmp_path / "a.png"
    assert main([str(obj), "--out", str(out), "--resolution", "128", "--unwrap-method",
                 "project", "--no-cache", "--quiet", "--json"]) == 0
    manifest = tmp_path / "jobs.toml"
    manifest.write_text(f'[[job]]\nmesh = "{obj}"\nout = "{tmp_path / "b.png"}"\n'
                        'unwrap_method = "project"\n')
    from baker.batch import load_manifest
    from baker.params import make_params

    (job,) = load_manifest(str(manifest))
    assert make_params(**job.options).unwrap_method == "project"


def test_auto_keeps_no_mesh_after_its_unwrap():
    """auto charts a big mesh once to choose and the unwrap reuses those
    charts; after choose_uvs nothing holds the mesh (a Python session baking
    many big meshes would keep the last one's faces and charts alive)."""
    import gc
    import weakref

    from baker.io.mesh import build_mesh
    from baker.samples import torus
    from baker.unwrap import atlas

    p, n, f = torus(200, 130)  # 52,000 faces: over PROJECT_FACES
    mesh = build_mesh(p, f, n)
    assert mesh.n_faces >= atlas.PROJECT_FACES
    uvm = atlas.choose_uvs(mesh, "unwrap", 256, 256, 2, 60.0, [], method="auto")
    assert uvm.report["method"] == "project"
    ref = weakref.ref(mesh)
    del mesh, uvm
    gc.collect()
    assert ref() is None and atlas._LAST is None


def test_chart_vertices_are_numpy_unique_of_chart_vertex_keys():
    """chart_vertices groups corners without sorting them all: the answer
    must be np.unique's of the keys chart * V + vertex (index and inverse)."""
    from baker.unwrap.graph import chart_vertices as _chart_vertices

    rng = np.random.default_rng(11)
    for _ in range(300):
        nv, f, nc = int(rng.integers(1, 60)), int(rng.integers(1, 80)), int(rng.integers(1, 6))
        faces, chart = rng.integers(0, nv, (f, 3)), rng.integers(0, nc, f)
        key = np.repeat(chart, 3) * nv + faces.reshape(-1)
        _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
        got_inverse, got_first = _chart_vertices(faces, chart, nv)
        assert np.array_equal(got_inverse, inverse.reshape(-1, 3))
        assert np.array_equal(got_first, first)


@pytest.mark.parametrize("name", ["torus", "bumpy", "helicoid"])
def test_an_atlas_past_the_mean_anisotropy_is_charted_again_tighter(name):
    from baker.unwrap import project

    mesh = dict(_hostile_meshes())[name]
    loose, loose_lean = project._project_charts(mesh, project.DIRECTIONS, project.MAX_ANGLE,
                                                project.SMALL_CHART, None)
    tight, tight_lean = project._project_charts(mesh, project.DIRECTIONS, project.TIGHT_ANGLE,
                                                project.SMALL_CHART, None)
    # the closed form (area over projected area) is the SVD's ratio exactly
    for charts, lean in ((loose, loose_lean), (tight, tight_lean)):
        got = mean_anisotropy(charts.uvs, charts.faces, mesh.positions[charts.vmapping])
        assert lean == pytest.approx(got, rel=1e-9)
    kept = project_charts(mesh)
    kept_lean = mean_anisotropy(kept.uvs, kept.faces, mesh.positions[kept.vmapping])
    if loose_lean <= project.MEAN_ANISOTROPY:  # under the bound: the one charting
        assert np.array_equal(kept.chart, loose.chart)
    else:  # past it: the lower of the two
        assert kept_lean == pytest.approx(min(loose_lean, tight_lean), rel=1e-9)
    assert kept_lean <= loose_lean


def test_a_flat_quads_two_triangles_always_share_a_chart():
    """Two triangles in one plane (a quad) take their direction from their
    own normal: where a capsule's body faces between two directions, the
    corners' smoothed normals (leaning to the caps) no longer split a quad
    along its diagonal into two charts of half quads."""
    from baker.unwrap.project import COPLANAR_COS, face_adjacency

    mesh = mesh_from_trimesh(trimesh.creation.capsule(height=1.0, radius=1.0, count=[48, 12]))
    charts = project_charts(mesh)
    tri = mesh.positions[mesh.faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    fn = cross / np.linalg.norm(cross, axis=1)[:, None]
    a, b = face_adjacency(mesh.faces, mesh.positions.shape[0])
    flat = (fn[a] * fn[b]).sum(axis=1) > COPLANAR_COS
    assert flat.sum() > 500  # the body's and the caps' quads
    assert np.array_equal(charts.chart[a[flat]], charts.chart[b[flat]])


def _lean(normals, area, d):
    """Area-weighted 1 - cos of each unit normal to its nearest direction."""
    return float((area * (1.0 - (normals @ d.T).max(axis=1))).sum() / area.sum())


@pytest.mark.parametrize("name", ["bumpy", "helicoid"])
def test_fitted_directions_lean_the_faces_less_than_the_icosahedron(name):
    from baker.unwrap.project import FIT_FACES, directions, fitted_directions

    mesh = dict(_hostile_meshes())[name]
    tri = mesh.positions[mesh.faces]
    area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    smooth = mesh.normals[mesh.faces].sum(axis=1)
    d = fitted_directions(smooth, area)
    assert d.shape == (12, 3) and np.allclose(np.linalg.norm(d, axis=1), 1.0)
    assert np.array_equal(d, fitted_directions(smooth, area))  # deterministic
    unit = smooth / np.linalg.norm(smooth, axis=1)[:, None]
    if mesh.n_faces <= FIT_FACES:  # every face took part: Lloyd's rounds never lean more
        assert _lean(unit, area, d) <= _lean(unit, area, directions()) + 1e-12


def test_fitted_directions_fill_a_capsules_boxes_better():
    """On a capsule (its axis z: eight of the icosahedron's directions lean
    31.7 degrees off its equator or its poles) the fitted directions lean
    its faces less, and the charts fill more of their boxes."""
    from baker.unwrap import project
    from baker.unwrap.layouts import chart_sides

    mesh = mesh_from_trimesh(trimesh.creation.capsule(height=1.0, radius=1.0, count=[48, 12]))
    tri = mesh.positions[mesh.faces]
    area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    d = project.fitted_directions(mesh.normals[mesh.faces].sum(axis=1), area)
    ico = project.directions()
    smooth = mesh.normals[mesh.faces].sum(axis=1)
    unit = smooth / np.linalg.norm(smooth, axis=1)[:, None]
    assert _lean(unit, area, d) < 0.95 * _lean(unit, area, ico)

    def fill(charts):
        sides, a = chart_sides(charts)
        return a.sum() / np.prod(sides, axis=1).sum()

    fitted = project_charts(mesh)
    original = project.fitted_directions
    try:  # the icosahedron itself
        project.fitted_directions = lambda normals, area, subdivisions=0: ico
        plain = project_charts(mesh)
    finally:
        project.fitted_directions = original
    assert fill(fitted) > fill(plain) + 0.02
