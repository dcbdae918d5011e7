"""The preview (kernels/preview.cl, baker/preview/, baker/reference/preview.py).

Tolerances, stated once:
- kernel vs NumPy twin: the sample -> triangle map is identical (exact edge
  functions, float32 depth keys built without contraction); colours agree
  within 0.5/255 (float32 against float64 barycentrics and lookups).
- preview vs an independent per-pixel evaluation (rays through the pixel
  centres, Moller-Trumbore in float64, the book's shaders from
  baker/reference/book.py): within 4/255 on >= 99 % of the object pixels at
  least 2 pixels from a brick edge and from the silhouette; the silhouette
  itself within one pixel.
- preview vs the book's view, --aa analytic bake at 2048^2: the same rule
  (texture resampling differs only near edges).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import MESHES

from baker.preview.draw import PreviewRequest, agreement, render_views
from baker.preview.screen import FOVY, SS, screen_triangles
from baker.reference import book

SIZE = (96, 72)  # the twin test: small and not square, so aspect bugs show
LOOK = (256, 192)  # the sphere ~108 px tall: bricks ~8 px, room 2 px from their edges


@pytest.fixture(scope="module")
def sphere_bake():
    import baker

    return baker.bake(f"{MESHES}/sphere.obj", None, resolution=2048, aa="analytic")


def test_kernel_matches_numpy_twin(device, sphere_bake):
    from baker.preview.render import PreviewRenderer
    from baker.reference.preview import render_reference, sample_ids

    m, params = sphere_bake.uvmesh, sphere_bake.params
    tris = screen_triangles(m.positions, m.normals, m.uvs, m.faces, params, SIZE)
    renderer = PreviewRenderer(device, tris, params)
    for mode in ("texture", "book"):
        got = renderer.render(mode, sphere_bake.color)
        ref = render_reference(tris, mode, params, sphere_bake.color)
        assert np.array_equal(got[..., 3], ref[..., 3]), mode
        assert np.abs(got - ref).max() <= 0.5 / 255, mode
    ids = np.empty((SIZE[1] * SS, SIZE[0] * SS), np.int32)
    device.cl.enqueue_copy(device.queue, ids, renderer._ids[0][2])
    assert np.array_equal(ids, sample_ids(tris))


def _pairs(mesh, params, size):
    """(triangle, pixel) pairs whose pixel centre lies in the triangle's
    projected bounding box (all vertices in front of the eye), and the rays
    (model space origin (3,), directions (H*W, 3)) through every pixel centre."""
    w, h = size
    t = np.tan(np.radians(FOVY) / 2)
    mv = params.modelview_matrix
    eye = mesh.positions @ mv[:3, :3].T + mv[:3, 3]
    col = (eye[:, 0] / -eye[:, 2] / (t * w / h) + 1) / 2 * w - 0.5
    row = (1 - eye[:, 1] / -eye[:, 2] / t) / 2 * h - 0.5
    f = mesh.faces
    lo_c = np.clip(np.ceil(col[f].min(1)), 0, w).astype(int)
    hi_c = np.clip(np.floor(col[f].max(1)), -1, w - 1).astype(int)
    lo_r = np.clip(np.ceil(row[f].min(1)), 0, h).astype(int)
    hi_r = np.clip(np.floor(row[f].max(1)), -1, h - 1).astype(int)
    nc, nr = np.maximum(hi_c - lo_c + 1, 0), np.maximum(hi_r - lo_r + 1, 0)
    n = nc * nr * (eye[f, 2].max(1) < 0)
    tri = np.repeat(np.arange(len(f)), n)
    k = np.arange(tri.size) - np.repeat(np.cumsum(n) - n, n)
    pix = (lo_r[tri] + k // nc[tri]) * w + lo_c[tri] + k % nc[tri]
    r, c = np.divmod(np.arange(w * h), w)
    d_eye = np.stack([(2 * (c + 0.5) / w - 1) * t * w / h, (1 - 2 * (r + 0.5) / h) * t,
                      -np.ones(w * h)], -1)
    inv = np.linalg.inv(mv)
    return tri, pix, inv[:3, 3], d_eye @ inv[:3, :3].T


def ray_cast(mesh, params, size):
    """Independent per-pixel evaluation: a ray through each pixel centre
    (Moller-Trumbore, float64, nearest hit), the book's Listings 6.1/6.2
    (baker/reference/book.py) at the hit.  Returns colour (H, W, 3), hit (H, W) bool
    and brick (H, W) bool (Listing 6.2's useBrick at the hit)."""
    w, h = size
    tri, pix, origin, dirs = _pairs(mesh, params, size)
    p = mesh.positions[mesh.faces[tri]]
    e1, e2, d = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0], dirs[pix]
    pv = np.cross(d, e2)
    det = np.einsum("ni,ni->n", e1, pv)
    with np.errstate(divide="ignore", invalid="ignore"):
        tv = origin - p[:, 0]
        u = np.einsum("ni,ni->n", tv, pv) / det
        qv = np.cross(tv, e1)
        v = np.einsum("ni,ni->n", d, qv) / det
        dist = np.einsum("ni,ni->n", e2, qv) / det
    ok = (u >= 0) & (v >= 0) & (u + v <= 1) & (dist > 0) & (np.abs(det) > 0)
    best = np.full(w * h, np.inf)
    np.minimum.at(best, pix[ok], dist[ok])
    win = np.nonzero(ok & (dist == best[pix]))[0]
    win = win[np.unique(pix[win], return_index=True)[1]]  # one hit per pixel
    bary = np.stack([1 - u[win] - v[win], u[win], v[win]], -1)
    corners = mesh.faces[tri[win]]
    mc = np.einsum("nk,nki->ni", bary, mesh.positions[corners])
    li = book.light_intensity(mesh.positions, mesh.normals, params)
    light = np.einsum("nk,nk->n", bary, li[corners])
    color, hit, brick = np.zeros((w * h, 3)), np.zeros(w * h, bool), np.zeros(w * h, bool)
    color[pix[win]] = book.brick_color(mc[:, :2].copy(), light, params)
    hit[pix[win]] = True
    brick[pix[win]] = book.brick_color(mc[:, :2].copy(), np.ones(len(win)), params)[:, 1] < 0.5
    return color.reshape(h, w, 3), hit.reshape(h, w), brick.reshape(h, w)


