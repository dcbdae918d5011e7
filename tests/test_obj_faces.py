"""The OBJ writer's face lines, made by NumPy (baker/io/mesh_writers.py
_face_rows), are byte for byte what Python's %d formatting writes."""

from __future__ import annotations

import io

import numpy as np
import pytest

from baker.io import mesh_writers


def _by_python(faces):
    buf = io.StringIO()
    mesh_writers._rows(buf, "f %d/%d/%d %d/%d/%d %d/%d/%d", np.repeat(faces, 3, axis=1))
    return buf.getvalue()


EDGES = np.array([1, 9, 10, 11, 99, 100, 101, 999, 1000, 99999, 100000, 9999999, 10000000,
                  999999999, 1000000000, 2**31 - 1, 2**32, 2**40])


@pytest.mark.parametrize("seed", range(6))
def test_face_lines_match_python_formatting(seed, monkeypatch):
    rng = np.random.default_rng(seed)
    monkeypatch.setattr(mesh_writers, "_FACE_BLOCK", 97)  # several blocks of unlike widths
    n = int(rng.integers(1, 2000))
    if seed % 2:
        faces = rng.choice(EDGES, (n, 3))  # every digit count, both integer paths
    else:
        faces = rng.integers(1, 10 ** int(rng.integers(1, 8)), (n, 3))
    buf = io.StringIO()
    mesh_writers._face_rows(buf, faces)
    assert buf.getvalue() == _by_python(faces)


def test_no_faces_no_lines():
    buf = io.StringIO()
    mesh_writers._face_rows(buf, np.zeros((0, 3), np.int64))
    assert buf.getvalue() == ""


def test_obj_text_of_a_loaded_mesh_is_one_object():
    """A loaded MeshData (its `scene` the raw nodes, a list) is written as the
    one object ``baked``, as bake bench writes its planes."""
    import os

    from baker.io.mesh import load_mesh

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    md = load_mesh(os.path.join(root, "meshes", "plane.obj"))
    md.uvs = np.zeros((md.positions.shape[0], 2))
    text = mesh_writers.obj_text(md, None)
    assert text.count("\no ") == 1 and "\no baked\n" in text
    assert text.count("\nf ") == md.n_faces
