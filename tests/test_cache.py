"""The geometry cache (baker/cache.py) and the stages report.

Meshes are small grids with their own UVs (--uv keep, so no xatlas run) or
one tiny unwrap; textures are 64-96 texels a side.
"""

import json
import os
import threading
import time

import numpy as np
import pytest
from scripts_meshes import grid_faces

import baker
from baker.cache import (
    Geometry,
    GeometryCache,
    default_cache_dir,
    file_digest,
    geometry_key,
    open_cache,
)
from baker.cli import main as cli_main
from baker.errors import BakeInputError
from baker.params import make_params

RES = 64


def write_grid_obj(path, n=4, scale=1.0, dz=0.0):
    """An n x n bumpy grid in [-1, 1]^2 * scale with UVs in [0.05, 0.95]^2."""
    t = np.linspace(-1, 1, n + 1)
    x, y = np.meshgrid(t, t)
    z = 0.1 * np.sin(3 * x) * np.cos(2 * y) + dz
    pos = np.stack([x.ravel() * scale, y.ravel() * scale, z.ravel()], 1)
    uv = (np.stack([x.ravel(), y.ravel()], 1) + 1) * 0.45 + 0.05
    faces = grid_faces(n, n, False, False) + 1
    with open(path, "w") as fh:
        fh.write("".join(f"v {a:.9f} {b:.9f} {c:.9f}\n" for a, b, c in pos))
        fh.write("".join(f"vt {a:.9f} {b:.9f}\n" for a, b in uv))
        fh.write("".join("vn 0 0 1\n" for _ in pos))
        fh.write("".join(f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}\n" for a, b, c in faces))
    return str(path)


@pytest.fixture
def grid(tmp_path):
    return write_grid_obj(tmp_path / "grid.obj")


def entries(cache_dir):
    """Names of the committed entries (their .npz records) in a cache folder."""
    folder = os.path.join(cache_dir, "geometry")
    names = sorted(os.listdir(folder)) if os.path.isdir(folder) else []
    assert not [n for n in names if ".tmp-" in n], names  # no temporary files left
    return [n for n in names if n.endswith(".npz")]


def test_warm_bake_skips_geometry_and_matches_cold(grid, tmp_path):
    cdir = str(tmp_path / "cache")
    cold = baker.bake(grid, resolution=RES, uv="keep", cache_dir=cdir)
    assert cold.stages["load"] == "ran" and cold.stages["raster"] == "ran"
    assert cold.cache["hit"] is False and cold.cache["stored"] is True
    assert len(entries(cdir)) == 1
    # new brick, colour and light parameters: geometry comes from the cache
    kw = dict(resolution=RES, uv="keep", brick_color="0.2,0.5,0.9", light_position="1,2,3",
              brick_size="0.2,0.1")
    warm = baker.bake(grid, cache_dir=cdir, **kw)
    for stage in ("load", "unwrap", "raster"):
        assert warm.stages[stage] == "cached"
    assert warm.cache["hit"] is True and warm.cache["stored"] is False
    assert warm.timings["load"] == warm.timings["unwrap"] == warm.timings["raster"] == 0.0
    # the cached bake is the bake: identical to one that computes everything
    fresh = baker.bake(grid, cache=False, **kw)
    assert fresh.cache == {"enabled": False} and fresh.stages["cache"] == "disabled"
    np.testing.assert_array_equal(warm.ids, fresh.ids)
    np.testing.assert_array_equal(warm.color, fresh.color)
    np.testing.assert_array_equal(warm.uvmesh.uvs, fresh.uvmesh.uvs)
    assert not np.array_equal(warm.color, cold.color)  # the new parameters did apply


def test_key_follows_content_resolution_and_margin(grid, tmp_path):
    p = make_params(resolution=RES, uv="keep")
    digest = "file:" + file_digest(grid)
    base = geometry_key(digest, p)
    assert geometry_key(digest, make_params(resolution=RES, uv="keep", brick_color="0,0,1",
                                            lighting="texel", specular=0)) == base
    for changed in (make_params(resolution=RES * 2, uv="keep"),
                    make_params(resolution=f"{RES}x{RES // 2}", uv="keep"),
                    make_params(resolution=RES, uv="keep", margin=3),
                    make_params(resolution=RES, uv="unwrap")):
        assert geometry_key(digest, changed) != base
    # same bytes elsewhere: same key; one changed byte: another key
    copy = tmp_path / "copy.obj"
    copy.write_bytes(open(grid, "rb").read())
    assert file_digest(copy) == file_digest(grid)
    other = write_grid_obj(tmp_path / "other.obj", dz=0.25)
    assert file_digest(other) != file_digest(grid)


def test_corrupt_entry_is_ignored_and_rebuilt(grid, tmp_path):
    cdir = str(tmp_path / "cache")
    ref = baker.bake(grid, resolution=RES, uv="keep", cache_dir=cdir)
    (name,) = entries(cdir)
    record = os.path.join(cdir, "geometry", name)
    ext_file = record[: -len(".npz")] + ".ext.npy"
    sizes = {p: os.path.getsize(p) for p in (record, ext_file)}
    damages = [(record, "truncate"), (record, "garbage"), (record, "flip"),
               (ext_file, "flip"), (ext_file, "truncate"), (ext_file, "delete")]
    for path, damage in damages:
        data = bytearray(open(path, "rb").read())
        if damage == "truncate":
            data = data[: len(data) // 2]
        elif damage == "flip":  # one bit of the payload: only a checksum can tell
            data[len(data) - 200] ^= 0x10
        else:
            data = b"not an npz at all"
        if damage == "delete":
            os.unlink(path)
        else:
            open(path, "wb").write(bytes(data))
        res = baker.bake(grid, resolution=RES, uv="keep", cache_dir=cdir)
        assert res.cache["corrupt_entry_ignored"] is True, (path, damage)
        assert res.cache["hit"] is False and res.stages["raster"] == "ran"
        assert res.cache["stored"] is True
        assert any("corrupt cache entry" in w for w in res.warnings)
        np.testing.assert_array_equal(res.color, ref.color)
        assert {p: os.path.getsize(p) for p in sizes} == sizes  # rebuilt whole
    again = baker.bake(grid, resolution=RES, uv="keep", cache_dir=cdir)
    assert again.cache["hit"] is True and again.cache["corrupt_entry_ignored"] is False
    np.testing.assert_array_equal(again.color, ref.color)


def test_entry_for_another_key_is_not_served(grid, tmp_path):
    cdir = str(tmp_path / "cache")
    baker.bake(grid, resolution=RES, uv="keep", cache_dir=cdir)
    (name,) = entries(cdir)
    # an entry copied under another key's name (e.g. by hand) does not match it
    other_key = geometry_key("file:" + "0" * 64, make_params(resolution=RES, uv="keep"))
    cache = GeometryCache(cdir)
    os.replace(os.path.join(cdir, "geometry", name), cache.path(other_key))
    assert cache.load(other_key, RES, RES) is None
    assert "corrupt" in cache.last_error


def test_concurrent_writers_leave_one_whole_entry(grid, tmp_path):
    cdir = str(tmp_path / "cache")
    res = baker.bake(grid, resolution=RES, uv="keep", cache=False)
    ext = res.ids.copy()
    key = "k" * 64
    caches = [GeometryCache(cdir) for _ in range(6)]
    errors = []

    def write(c):
        try:
            for _ in range(5):
                assert c.store(key, Geometry(res.uvmesh, ext, ["note"]))
                got = c.load(key, RES, RES)  # a reader never sees a partial entry
                assert got is not None
        except Exception as exc:  # noqa: BLE001
            errors.append(exc)

    threads = [threading.Thread(target=write, args=(c,)) for c in caches]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    assert entries(cdir) == [f"{key}.npz"]
    got = GeometryCache(cdir).load(key, RES, RES)
    np.testing.assert_array_equal(got.ext, ext)
    assert got.notes == ["note"]


def test_cli_cache_flags_and_stages_report(grid, tmp_path, capsys, monkeypatch):
    cdir = str(tmp_path / "c")
    out = str(tmp_path / "t.png")
    args = [grid, "--out", out, "--resolution", str(RES), "--uv", "keep", "--json"]
    assert cli_main(args + ["--no-cache", "--cache-dir", cdir]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["cache"] == {"enabled": False} and not os.path.exists(cdir)
    assert cli_main(args + ["--cache-dir", cdir]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["stages"]["raster"] == "ran" and rep["cache"]["stored"] is True
    assert cli_main(args + ["--cache-dir", cdir, "--brick-color", "0,0,1"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["stages"]["load"] == "cached" and rep["stages"]["shade"] == "ran"
    assert rep["cache"]["hit"] is True and rep["cache"]["dir"] == cdir
    assert "kernel_build_seconds" in rep
    # the CLI's default folder comes from the environment
    env_dir = str(tmp_path / "envcache")
    monkeypatch.setenv("BAKER_CACHE_DIR", env_dir)
    assert default_cache_dir() == env_dir
    assert cli_main(args) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["cache"]["dir"] == env_dir and len(entries(env_dir)) == 1
    monkeypatch.setenv("BAKER_NO_CACHE", "1")
    assert open_cache(True, cdir) is None


def test_default_cache_dir_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.delenv("BAKER_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert default_cache_dir() == os.path.join(str(tmp_path), "brick-baker")
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert default_cache_dir().endswith(os.path.join(".cache", "brick-baker"))
    # the Python API caches only when asked
    assert open_cache(None, None) is None
    assert open_cache(None, str(tmp_path)).root == str(tmp_path)
    assert open_cache(False, str(tmp_path)) is None


def test_unwrapped_mesh_is_cached_with_its_atlas(tmp_path):
    """A mesh without UVs: the xatlas unwrap itself is served from the cache."""
    from scripts_meshes import torus

    pos, nrm, faces = torus(24, 12)
    path = tmp_path / "torus.obj"
    with open(path, "w") as fh:
        fh.write("".join(f"v {a:.9f} {b:.9f} {c:.9f}\n" for a, b, c in pos))
        fh.write("".join(f"vn {a:.9f} {b:.9f} {c:.9f}\n" for a, b, c in nrm))
        fh.write("".join(f"f {a}//{a} {b}//{b} {c}//{c}\n" for a, b, c in faces + 1))
    cdir = str(tmp_path / "cache")
    cold = baker.bake(str(path), resolution=96, cache_dir=cdir)
    assert cold.stages["unwrap"] == "ran" and cold.uvmesh.source == "xatlas"
    warm = baker.bake(str(path), resolution=96, cache_dir=cdir, lighting="texel")
    assert warm.stages["unwrap"] == "cached" and warm.uvmesh.source == "xatlas"
    assert warm.uvmesh.charts == cold.uvmesh.charts
    np.testing.assert_array_equal(warm.uvmesh.faces, cold.uvmesh.faces)
    np.testing.assert_array_equal(warm.uvmesh.vmapping, cold.uvmesh.vmapping)
    np.testing.assert_array_equal(warm.ids, cold.ids)


def test_only_covered_and_gutter_texels_are_shaded(grid, device):
    """The shade kernel shades nothing where ext id == 0 (it writes zeros
    there): empty atlas space is left to the push-pull fill.  Shading into
    given arrays (``out=``, as a bake keeping its arrays does) gives the same,
    whatever they held."""
    from baker.io.mesh import load_mesh
    from baker.raster import rasterize
    from baker.reference.gutter import gutter_ids
    from baker.shade import Shader
    from baker.unwrap.atlas import keep_uvs

    params = make_params(resolution=RES, uv="keep", margin=2, lighting="none")
    uvm = keep_uvs(load_mesh(grid))
    ids = rasterize(device, uvm.uvs, uvm.faces, RES, RES)
    ext = gutter_ids(ids, params.margin)
    assert (ext == 0).any() and (ext < 0).any() and (ext > 0).any()
    color = Shader(device, uvm, RES, RES, params).tile(ext)["color"]
    assert np.all(color[ext == 0] == 0)
    assert np.all(color[ext != 0][:, :3].max(axis=1) > 0)
    params = make_params(resolution=RES, uv="keep", margin=2, outputs="color,light,normal")
    shader = Shader(device, uvm, RES, RES, params, ("light", "normal"))
    fresh = shader.tile(ext)
    dest = {"color": np.full((RES, RES, 4), np.nan, np.float32),
            "light": np.full((RES, RES), np.nan, np.float32),
            "normal": np.full((RES, RES, 3), np.nan, np.float32)}
    into = shader.tile(ext, out=dest)
    for k in dest:
        assert into[k] is dest[k]
        np.testing.assert_array_equal(into[k], fresh[k])
        assert np.all(into[k][ext == 0] == 0)


def test_fast_warm_path_helpers_match_the_plain_ones():
    """The warm path's faster OBJ formatting and push-pull give the results of
    the straightforward code (np.savetxt; a full-resolution select), bit for bit."""
    import io

    from baker.io.mesh_writers import _ROWS_PER_CALL, _rows
    from baker.reference.gutter import push_pull

    rng = np.random.default_rng(5)
    for fmt, arr in (("v %.17g %.17g %.17g", rng.normal(size=(50, 3)) * 1e5),
                     ("vt %.9f %.9f", rng.random((2 * _ROWS_PER_CALL + 3, 2))),
                     ("vt %.9f %.9f", rng.random((7, 2))),
                     ("f %d/%d/%d", rng.integers(1, 99, (9, 3))),
                     ("v %.17g %.17g %.17g", np.zeros((0, 3)))):
        a, b = io.StringIO(), io.StringIO()
        np.savetxt(a, arr, fmt=fmt)
        _rows(b, fmt, arr)
        assert a.getvalue() == b.getvalue()
    for h, w in ((64, 64), (33, 17), (1, 6)):
        known = rng.random((h, w)) < 0.5
        known[: h // 2] = False
        known.flat[0] = True
        color = rng.random((h, w, 3)).astype(np.float32)
        filled = push_pull(color.copy(), known)
        np.testing.assert_array_equal(filled[known], color[known])
        assert np.isfinite(filled).all()
        # an unknown texel gets a weighted mean of known colours: inside their range
        lo, hi = color[known].min(axis=0), color[known].max(axis=0)
        assert (filled[~known] >= lo - 1e-6).all() and (filled[~known] <= hi + 1e-6).all()
    for h, w in ((64, 64), (130, 66), (33, 17), (1, 6), (2, 1), (7, 2)):
        known = rng.random((h, w)) < rng.uniform(0.05, 0.9)
        known[: h // 2] = False
        known.flat[-1] = True
        rgba = rng.random((h, w, 4)).astype(np.float32)
        expect = _plain_push_pull(rgba[..., :3].copy(), known)
        got = rgba.copy()
        push_pull(got[..., :3], known)  # a strided view, as a bake passes it
        np.testing.assert_array_equal(got[..., :3], expect)
        np.testing.assert_array_equal(got[..., 3], rgba[..., 3])
    one = np.zeros((4, 4, 1), np.float32)
    mask = np.zeros((4, 4), bool)
    mask[0, 0] = True
    one[0, 0] = 0.75
    assert np.all(push_pull(one, mask) == 0.75)  # a single known texel fills all


def _plain_push_pull(color, known):
    """push_pull as first written: a masked full-resolution product, strided
    2x2 sums, and a gather/scatter of the unknown texels (the reference for
    the chunked, view-based one in baker/reference/gutter.py).  color (H, W, C) float32."""
    w = known.astype(np.float32)
    c = color * w[..., None]
    sums = []
    while True:
        h2, w2 = (c.shape[0] + 1) // 2, (c.shape[1] + 1) // 2
        if c.shape[0] % 2 or c.shape[1] % 2:
            c = np.pad(c, ((0, h2 * 2 - c.shape[0]), (0, w2 * 2 - c.shape[1]), (0, 0)))
            w = np.pad(w, ((0, h2 * 2 - w.shape[0]), (0, w2 * 2 - w.shape[1])))
        c = c[0::2, 0::2] + c[1::2, 0::2] + c[0::2, 1::2] + c[1::2, 1::2]
        w = w[0::2, 0::2] + w[1::2, 0::2] + w[0::2, 1::2] + w[1::2, 1::2]
        sums.append((c, w))
        if h2 == 1 and w2 == 1:
            break
    avg = sums[-1][0] / np.maximum(sums[-1][1], 1e-30)[..., None]
    for c, w in reversed(sums[:-1]):
        up = np.repeat(np.repeat(avg, 2, axis=0), 2, axis=1)[: c.shape[0], : c.shape[1]]
        avg = np.where((w > 0)[..., None], c / np.maximum(w, 1e-30)[..., None], up)
    rows, cols = np.nonzero(~known)
    color[rows, cols] = avg[rows >> 1, cols >> 1]
    return color


@pytest.mark.parametrize("half", [True, False])
def test_exr_blocks_on_the_encoder_thread_match_one_write(tmp_path, half):
    """An EXR band is converted and handed to the encoder thread in blocks of
    rows; the file holds exactly the values of a one-piece conversion (sRGB
    decode, then float32 or OpenImageIO's own rounding to half), also for a
    band that is not a whole number of blocks. Values beyond half's range are
    refused (they would be stored as inf)."""
    import OpenImageIO as oiio

    from baker.colour import srgb_to_linear
    from baker.io.files import Transaction
    from baker.io.textures import EXR_BLOCK_ROWS, write_texture

    h, w = 2 * EXR_BLOCK_ROWS + 37, 19
    rng = np.random.default_rng(3)
    color = rng.random((h, w, 4)).astype(np.float32)
    color[..., 3] = rng.random((h, w)) < 0.5
    aovs = {"mask": color[..., 3].copy(),
            "position": (rng.normal(size=(h, w, 3)) * 1e4).clip(-6e4, 6e4).astype(np.float32)}
    params = make_params(resolution=f"{w}x{h}", half=half)
    path = str(tmp_path / "blocks.exr")
    txn = Transaction()
    write_texture(txn, path, color, aovs, params, {"version": "t"})
    txn.commit()
    expect = np.concatenate([srgb_to_linear(color[..., :3]), color[..., 3:4],
                             aovs["mask"][..., None], aovs["position"]], axis=2)
    buf = oiio.ImageBuf(path)
    assert buf.spec().nchannels == 8
    got = buf.get_pixels(oiio.FLOAT)
    if half:  # OpenImageIO's float -> half of the one-piece float32 band
        ref = oiio.ImageBuf(oiio.ImageSpec(w, h, 8, oiio.HALF))
        ref.set_pixels(oiio.ROI(0, w, 0, h), expect)
        expect = ref.get_pixels(oiio.FLOAT)
    np.testing.assert_array_equal(got, expect)


@pytest.mark.parametrize("shape", [(64, 64), (37, 20), (1, 9), (5, 1), (1, 1), (130, 66)])
def test_device_push_pull_matches_its_numpy_twin(device, shape):
    """kernels/fill.cl against gutter.push_pull: the same sums in the same
    order, so the fill agrees to the rounding of one float32 division
    (stated tolerance: rtol 1e-6; PoCL's is exact); coverage and known texels
    are untouched; also with no known texel, or all of them."""
    from baker.fill import push_pull_device
    from baker.reference.gutter import push_pull

    rng = np.random.default_rng(sum(shape))
    for frac in (0.0, 0.03, 0.5, 1.0):
        color = rng.random(shape + (4,)).astype(np.float32)
        ext = np.where(rng.random(shape) < frac, rng.integers(-9, 10, shape), 0).astype(np.int32)
        if shape[0] > 2:
            ext[: shape[0] // 2] = 0  # a large unknown region: several pyramid levels
        color[ext == 0, :3] = 0  # as the shade kernel leaves them
        expect = color.copy()
        push_pull(expect[..., :3], ext != 0)
        got = push_pull_device(device, color, ext)
        np.testing.assert_allclose(got, expect, rtol=1e-6, atol=0)
        np.testing.assert_array_equal(got[ext != 0], color[ext != 0])
        np.testing.assert_array_equal(got[..., 3], color[..., 3])


@pytest.mark.parametrize("shape", [(64, 72), (33, 17), (2, 13), (130, 66)])
def test_device_push_pull_is_its_twin_bit_for_bit_with_signed_zeros(device, shape):
    """The fill's vector paths (kernels/fill.cl pp_reduce0, four level-1
    texels from 8 x 2 texels; pp_fill, four texels rewritten at once) add
    zero for an unknown texel instead of skipping it: the same sums, so on a
    device whose float division is correctly rounded (PoCL) the fill is the
    twin's bit for bit (tolerance 0), -0.0 colours and odd sizes included;
    known texels and coverage keep their own bits."""
    from baker.fill import push_pull_device
    from baker.reference.gutter import push_pull

    if "Portable Computing Language" not in device.name:
        pytest.skip("bit-exact division is PoCL's; other devices: the rtol test above")
    rng = np.random.default_rng(sum(shape) + 1)
    color = rng.standard_normal(shape + (4,)).astype(np.float32)
    color.reshape(-1)[rng.integers(0, color.size, color.size // 8)] = -0.0
    ext = np.where(rng.random(shape) < 0.5, rng.integers(-9, 10, shape), 0).astype(np.int32)
    color[ext == 0, :3] = 0
    expect = color.copy()
    push_pull(expect[..., :3], ext != 0)
    got = push_pull_device(device, color, ext)
    np.testing.assert_array_equal(got.view(np.uint32), expect.view(np.uint32))


def test_a_cache_folder_that_cannot_be_made_only_warns(grid, tmp_path, capsys):
    # under a regular file: no folder can be made there; the bake goes on
    # without its cache and says so (it was an internal error, exit 1)
    (tmp_path / "file").write_text("")
    out = str(tmp_path / "t.png")
    args = [grid, "--out", out, "--resolution", str(RES), "--json",
            "--cache-dir", str(tmp_path / "file" / "cache")]
    for uv in ("keep", "unwrap"):  # the geometry entry; the charts entry too
        assert cli_main([*args, "--uv", uv]) == 0
        rep = json.loads(capsys.readouterr().out)
        assert rep["cache"]["stored"] is False
        assert any("could not write the geometry cache" in w for w in rep["warnings"])
        assert os.path.getsize(out) > 0


def _entry_bytes(folder) -> dict:
    from baker.cache.size import entries

    return {e.key: e.size for e in entries(str(folder))}


def test_the_cache_evicts_the_least_recently_used_entries_beyond_its_cap(tmp_path):
    from baker import bake

    cache_dir = tmp_path / "cache"
    meshes = [write_grid_obj(tmp_path / f"m{i}.obj", n=3 + i) for i in range(4)]

    def run(i, cap=None):
        return bake(meshes[i], None, cache_dir=cache_dir, cache_max=cap, resolution=64,
                    uv="keep")

    run(0)
    (first,) = _entry_bytes(cache_dir / "geometry").values()
    cap = int(2.5 * first)  # room for two entries of this size
    run(1, cap)
    assert len(_entry_bytes(cache_dir / "geometry")) == 2
    time.sleep(0.05)  # (the entries' use is their record's mtime)
    assert run(0, cap).cache["hit"]  # a hit makes m0 the most recently used
    time.sleep(0.05)
    run(2, cap)  # evicts m1, the least recently used, not m0
    assert run(0, cap).cache["hit"]
    assert not run(1, "unlimited").cache["hit"]
    assert sum(_entry_bytes(cache_dir / "geometry").values()) > cap  # unlimited: kept all


def test_prune_removes_records_first_and_keeps_the_entry_just_written(tmp_path):
    from baker.cache.size import entries, prune

    for i, key in enumerate(["old", "mid", "new"]):
        for name in (f"{key}.npz", f"{key}.ext.npy"):
            (tmp_path / name).write_bytes(b"x" * 100)
            os.utime(tmp_path / name, (1000 + i, 1000 + i))
    (tmp_path / ".old.tmp-1-00000000.npz").write_bytes(b"x" * 1000)  # not an entry
    assert [e.key for e in entries(str(tmp_path))] == ["old", "mid", "new"]
    assert entries(str(tmp_path))[0].files[0].endswith("old.npz")  # the record first
    assert prune(str(tmp_path), 400) == (1, 200)
    assert sorted(os.listdir(tmp_path)) == [".old.tmp-1-00000000.npz", "mid.ext.npy",
                                            "mid.npz", "new.ext.npy", "new.npz"]
    assert prune(str(tmp_path), 10, keep="new") == (1, 200)
    assert prune(str(tmp_path), None) == (0, 0)
    assert {e.key for e in entries(str(tmp_path))} == {"new"}


def test_cache_max_sizes_and_the_environment(monkeypatch):
    from baker.cache.size import DEFAULT_MAX, cache_max, parse_size

    assert parse_size("500M") == 500 << 20 and parse_size("2G") == 2 << 30
    assert parse_size("1.5GiB") == int(1.5 * (1 << 30)) and parse_size("123") == 123
    assert parse_size("unlimited") is None
    for bad in ("12Q", "-1G", "0", ""):
        with pytest.raises(BakeInputError, match="cache-max"):
            parse_size(bad)
    monkeypatch.delenv("BAKER_CACHE_MAX", raising=False)
    assert cache_max() == DEFAULT_MAX
    monkeypatch.setenv("BAKER_CACHE_MAX", "300M")
    assert cache_max() == 300 << 20 and cache_max("1G") == 1 << 30


def test_bake_cache_info_and_prune(tmp_path, capsys):
    from baker import bake
    from baker.cli import main

    cache_dir = tmp_path / "cache"
    for i in range(2):
        bake(write_grid_obj(tmp_path / f"m{i}.obj", n=3 + i), None, cache_dir=cache_dir,
             resolution=32, uv="keep")
    assert main(["cache", "--cache-dir", str(cache_dir), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["entries"] == 2 and doc["bytes"] > 0 and doc["max_bytes"] == 2 << 30
    assert main(["cache", "--info", "--cache-dir", str(cache_dir)]) == 0
    assert "2 entries" in capsys.readouterr().err
    assert main(["cache", "--prune", "--cache-dir", str(cache_dir), "--cache-max", "1",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["pruned"]["entries"] == 2 and doc["entries"] == 0
    assert main(["cache", "--cache-max", "lots"]) == 2