def far_from(mask: np.ndarray, px: int = 2) -> np.ndarray:
    """(H, W) bool: pixels whose (2px+1)^2 neighbourhood is all the same in mask."""
    pad = np.pad(mask, px, mode="edge")
    same = np.ones(mask.shape, bool)
    h, w = mask.shape
    for dy in range(2 * px + 1):
        for dx in range(2 * px + 1):
            same &= pad[dy:dy + h, dx:dx + w] == mask
    return same


def test_sphere_matches_independent_evaluation(device, sphere_bake):
    params = sphere_bake.params
    views = render_views(device, sphere_bake.uvmesh, params, LOOK, ("texture",),
                         sphere_bake.color)
    pix = views["texture"]
    color, hit, brick = ray_cast(sphere_bake.uvmesh, params, LOOK)
    alpha = pix[..., 3]
    # silhouette: full coverage -> the centre ray hits, none -> it misses
    assert hit[alpha == 1].all() and not hit[alpha == 0].any()
    assert abs(hit.any(axis=1).mean() - 0.56) < 0.03  # ~0.56 of the height: docs/conventions.md
    inner = far_from(alpha == 1) & (alpha == 1) & far_from(brick)
    assert inner.sum() > 0.2 * hit.sum()
    err = np.abs(pix[..., :3] - color).max(-1)[inner]
    assert (err <= 4 / 255).mean() >= 0.99, (err.max() * 255, (err <= 4 / 255).mean())


