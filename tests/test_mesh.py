"""Mesh intake: formats, scenes, the file's normals, repairs."""

import os

import numpy as np
import pytest
import trimesh
from conftest import SHARED_MESHES

from baker.errors import BakeInputError
from baker.io.mesh import build_mesh, load_mesh

CUBE_OBJ = """\
v -1 -1 -1
v 1 -1 -1
v 1 1 -1
v -1 1 -1
v -1 -1 1
v 1 -1 1
v 1 1 1
v -1 1 1
vn 0 0 -1
vn 0 0 1
vn 0 -1 0
vn 0 1 0
vn -1 0 0
vn 1 0 0
f 1//1 3//1 2//1
f 1//1 4//1 3//1
f 5//2 6//2 7//2
f 5//2 7//2 8//2
f 1//3 2//3 6//3
f 1//3 6//3 5//3
f 4//4 8//4 7//4
f 4//4 7//4 3//4
f 1//5 5//5 8//5
f 1//5 8//5 4//5
f 2//6 3//6 7//6
f 2//6 7//6 6//6
"""


def test_obj_hard_edge_normals_are_kept(tmp_path):
    p = tmp_path / "cube.obj"
    p.write_text(CUBE_OBJ)
    m = load_mesh(str(p))
    assert m.normals_from_file
    tri = m.positions[m.faces]
    face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    face_n /= np.linalg.norm(face_n, axis=1, keepdims=True)
    # every corner carries its face's normal (hard edges), not a smooth average
    for k in range(3):
        np.testing.assert_allclose(m.normals[m.faces[:, k]], face_n, atol=1e-12)


def test_missing_normals_are_computed_smooth_across_uv_seams(tmp_path):
    p = tmp_path / "quad.obj"
    # two triangles that share an edge but not vertices (a UV seam)
    p.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0.5\nv 1 1 0.5\nv 1 0 0\nv 2 1 0\n"
                 "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0\nvt 1 0.5\n"
                 "f 1/1 2/2 3/3\nf 5/5 6/6 4/4\n")
    m = load_mesh(str(p))
    assert not m.normals_from_file
    # split copies of one position get one normal
    np.testing.assert_allclose(m.normals[1], m.normals[4], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(m.normals, axis=1), 1.0)


def test_quads_are_triangulated_and_uvs_kept(tmp_path):
    p = tmp_path / "quad.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                 "f 1/1 2/2 3/3 4/4\n")
    m = load_mesh(str(p))
    assert m.faces.shape == (2, 3) and m.uvs is not None


def test_scene_is_flattened_with_node_transforms(tmp_path):
    box = trimesh.creation.box()
    scene = trimesh.Scene()
    t1 = trimesh.transformations.translation_matrix([10, 0, 0])
    t2 = trimesh.transformations.rotation_matrix(np.pi / 2, [0, 0, 1])
    scene.add_geometry(box, node_name="a", transform=t1)
    scene.add_geometry(box, node_name="b", transform=t2)
    p = tmp_path / "scene.glb"
    scene.export(str(p))
    m = load_mesh(str(p))
    assert m.faces.shape[0] == 24
    assert np.isclose(m.positions[:, 0].max(), 10.5)
    # normals rotate with their instance and stay unit length
    np.testing.assert_allclose(np.linalg.norm(m.normals, axis=1), 1.0, atol=1e-6)


@pytest.mark.parametrize("ext", ["ply", "stl", "off", "glb"])
def test_other_formats_load(tmp_path, ext):
    p = tmp_path / f"ico.{ext}"
    trimesh.creation.icosphere(1).export(str(p))
    m = load_mesh(str(p))
    assert m.faces.shape[0] == 80
    assert np.isfinite(m.normals).all()


def test_degenerate_triangles_dropped_and_counted():
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0.0]])
    faces = np.array([[0, 1, 2], [0, 1, 3], [1, 1, 2]])  # collinear, repeated index
    m = build_mesh(pos, faces)
    assert m.faces.shape[0] == 1 and m.dropped_degenerate == 2
    assert any("degenerate" in w for w in m.warnings)


def test_nan_coordinates_rejected():
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, np.nan, 0]])
    with pytest.raises(BakeInputError, match="NaN"):
        build_mesh(pos, np.array([[0, 1, 2]]))


