"""The NumPy readers of plain OBJ and binary PLY files (baker/io/plain.py)
give the mesh trimesh gives, bit for bit, and hand every other file to
trimesh; and the NumPy stand-ins for scipy and trimesh on the cold path
(connected components, the window maximum of the skyline, the icosahedron
of the projection's directions) answer as what they replace."""

from __future__ import annotations

import glob
import os
import warnings
from unittest import mock

import numpy as np
import pytest
import trimesh

from baker.errors import BakeInputError
from baker.io import mesh as mesh_io
from baker.io.mesh import load_mesh
from baker.io.plain import read_plain_obj, read_plain_ply, read_plain_stl

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(os.path.dirname(ROOT), "shared", "meshes")


def _by_trimesh(path):
    """load_mesh's answer with the plain readers off: trimesh's reading."""
    with warnings.catch_warnings(), mock.patch.object(mesh_io, "_read_plain", lambda *a: None):
        warnings.simplefilter("ignore")
        return load_mesh(path)


def _same(a, b):
    for name in ("positions", "faces", "normals"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert np.array_equal(x, y), name
    assert (a.uvs is None) == (b.uvs is None)
    assert a.warnings == b.warnings
    assert a.normals_from_file == b.normals_from_file
    assert a.dropped_degenerate == b.dropped_degenerate


def _reads_as_trimesh(path) -> bool:
    """load_mesh gives trimesh's mesh, or refuses the file with the error
    trimesh's reading gives; True when it was refused."""
    try:
        expected = _by_trimesh(path)
    except BakeInputError as exc:
        with pytest.raises(BakeInputError) as got:
            load_mesh(path)
        assert str(got.value) == str(exc)
        return True
    _same(load_mesh(path), expected)
    return False


def _files(folder, exts):
    return sorted(p for e in exts for p in glob.glob(os.path.join(folder, f"*{e}")))


@pytest.mark.parametrize("path", _files(os.path.join(ROOT, "meshes"), (".obj",)))
def test_bundled_meshes_load_as_trimesh_loads_them(path):
    assert read_plain_obj(path) is not None
    _same(load_mesh(path), _by_trimesh(path))


@pytest.mark.skipif(not os.path.isdir(SHARED), reason="../shared/meshes is absent")
def test_shared_meshes_load_as_trimesh_loads_them():
    files = _files(SHARED, (".obj", ".ply", ".stl"))
    readers = {".obj": read_plain_obj, ".ply": read_plain_ply, ".stl": read_plain_stl}
    plain = 0
    for path in files:
        plain += readers[os.path.splitext(path)[1]](path) is not None
        _same(load_mesh(path), _by_trimesh(path))
    assert plain >= 10  # the skull, the bunny, the capsule, spot, cycloidal, the teapot, ...


def _surface(n=12):
    """A bumpy open grid: positions (V, 3) float64 with awkward digits, faces (F, 3)."""
    rng = np.random.default_rng(5)
    u, v = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float))
    pos = np.stack([u.ravel() * 0.137, v.ravel() * 0.291, rng.normal(size=n * n) * 1e-3], 1)
    q = (np.arange(n - 1)[None, :] + n * np.arange(n - 1)[:, None]).ravel()
    faces = np.concatenate([np.stack([q, q + 1, q + n + 1], 1), np.stack([q, q + n + 1, q + n], 1)])
    return pos, faces


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    return str(path)