def test_preview_agrees_with_book_view(device, sphere_bake):
    params = sphere_bake.params
    views = render_views(device, sphere_bake.uvmesh, params, LOOK, ("texture", "book"),
                         sphere_bake.color)
    tex, bk = views["texture"], views["book"]
    _, hit, brick = ray_cast(sphere_bake.uvmesh, params, LOOK)
    inner = far_from(tex[..., 3] == 1) & (tex[..., 3] == 1) & far_from(brick)
    err = np.abs(tex[..., :3] - bk[..., :3]).max(-1)[inner]
    assert inner.sum() > 0.2 * hit.sum()
    assert (err <= 4 / 255).mean() >= 0.99, (err.max() * 255, (err <= 4 / 255).mean())
    share, n = agreement(tex, bk)
    assert n > 0 and 0.5 < share <= 1.0


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "baker.cli", *args], capture_output=True,
                          text=True, timeout=300)


def _read(path):
    import OpenImageIO as oiio

    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    return oiio.ImageBuf(str(path), 0, 0, config).get_pixels(oiio.FLOAT)


def test_cli_preview_and_subcommand(tmp_path):
    out, pv, cmp = tmp_path / "s.png", tmp_path / "pv.png", tmp_path / "cmp.png"
    r = _cli(f"{MESHES}/sphere.obj", "--out", str(out), "--resolution", "256",
             "--preview", str(pv), "--preview-size", "80x60", "--quiet")
    assert r.returncode == 0, r.stderr
    img = _read(pv)
    assert img.shape == (60, 80, 4)
    assert img[0, 0, 3] == 0 and img[30, 40, 3] == 1  # transparent around, opaque object
    r = _cli("preview", str(tmp_path / "s.obj"), str(out), "--out", str(cmp),
             "--preview-size", "40", "--preview-compare")
    assert r.returncode == 0, r.stderr
    assert "object pixels within 2/255 of the book's view" in r.stderr
    assert _read(cmp).shape == (40, 120, 4)


@pytest.mark.parametrize("args", [
    ["--preview", "p.jpg"],
    ["--preview", "p.png", "--preview-size", "0x10"],
    ["--preview", "p.png", "--preview-size", "big"],
    ["--preview-book"],
    ["--preview", "s.png"],
    # (a missing folder is made, as for every output: issue 10)
])
def test_bad_preview_arguments(tmp_path, args):
    args = [a if not a.endswith((".png", ".jpg")) else str(tmp_path / a) for a in args]
    r = _cli(f"{MESHES}/sphere.obj", "--out", str(tmp_path / "s.png"), *args)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith("bake: error:")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("which", ["no-texture", "no-uvs", "bad-out"])
def test_bad_preview_subcommand(tmp_path, which):
    texture, mesh, out = str(tmp_path / "t.png"), f"{MESHES}/sphere.obj", str(tmp_path / "p.png")
    if which == "no-uvs":
        PreviewRequest(out).check()
        import OpenImageIO as oiio

        oiio.ImageBuf(np.zeros((4, 4, 3), np.float32)).write(texture)
    if which == "bad-out":
        out = str(tmp_path / "p.exr")
    r = _cli("preview", mesh, texture, "--out", out)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "p.png").exists()


def test_batch_contact_sheet(tmp_path):
    (tmp_path / "jobs.toml").write_text(
        f'[defaults]\nresolution = 64\n'
        f'[[job]]\nmesh = "{MESHES}/plane.obj"\nout = "a.png"\n'
        f'[[job]]\nmesh = "{MESHES}/plane.obj"\nout = "b.png"\nmesh_out = "b.glb"\n'
        f'brick_size = [0.2, 0.1]\n')
    sheet = tmp_path / "sheet.png"
    for status in ("baked", "skipped"):  # up-to-date jobs are drawn too
        r = _cli("batch", str(tmp_path / "jobs.toml"), "--contact-sheet", str(sheet),
                 "--preview-size", "48x40", "--json")
        assert r.returncode == 0, r.stderr
        report = json.loads(r.stdout)
        assert [j["status"] for j in report["jobs"]] == [status] * 2
        assert report["contact_sheet"]["jobs"] == 2
        img = _read(sheet)
        assert img.shape == (40 + 24, 96, 4) and (img[..., 3] == 1).all()
        sheet.unlink()