@pytest.mark.skipif(not os.path.isdir(SHARED_MESHES), reason="../shared/meshes not present")
def test_shared_fandisk_keeps_its_normals():
    m = load_mesh(os.path.join(SHARED_MESHES, "fandisk.obj"))
    assert m.normals_from_file


def test_row_grouping_matches_numpy_unique():
    """The hashed grouping of rows (merge_duplicates, smooth_normals) and the
    packed face keys (drop_duplicate_faces) give np.unique's answers: the
    same groups, -0.0 equal to 0.0, first rows in file order."""
    from baker.io.mesh import _first_of_rows, _groups_of_rows, used_vertices

    rng = np.random.default_rng(1)
    for t in range(200):
        n, k = int(rng.integers(1, 60)), int(rng.integers(1, 9))
        key = rng.integers(-2, 3, (n, k)) * rng.choice([1.0, 0.5], (n, k))
        key[rng.random((n, k)) < 0.1] *= -0.0
        if t % 7 == 0:
            key = rng.random((n, k))
        if t % 11 == 0:
            key[0, 0] = np.inf
        first, inverse = _groups_of_rows(key)
        _, first0, inverse0 = np.unique(key, axis=0, return_index=True, return_inverse=True)
        inverse0 = inverse0.reshape(-1)
        assert np.array_equal(first, np.sort(first0))
        assert np.array_equal(first[inverse], first0[inverse0])  # same groups
        faces = rng.integers(0, 5, (n, 3))
        assert np.array_equal(_first_of_rows(faces), np.unique(faces, axis=0,
                                                               return_index=True)[1])
        assert np.array_equal(used_vertices(faces, 5), np.unique(faces))


def test_mesh_with_seams_and_repeats_loads_as_before():
    """Duplicate vertices, a repeated face and UV seams: merged and dropped
    as np.unique's sort did it."""
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 0], [-0.0, 0, 0]], float)
    uv = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [1, 0], [0.5, 0]], float)
    f = np.array([[0, 1, 2], [1, 3, 2], [4, 3, 2], [1, 2, 0], [5, 1, 2]])
    m = build_mesh(p, f, uvs=uv)
    assert np.array_equal(m.faces, [[0, 1, 2], [1, 3, 2], [4, 1, 2]])
    assert m.positions.shape == (5, 3)
    assert np.allclose(m.normals, [0, 0, 1])


def _face_normals(md):
    t = md.positions[md.faces]
    n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


@pytest.mark.parametrize("ext", [".glb", ".gltf"])
def test_gltf_without_normals_gets_flat_normals(tmp_path, ext):
    """glTF 2.0: a primitive without NORMAL is shaded with flat normals. A box
    (shared corners, no normals) then has every vertex's normal equal to the
    normal of each face using it, and the face toward the book's light is lit
    as a flat face (the smooth normals lit it like a sphere)."""
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    path = tmp_path / f"box{ext}"
    box.export(path, include_normals=False)
    md = load_mesh(path)
    assert np.allclose(md.normals[md.faces], _face_normals(md)[:, None], atol=1e-12)
    assert md.positions.shape[0] == 24  # each side on its own 4 corners
    assert any("flat" in w and "glTF" in w for w in md.warnings)
    # OBJ, PLY, STL and OFF without normals keep their smooth normals
    box.export(tmp_path / "box.off")
    smooth = load_mesh(tmp_path / "box.off")
    assert smooth.positions.shape[0] == 8
    assert not np.allclose(np.abs(smooth.normals), 1.0)
    # a glTF with its own normals keeps them (no note)
    box.export(tmp_path / f"n{ext}", include_normals=True)
    kept = load_mesh(tmp_path / f"n{ext}")
    assert not any("flat" in w for w in kept.warnings)
    assert kept.normals_from_file


def test_an_obj_face_line_with_fewer_than_3_vertices_is_skipped_with_a_note(tmp_path):
    path = tmp_path / "m.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2\nf 1 2 3\nf 1 3 4\n")
    md = load_mesh(str(path))
    assert md.n_faces == 2
    assert any("1 face line(s) of m.obj name fewer than 3 vertices" in w for w in md.warnings)
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")  # a quad: no note
    assert not any("face line" in w for w in load_mesh(str(path)).warnings)