def _obj_lines(pos, faces, fmt="{:.9g}"):
    v = [f"v {fmt.format(x)} {fmt.format(y)} {fmt.format(z)}" for x, y, z in pos]
    f = [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    return v, f


@pytest.mark.parametrize("variant", ["plain", "crlf", "tabs", "no-final-newline", "exponents",
                                     "comments-and-s", "unused-and-duplicate-vertices",
                                     "interleaved", "degenerate-and-duplicate-faces"])
def test_plain_obj_variants_read_by_numpy_as_trimesh_reads_them(tmp_path, variant):
    pos, faces = _surface()
    v, f = _obj_lines(pos, faces, "{:.6e}" if variant == "exponents" else "{:.9g}")
    if variant == "unused-and-duplicate-vertices":
        v = v + ["v 9 9 9", v[3][:]]  # an unused vertex, then a copy of vertex 4 ...
        f = f + [f"f {len(v)} 5 6"]  # ... that a face uses
    if variant == "degenerate-and-duplicate-faces":
        f = f + [f[0], "f 1 1 2", "f 1 2 3"]
    if variant == "interleaved":
        lines = [x for pair in zip(v, f, strict=False) for x in pair] + v[len(f):] + f[len(v):]
    elif variant == "comments-and-s":
        lines = ["# made by hand", "s off", *v[:5], "", "# more", *v[5:], "s 1", *f]
    else:
        lines = v + f
    if variant == "tabs":
        lines = [x[:2] + x[2:].replace(" ", "\t ") for x in lines]
    sep = "\r\n" if variant == "crlf" else "\n"
    text = sep.join(lines) + ("" if variant == "no-final-newline" else sep)
    path = _write(tmp_path, "m.obj", text)
    assert read_plain_obj(path) is not None
    _same(load_mesh(path), _by_trimesh(path))


@pytest.mark.parametrize("extra", [
    "o thing", "g group", "usemtl brick", "mtllib m.mtl", "f -1 -2 -3",
    "f 1/1 2/2 3/3", "f 5", "v nan 0 0", "v 1 2 3 4", "l 1 2", "f 1 2 99999", "  v 1 2 3",
    "v\t1 2 3",
])
def test_any_other_obj_goes_to_trimesh(tmp_path, extra):
    pos, faces = _surface(4)
    v, f = _obj_lines(pos, faces)
    path = _write(tmp_path, "m.obj", "\n".join(v + f + [extra]) + "\n")
    assert read_plain_obj(path) is None
    _reads_as_trimesh(path)


@pytest.mark.parametrize("form", ["a/b", "a/b/c", "a//c", "a+unused-vt-vn"])
@pytest.mark.parametrize("header", [False, True])
def test_textured_obj_read_by_numpy_as_trimesh_reads_it(tmp_path, form, header):
    """UVs and normals with seams (one position, several UVs or normals),
    corners in trimesh's order."""
    pos, faces = _surface(9)
    rng = np.random.default_rng(7)
    nt = len(pos) + 5
    uv = rng.random((nt, 2))
    nrm = rng.normal(size=(nt, 3))
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    # a seam: the faces of the upper half take other UV / normal rows
    tex = faces.copy()
    tex[len(faces) // 2:] = (tex[len(faces) // 2:] + 3) % nt
    v, _ = _obj_lines(pos, faces)
    lines = ["# exported", "mtllib m.mtl", "o thing", *v]
    if not header:
        lines = lines[:1] + lines[3:]
    lines += [f"vt {a:.7f} {b:.7f}" for a, b in uv]
    lines += [f"vn {a:.7f} {b:.7f} {c:.7f}" for a, b, c in nrm]
    if header:
        lines += ["usemtl brick", "s 1"]
    for fv, ft in zip(faces + 1, tex + 1, strict=True):
        if form == "a/b":
            lines.append("f " + " ".join(f"{x}/{y}" for x, y in zip(fv, ft, strict=True)))
        elif form == "a/b/c":
            lines.append("f " + " ".join(f"{x}/{y}/{y}" for x, y in zip(fv, ft, strict=True)))
        elif form == "a//c":
            lines.append("f " + " ".join(f"{x}//{y}" for x, y in zip(fv, ft, strict=True)))
        else:
            lines.append("f " + " ".join(str(x) for x in fv))
    path = _write(tmp_path, "m.obj", "\n".join(lines) + "\n")
    got = read_plain_obj(path)
    assert got is not None
    assert (got[3] is not None) == (form in ("a/b", "a/b/c"))
    assert (got[2] is not None) == (form in ("a//c", "a/b/c"))
    _same(load_mesh(path), _by_trimesh(path))


def _quad_surface(n=9):
    """A bumpy open grid of quads: positions (V, 3) float64, quads (Q, 4)."""
    pos, _ = _surface(n)
    q = (np.arange(n - 1)[None, :] + n * np.arange(n - 1)[:, None]).ravel()
    return pos, np.stack([q, q + 1, q + n + 1, q + n], 1)


@pytest.mark.parametrize("form", ["a", "a/b", "a/b/c", "a//c"])
@pytest.mark.parametrize("layout", ["quads", "mixed", "pentagons"])
def test_polygon_obj_read_by_numpy_as_trimesh_reads_it(tmp_path, form, layout):
    """Quads (Blender's OBJ export) and polygons: all quads as trimesh's
    vectorized reader shapes them (unmerged as quads, then every quad's
    (0, 1, 2) and then every quad's (2, 3, 0)), lines of mixed counts as its
    fallback (each line split in place, a larger polygon as a fan);
    UVs and normals with a seam.  Lines all of five corners (trimesh's
    own polygon split) go to trimesh."""
    pos, quads = _quad_surface()
    polys = [list(q) for q in quads]
    if layout == "mixed":  # every third quad as two triangles, one pentagon
        polys = [p for k, q in enumerate(polys)
                 for p in ([q[:3], [q[0], q[2], q[3]]] if k % 3 == 1 else [q])]
    rng = np.random.default_rng(3)
    nt = len(pos) + 4
    if layout in ("mixed", "pentagons"):  # pentagons of new vertices
        base = len(pos)
        ring = np.stack([np.cos(np.arange(5) * 1.2566), np.sin(np.arange(5) * 1.2566),
                         np.full(5, 0.5)], 1)
        pos = np.concatenate([pos, ring, ring + (3, 0, 0)])
        nt = len(pos) + 4
        five = [list(range(base, base + 5)), list(range(base + 5, base + 10))]
        polys = five if layout == "pentagons" else polys + five[:1]
    uv = rng.random((nt, 2))
    nrm = rng.normal(size=(nt, 3))
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    v, _ = _obj_lines(pos, [])
    lines = ["# exported", *v]
    lines += [f"vt {a:.7f} {b:.7f}" for a, b in uv]
    lines += [f"vn {a:.7f} {b:.7f} {c:.7f}" for a, b, c in nrm]
    for k, p in enumerate(polys):
        t = [(x + 2) % nt if k >= len(polys) // 2 else x for x in p]  # the seam
        if form == "a":
            corners = [f"{x + 1}" for x in p]
        elif form == "a/b":
            corners = [f"{x + 1}/{y + 1}" for x, y in zip(p, t, strict=True)]
        elif form == "a/b/c":
            corners = [f"{x + 1}/{y + 1}/{y + 1}" for x, y in zip(p, t, strict=True)]
        else:
            corners = [f"{x + 1}//{y + 1}" for x, y in zip(p, t, strict=True)]
        lines.append("f " + " ".join(corners))
    path = _write(tmp_path, "m.obj", "\n".join(lines) + "\n")
    got = read_plain_obj(path)
    if layout == "pentagons":
        assert got is None
        return
    assert got is not None
    a, b = load_mesh(path), _by_trimesh(path)
    _same(a, b)
    assert (a.uvs is None) == (form not in ("a/b", "a/b/c"))
    if a.uvs is not None:
        assert np.array_equal(a.uvs, b.uvs)


@pytest.mark.parametrize("face", ["f 1/1/1 2//2 3/3/3", "f 1/1 2/2 3", "f 1/ 2/ 3/",
                                  "f 1//1 2//2 3/3/3", "f 1/1/1 2/2/2 3/3/999"])
def test_mixed_or_broken_corners_go_to_trimesh(tmp_path, face):
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\nvn 0 0 1\n"
    path = _write(tmp_path, "m.obj", text + "vn 0 0 1\nf 1/1/1 2/2/2 3/3/3\n" + face + "\n")
    assert read_plain_obj(path) is None


def _stl(tri: np.ndarray, header: bytes = b"made by a test") -> bytes:
    """A binary STL of triangles (F, 3, 3), the header padded to 80 bytes."""
    rec = np.zeros(len(tri), [("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = tri
    rec["n"] = (0.0, 0.0, 1.0)
    rec["a"] = 7
    return header.ljust(80, b" ") + len(tri).to_bytes(4, "little") + rec.tobytes()


@pytest.mark.parametrize("variant", ["plain", "solid-header", "degenerate-and-shared",
                                     "nan", "ascii", "empty"])
def test_binary_stl_read_by_numpy_as_trimesh_reads_it(tmp_path, variant):
    """Every triangle on its own vertices, as trimesh gives them (the bake
    merges them after); a binary file whose header starts with "solid" is
    still binary (trimesh tries binary first, by the size); ASCII and empty
    files go to trimesh; a NaN corner is refused as trimesh's reading is."""
    pos, faces = _surface(6)
    tri = pos[faces]
    if variant == "degenerate-and-shared":
        tri = np.concatenate([tri, tri[:3], tri[:1, [0, 0, 1]]])
    if variant == "nan":
        tri = tri.copy()
        tri[2, 1, 0] = np.nan
    if variant == "ascii":
        path = _write(tmp_path, "m.stl", trimesh.exchange.stl.export_stl_ascii(
            trimesh.Trimesh(pos, faces, process=False)))
    elif variant == "empty":
        path = _write(tmp_path, "m.stl", _stl(tri[:0]))
    else:
        header = b"solid looks like ASCII" if variant == "solid-header" else b"test"
        path = _write(tmp_path, "m.stl", _stl(tri, header))
    got = read_plain_stl(path)
    assert (got is None) == (variant in ("ascii", "empty"))
    if _reads_as_trimesh(path):
        assert variant in ("nan", "empty")


def _ply(pos, faces, normals=None, order="<", quad=False, extra_face=False):
    names = ["x", "y", "z"] + (["nx", "ny", "nz"] if normals is not None else [])
    header = ["ply", f"format binary_{'little' if order == '<' else 'big'}_endian 1.0",
              "comment test", f"element vertex {len(pos)}"]
    header += [f"property float {n}" for n in names]
    header += [f"element face {len(faces)}", "property list uchar int vertex_indices"]
    if extra_face:
        header += ["property uchar red"]
    header += ["end_header"]
    cols = [pos] + ([normals] if normals is not None else [])
    verts = np.concatenate(cols, axis=1).astype(order + "f4").tobytes()
    fd = [("n", "u1"), ("i", order + "i4", 4 if quad else 3)] + ([("r", "u1")] if extra_face
                                                                   else [])
    rec = np.zeros(len(faces), fd)
    rec["n"] = 4 if quad else 3
    rec["i"] = np.concatenate([faces, faces[:, :1]], 1) if quad else faces
    return ("\n".join(header) + "\n").encode() + verts + rec.tobytes()


@pytest.mark.parametrize("order", ["<", ">"])
@pytest.mark.parametrize("with_normals", [False, True])
def test_binary_ply_read_by_numpy_as_trimesh_reads_it(tmp_path, order, with_normals):
    pos, faces = _surface()
    normals = None
    if with_normals:
        normals = np.tile([0.0, 0.6, 0.8], (len(pos), 1))
    path = _write(tmp_path, "m.ply", _ply(pos, faces, normals, order, extra_face=with_normals))
    got = read_plain_ply(path)
    assert got is not None and (got[2] is not None) == with_normals
    _same(load_mesh(path), _by_trimesh(path))


def test_other_ply_goes_to_trimesh(tmp_path):
    pos, faces = _surface(4)
    quads = _write(tmp_path, "q.ply", _ply(pos, faces, quad=True))
    cut = _write(tmp_path, "c.ply", _ply(pos, faces)[:-5])
    ascii_ = _write(tmp_path, "a.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                    "property float y\nproperty float z\nelement face 1\n"
                    "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
                    "3 0 1 2\n")
    for path in (quads, cut, ascii_):
        assert read_plain_ply(path) is None
    _same(load_mesh(ascii_), _by_trimesh(ascii_))


def test_connected_components_number_as_scipy_does(monkeypatch):
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components as scipy_cc

    from baker.unwrap import graph

    rng = np.random.default_rng(3)
    for big in (False, True):
        if big:  # the scipy path, taken by graphs of many edges
            monkeypatch.setattr(graph, "SCIPY_EDGES", 0)
        for _ in range(100):
            n = int(rng.integers(1, 300))
            e = int(rng.integers(0, 2 * n))
            a, b = rng.integers(0, n, e), rng.integers(0, n, e)
            want = scipy_cc(coo_matrix((np.ones(e), (a, b)), shape=(n, n)), directed=False)[1]
            got = graph.connected_components(n, a, b)
            assert got.dtype == np.int64 and np.array_equal(got, want)


def test_window_max_is_the_max_over_each_window():
    from baker.unwrap.layouts import _window_max

    rng = np.random.default_rng(4)
    for _ in range(300):
        n = int(rng.integers(1, 200))
        k = int(rng.integers(1, n + 1))
        t = rng.integers(0, 40, n).astype(np.int64)
        want = np.array([t[x:x + k].max() for x in range(n - k + 1)])
        assert np.array_equal(_window_max(t, k), want)


def test_projection_directions_are_trimesh_icosahedron():
    from baker.unwrap.project import directions

    ico = np.asarray(trimesh.creation.icosphere(subdivisions=0).vertices)
    assert np.array_equal(directions(0), ico)