def test_the_batch_draws_its_sheet_as_the_jobs_finish(tmp_path):
    """run_batch draws each job's view on a thread as the job ends
    (SheetViews): the sheet must be the one drawn from the finished jobs
    afterwards, in manifest order, a failed job's tile labelled."""
    from baker.batch import load_manifest, run_batch
    from baker.batch.sheet import write_contact_sheet

    (tmp_path / "bad.obj").write_text("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "jobs.toml").write_text(
        f'[defaults]\nresolution = 64\n'
        f'[[job]]\nmesh = "{MESHES}/plane.obj"\nout = "a.png"\nbrick_size = [0.2, 0.1]\n'
        f'[[job]]\nmesh = "bad.obj"\nout = "b.png"\n'
        f'[[job]]\nmesh = "{MESHES}/sphere.obj"\nout = "c.png"\n')
    sheet, again = tmp_path / "sheet.png", tmp_path / "again.png"
    report = run_batch(tmp_path / "jobs.toml", contact_sheet=sheet, sheet_size=(48, 40))
    assert [j["status"] for j in report["jobs"]] == ["baked", "failed", "baked"]
    assert report["contact_sheet"] == {"path": str(sheet), "jobs": 2, "missing": ["b.png"]}
    jobs = load_manifest(str(tmp_path / "jobs.toml"))
    write_contact_sheet(str(again), jobs, report["jobs"], (48, 40))
    a, b = _read(sheet), _read(again)
    assert a.shape == (2 * (40 + 24), 96, 4)
    assert np.array_equal(a, b)
    assert not np.array_equal(a[:40, :48], a[:40, 48:96])  # two different tiles


def test_bad_contact_sheet(tmp_path):
    (tmp_path / "jobs.toml").write_text(f'[[job]]\nmesh = "{MESHES}/plane.obj"\nout = "a.png"\n')
    r = _cli("batch", str(tmp_path / "jobs.toml"), "--contact-sheet", str(tmp_path / "s.jpg"))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["jobs.toml"]


def _plane_params(modelview):
    from baker.params import make_params

    return make_params(modelview=tuple(np.asarray(modelview, float).ravel()))


@pytest.mark.parametrize("case", ["fills-view", "crosses-near-plane", "behind-eye"])
def test_clipped_views_match_twin(device, case):
    """Triangles clipped at the near plane and the guard band, or all behind
    the eye: the kernel matches its twin, and no sample is lost or doubled."""
    from types import SimpleNamespace

    from conftest import plane_mesh

    from baker.preview.render import PreviewRenderer
    from baker.reference.preview import render_reference

    pos, nrm, faces, uv = plane_mesh(8, size=2.0)
    mv = np.eye(4)
    if case == "fills-view":
        mv[2, 3] = -0.5
    elif case == "crosses-near-plane":
        a = np.radians(80)  # tilted towards the eye: its far half is behind it
        mv[:3, :3] = [[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]]
        mv[2, 3] = -0.3
    else:
        mv[2, 3] = 5.0
    params = _plane_params(mv)
    mesh = SimpleNamespace(positions=pos, normals=nrm, uvs=uv, faces=faces)
    texture = np.random.default_rng(1).random((16, 16, 3)).astype(np.float32)
    tris = screen_triangles(pos, nrm, uv, faces, params, (40, 30))
    got = PreviewRenderer(device, tris, params).render("texture", texture)
    ref = render_reference(tris, "texture", params, texture)
    assert np.array_equal(got[..., 3], ref[..., 3])
    assert np.abs(got - ref).max() <= 0.5 / 255
    alpha = render_views(device, mesh, params, (40, 30), ("book",), None)["book"][..., 3]
    if case == "fills-view":
        assert (alpha == 1).all()
    elif case == "behind-eye":
        assert (alpha == 0).all()
    else:
        assert 0 < alpha.mean() < 1 and np.isfinite(got).all()


def test_outside_share_counts_the_surface_beyond_the_view():
    # NumPy only: two equal triangles, one in front of the eye (default
    # modelview: the origin 5 units ahead) and one far to the side
    from baker.params import make_params
    from baker.preview.screen import outside_share

    params = make_params()
    tri = np.array([[-0.3, -0.3, 0.0], [0.3, -0.3, 0.0], [0.0, 0.3, 0.0]])
    faces = np.array([[0, 1, 2]])
    assert outside_share(tri, faces, params, (64, 64)) == 0.0
    assert outside_share(tri + [20.0, 0, 0], faces, params, (64, 64)) == 1.0
    assert outside_share(tri + [0, 0, 10.0], faces, params, (64, 64)) == 1.0  # behind the eye
    both = np.r_[tri, tri + [20.0, 0, 0]]
    two = np.array([[0, 1, 2], [3, 4, 5]])
    assert outside_share(both, two, params, (64, 64)) == pytest.approx(0.5)
    # straddling the frame's right edge: counted in part, by its sample points
    edge = tri * 4 + [2.0, 0, 0]
    assert 0.0 < outside_share(edge, faces, params, (64, 64)) < 1.0
    # a narrower frame cuts more of it off
    assert outside_share(edge, faces, params, (32, 64)) > outside_share(edge, faces, params,
                                                                        (64, 64))


def _big_plane(tmp_path):
    """The bundled plane scaled 5x: at the book's modelview it overfills the view."""
    import trimesh

    mesh = trimesh.load(f"{MESHES}/plane.obj", force="mesh")
    mesh.apply_scale(5.0)
    path = tmp_path / "big.obj"
    mesh.export(path)
    return str(path)


def test_a_cropped_preview_says_so_and_frame_auto_fits_files_as_the_bake_did(tmp_path):
    big = _big_plane(tmp_path)
    out, pv = tmp_path / "b.png", tmp_path / "pv.png"
    r = _cli(big, "--out", str(out), "--resolution", "256", "--lighting", "none",
             "--preview", str(pv), "--preview-size", "64x48")
    assert r.returncode == 0, r.stderr
    assert "of the object's surface lies outside the preview's view: --frame auto" in r.stderr
    r = _cli(big, "--out", str(out), "--resolution", "256", "--lighting", "none",
             "--frame", "auto", "--preview", str(pv), "--preview-size", "64x48")
    assert r.returncode == 0, r.stderr
    assert "outside the preview's view" not in r.stderr
    # the files drawn with --frame auto: fitted to the UV mesh as the bake
    # fitted it (the texture read back from 8-bit PNG: within 2/255)
    again = tmp_path / "again.png"
    r = _cli("preview", str(tmp_path / "b.obj"), str(out), "--out", str(again),
             "--preview-size", "64x48", "--frame", "auto", "--lighting", "none")
    assert r.returncode == 0, r.stderr
    assert "outside the preview's view" not in r.stderr
    a, b = _read(pv), _read(again)
    assert (a[..., 3] > 0).mean() > 0.1  # the plane, face on, whole in the middle
    np.testing.assert_array_equal(a[..., 3], b[..., 3])
    share, _ = agreement(a, b)
    assert share >= 0.99


@pytest.mark.slow  # 5 s: a whole batch and its sheet (test_batch_contact_sheet stays in CI)
def test_contact_sheet_fits_a_jobs_frame(tmp_path, device):
    from baker.batch.manifest import load_manifest
    from baker.batch.sheet import job_views

    big = _big_plane(tmp_path)
    (tmp_path / "jobs.toml").write_text(
        f'[[job]]\nmesh = "{big}"\nout = "a.png"\nresolution = 128\nframe = "auto"\n')
    pv = tmp_path / "pv.png"
    r = _cli("batch", str(tmp_path / "jobs.toml"), "--quiet")
    assert r.returncode == 0, r.stderr
    r = _cli(big, "--out", str(tmp_path / "solo.png"), "--resolution", "128", "--frame", "auto",
             "--preview", str(pv), "--preview-size", "48x40")
    assert r.returncode == 0, r.stderr
    jobs = load_manifest(tmp_path / "jobs.toml")
    [(_, tile, note)] = job_views(jobs, [{"status": "baked"}], (48, 40), device)
    assert note == ""
    solo = _read(pv)  # 8-bit: coverage within half a code value
    np.testing.assert_allclose(tile[..., 3], solo[..., 3], atol=0.5 / 255 + 1e-6)
    assert agreement(tile, solo)[0] >= 0.99


def test_udim_tiles_are_laid_side_by_side_for_the_preview(tmp_path):
    # tile 1001 red, 1012 (u in [1, 2], v in [1, 2]) blue: a 2 x 2 layout,
    # 1012 top right; the UVs scaled onto it
    import OpenImageIO as oiio

    from baker.preview.draw import _DrawnMesh, udim_view

    for tile, rgb in ((1001, (1, 0, 0)), (1012, (0, 0, 1))):
        oiio.ImageBuf(np.tile(np.array(rgb, np.float32), (4, 4, 1))).write(
            str(tmp_path / f"t.{tile}.png"))
    uvs = np.array([[0.1, 0.1], [0.9, 0.1], [0.5, 0.9], [1.1, 1.1], [1.9, 1.1], [1.5, 1.9]])
    mesh = _DrawnMesh(np.zeros((6, 3)), np.zeros((6, 3)), uvs, np.array([[0, 1, 2], [3, 4, 5]]))
    drawn, texture = udim_view(mesh, str(tmp_path / "t.<UDIM>.png"))
    assert texture.shape == (8, 8, 3)
    np.testing.assert_array_equal(texture[:4, 4:], np.tile([0, 0, 1], (4, 4, 1)))  # top right
    np.testing.assert_array_equal(texture[4:, :4], np.tile([1, 0, 0], (4, 4, 1)))  # bottom left
    assert not texture[:4, :4].any() and not texture[4:, 4:].any()
    np.testing.assert_allclose(drawn.uvs, uvs / 2)
    # past the texel budget every tile is subsampled alike
    assert udim_view(mesh, str(tmp_path / "t.<UDIM>.png"), texels=16)[1].shape == (4, 4, 3)
    (tmp_path / "t.1012.png").unlink()
    with pytest.raises(Exception, match="texture not found"):
        udim_view(mesh, str(tmp_path / "t.<UDIM>.png"))


def _within(stderr: str) -> float:
    import re

    return float(re.search(r"preview: ([0-9.]+) % of", stderr).group(1))


@pytest.mark.slow  # 6.5 s: two bakes and previews (the contact sheet's UDIM case stays in CI)
def test_a_udim_bake_previews_like_one_texture_at_its_density(tmp_path):
    # the torus at 60 texels per unit in three 256^2 tiles, and in one
    # texture at the same density: both views agree with the book's view
    # alike (tiles misplaced, the texture view would not)
    common = ["--texel-density", "60", "--aa", "analytic", "--preview-size", "128x96",
              "--preview-compare"]
    r = _cli(f"{MESHES}/torus.obj", "--out", str(tmp_path / "u.png"), "--udim",
             "--resolution", "256", "--preview", str(tmp_path / "pu.png"), *common)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "u.1002.png").exists()
    udim = _within(r.stderr)
    r = _cli(f"{MESHES}/torus.obj", "--out", str(tmp_path / "one.png"),
             "--preview", str(tmp_path / "p1.png"), *common)
    assert r.returncode == 0, r.stderr
    assert abs(udim - _within(r.stderr)) < 5 and udim > 30
    # the files: the UV mesh and the texture pattern its MTL names
    r = _cli("preview", str(tmp_path / "u.obj"), str(tmp_path / "u.<UDIM>.png"), "--out",
             str(tmp_path / "again.png"), "--preview-size", "128x96", "--preview-compare")
    assert r.returncode == 0, r.stderr
    assert _within(r.stderr) == udim


def test_contact_sheet_draws_a_udim_job_from_its_tiles(tmp_path):
    (tmp_path / "jobs.toml").write_text(
        f'[[job]]\nmesh = "{MESHES}/torus.obj"\nout = "t.png"\nudim = true\n'
        f'texel_density = 30\nresolution = 128\n')
    r = _cli("batch", str(tmp_path / "jobs.toml"), "--contact-sheet", str(tmp_path / "s.png"),
             "--preview-size", "64x48", "--json")
    assert r.returncode == 0, r.stderr
    sheet = json.loads(r.stdout)["contact_sheet"]
    assert sheet["jobs"] == 1 and not sheet.get("missing"), sheet
    assert (tmp_path / "t.1002.png").exists()


@pytest.mark.parametrize("mesh_out", ["s.obj", pytest.param("s.glb", marks=pytest.mark.slow),
                                      "s.usda", pytest.param("s.usdz", marks=pytest.mark.slow)])
def test_bake_preview_finds_the_texture_the_uv_mesh_names(tmp_path, mesh_out):
    # no TEXTURE: the OBJ's MTL map_Kd, the GLB's embedded image, the USD
    # layer's texture file, the texture a .usdz packages; drawn as the
    # bake's own preview drew it (GLB: its 8-bit PNG copy)
    if mesh_out.startswith("s.usd"):
        pytest.importorskip("pxr")
    own = tmp_path / "own.png"
    r = _cli(f"{MESHES}/sphere.obj", "--out", str(tmp_path / "s.exr"), "--resolution", "128",
             "--mesh-out", str(tmp_path / mesh_out), "--preview", str(own),
             "--preview-size", "64x48")
    assert r.returncode == 0, r.stderr
    again = tmp_path / "again.png"
    r = _cli("preview", str(tmp_path / mesh_out), "--out", str(again), "--preview-size", "64x48")
    assert r.returncode == 0, r.stderr
    a, b = _read(own), _read(again)
    np.testing.assert_array_equal(a[..., 3], b[..., 3])
    assert agreement(a, b)[0] >= 0.99


def test_bake_preview_without_a_texture_to_find(tmp_path):
    # a mesh naming none: one line, exit 2, nothing written; the book's view needs none
    out = tmp_path / "p.png"
    r = _cli("preview", f"{MESHES}/sphere.obj", "--out", str(out))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "names no colour texture: give TEXTURE" in r.stderr and not out.exists()
    r = _cli("preview", f"{MESHES}/sphere.obj", "--out", str(out), "--preview-book")
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("kind", ["exr", "png", "tiled-exr"])
def test_a_texture_beyond_the_preview_side_is_box_filtered_as_read(tmp_path, kind):
    # read in bands and box-filtered in linear light by the smallest whole
    # factor that fits: the same as filtering the whole read (float32
    # rounding: 1e-6); edge texels repeated to fill the last blocks
    import OpenImageIO as oiio

    from baker.colour import linear_to_srgb, srgb_to_linear
    from baker.preview.draw import read_texture

    rng = np.random.default_rng(3)
    h, w, side = 150, 203, 40  # factor 6: 25 x 34 blocks, the last ones partial
    linear = rng.uniform(0.0, 1.0, (h, w, 4)).astype(np.float32)
    path = str(tmp_path / ("t.png" if kind == "png" else "t.exr"))
    spec = oiio.ImageSpec(w, h, 4, oiio.UINT8 if kind == "png" else oiio.HALF)
    if kind == "tiled-exr":
        spec.tile_width = spec.tile_height = 32
    buf = oiio.ImageBuf(spec)
    buf.set_pixels(oiio.ROI(), linear_to_srgb(linear) if kind == "png" else linear)
    assert buf.write(path), buf.geterror()
    full = read_texture(path)
    small = read_texture(path, side=side)
    f = -(-max(h, w) // side)
    oh, ow = -(-h // f), -(-w // f)
    lin = np.pad(srgb_to_linear(full.astype(np.float64)),
                 ((0, oh * f - h), (0, ow * f - w), (0, 0)), mode="edge")
    ref = linear_to_srgb(lin.reshape(oh, f, ow, f, 3).mean(axis=(1, 3)))
    assert small.shape == (oh, ow, 3)
    np.testing.assert_allclose(small, ref, atol=1e-5)


def test_a_mip_mapped_texture_is_read_at_its_first_level_that_fits(tmp_path):
    import OpenImageIO as oiio

    from baker.preview.draw import read_texture

    r = _cli(f"{MESHES}/torus.obj", "--out", str(tmp_path / "t.tx"), "--resolution", "256")
    assert r.returncode == 0, r.stderr
    assert read_texture(str(tmp_path / "t.tx")).shape == (256, 256, 3)
    assert read_texture(str(tmp_path / "t.tx"), side=100).shape == (64, 64, 3)
    inp = oiio.ImageInput.open(str(tmp_path / "t.tx"))
    assert inp.seek_subimage(0, 2)  # a MIP level, so the 64^2 above is level 2
    inp.close()


PATTERN_MATRIX = (1.5 * np.cos(0.5), -1.5 * np.sin(0.5), 0, 0.1,
                  1.5 * np.sin(0.5), 1.5 * np.cos(0.5), 0, 0, 0, 0, 1.5, 0, 0, 0, 0, 1)


@pytest.mark.parametrize("transform, least", [
    ({}, 0.65), ({"bricks_across": 4}, 0.75), ({"pattern_scale": 2.5}, 0.45),
    ({"pattern_matrix": ",".join(f"{v:.17g}" for v in PATTERN_MATRIX)}, 0.65)])
def test_book_view_reads_the_bakes_pattern_transform(device, transform, least):
    """Both views show the bricks the bake's pattern transform puts there:
    --bricks-across, --pattern-scale and --pattern-matrix change the book's
    view as they change the texture (the book's view ignored them: 0.46, 0.25
    and 0.33 of the torus' pixels agreed, against 0.72 without a transform)."""
    import baker

    r = baker.bake(f"{MESHES}/torus.obj", None, resolution=1024, aa="analytic", **transform)
    views = render_views(device, r.uvmesh, r.params, LOOK, ("texture", "book"), r.color)
    share, n = agreement(views["texture"], views["book"])
    assert n > 10_000 and share >= least, share


def _far_torus(shift):
    from types import SimpleNamespace

    from baker.io.mesh import load_mesh

    m = load_mesh(f"{MESHES}/torus.obj")
    return SimpleNamespace(positions=m.positions + np.asarray(shift, np.float64),
                           normals=m.normals, uvs=np.zeros((len(m.positions), 2)),
                           faces=m.faces)


def test_book_view_far_from_the_origin_keeps_its_bricks(device):
    """A torus moved by whole brick periods to about (1e6, -2e6, 1.5e6),
    framed by --frame auto: the book's view is the near torus' (float32 drew
    it plain red: the pattern read the absolute position)."""
    from baker.params import make_params

    params = make_params(frame="auto")
    near = render_views(device, _far_torus((0, 0, 0)), params, LOOK, ("book",), None)["book"]
    shift = (0.3 * 3333333, -0.3 * 6666667, 1.5e6)  # BrickSize.x, 2 BrickSize.y periods
    far = render_views(device, _far_torus(shift), params, LOOK, ("book",), None)["book"]
    share, n = agreement(near, far)
    assert n > 5_000 and share >= 0.99, share
    mortar = (near[..., 3] > 0) & (near[..., 1] > 2 * near[..., 0] / 3)
    assert mortar.sum() > 0.05 * n  # the near view shows mortar (so the far one does)


def test_compare_after_a_texel_lit_bake_says_the_light_differs(tmp_path):
    """--preview-compare after --lighting texel: the book's view lights per
    vertex, so the report says what differs (stderr and --json)."""
    for lighting in ("texel", "vertex"):
        r = _cli(f"{MESHES}/sphere.obj", "--out", str(tmp_path / "s.png"), "--resolution",
                 "128", "--lighting", lighting, "--preview", str(tmp_path / "p.png"),
                 "--preview-size", "64", "--preview-compare", "--json", "--no-mesh-out")
        assert r.returncode == 0, r.stderr
        differs = json.loads(r.stdout)["preview"].get("differs")
        if lighting == "texel":
            assert "per texel" in differs and "per vertex" in differs
        else:
            assert differs is None
