"""The book's Figure 6.4 sample objects: a flat polygon, a sphere, a torus.

Generated (not loaded) so the package needs no data files; meshes/*.obj in
the checkout are these, written by scripts/make_meshes.py.  Each function
returns positions (V, 3) float64, unit normals (V, 3) float64 and
counter-clockwise faces (F, 3) int64.
"""

from __future__ import annotations

import numpy as np

from .io.mesh import MeshData, build_mesh


def grid_faces(nu: int, nv: int, wrap_u: bool, wrap_v: bool) -> np.ndarray:
    """Two CCW triangles per cell of an (nu+1) x (nv+1) (or wrapped) vertex grid."""
    cols = nu if wrap_u else nu + 1
    faces = []
    for j in range(nv):
        for i in range(nu):
            i1 = (i + 1) % cols if wrap_u else i + 1
            j1 = (j + 1) % (nv if wrap_v else nv + 1) if wrap_v else j + 1
            a, b = j * cols + i, j * cols + i1
            c, d = j1 * cols + i1, j1 * cols + i
            faces += [(a, b, c), (a, c, d)]
    return np.array(faces, dtype=np.int64)


def plane(n: int = 8, size: float = 2.0):
    t = np.linspace(-size / 2, size / 2, n + 1)
    x, y = np.meshgrid(t, t)
    pos = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    nrm = np.tile([0.0, 0.0, 1.0], (pos.shape[0], 1))
    return pos, nrm, grid_faces(n, n, False, False)


def sphere(nu: int = 64, nv: int = 32, r: float = 1.0):
    # latitude rings without the poles, then two pole vertices and caps
    theta = np.linspace(0, np.pi, nv + 1)[1:-1]
    phi = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    nrm = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1)
    nrm = nrm.reshape(-1, 3)
    nrm = np.vstack([nrm, [[0, 0, 1.0]], [[0, 0, -1.0]]])
    rings = nv - 1
    faces = []
    for j in range(rings - 1):
        for i in range(nu):
            a, b = j * nu + i, j * nu + (i + 1) % nu
            c, d = (j + 1) * nu + (i + 1) % nu, (j + 1) * nu + i
            faces += [(a, d, c), (a, c, b)]
    top, bottom = rings * nu, rings * nu + 1
    for i in range(nu):
        faces.append((top, i, (i + 1) % nu))
        last = (rings - 1) * nu
        faces.append((bottom, last + (i + 1) % nu, last + i))
    return nrm * r, nrm, np.array(faces, dtype=np.int64)


def torus(nu: int = 96, nv: int = 48, big: float = 1.0, small: float = 0.4):
    # hole facing the viewer (+z), as in Figure 6.4
    u = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    v = np.linspace(0, 2 * np.pi, nv, endpoint=False)
    vv, uu = np.meshgrid(v, u, indexing="ij")
    cx, cy = np.cos(uu), np.sin(uu)
    pos = np.stack([(big + small * np.cos(vv)) * cx, (big + small * np.cos(vv)) * cy,
                    small * np.sin(vv)], -1).reshape(-1, 3)
    nrm = np.stack([np.cos(vv) * cx, np.cos(vv) * cy, np.sin(vv)], -1).reshape(-1, 3)
    return pos, nrm, grid_faces(nu, nv, True, True)


SAMPLES = {"plane": plane, "sphere": sphere, "torus": torus}


def uv_cube(n: int = 4, size: float = 1.6, centre=(0.061, 0.033, 0.047)):
    """A cube of side `size` at `centre`, an n x n grid on each face (own
    vertices per face, so the normals are the faces'), with UVs laid out as
    a 3 x 2 atlas with gaps (+x, -x, +y / -y, +z, -z): positions, normals,
    faces, uvs (V, 2) float64.  The default centre keeps every face off the
    default brick joint planes."""
    t = np.linspace(-0.5, 0.5, n + 1)
    u, v = (g.ravel() for g in np.meshgrid(t, t))
    pos, nrm, uvs, faces = [], [], [], []
    for k, (axis, sign) in enumerate([(a, s) for a in range(3) for s in (1, -1)]):
        o1, o2 = [i for i in range(3) if i != axis]
        p = np.zeros((u.size, 3))
        p[:, axis] = 0.5 * sign
        p[:, o1], p[:, o2] = (u, v) if sign > 0 else (v, u)  # outward winding
        nm = np.zeros(3)
        nm[axis] = sign
        cell = np.array([k % 3, k // 3], float)
        pos.append(p * size + np.asarray(centre, np.float64))
        nrm.append(np.tile(nm, (u.size, 1)))
        uvs.append((np.stack([u, v], 1) + 0.5) * 0.3 + [0.02, 0.1] + cell * [0.33, 0.5])
        faces.append(grid_faces(n, n, False, False) + k * u.size)
    return (np.concatenate(pos), np.concatenate(nrm), np.concatenate(faces),
            np.concatenate(uvs))


def sample_mesh(name: str) -> MeshData:
    """One of SAMPLES as a validated MeshData (what loading meshes/NAME.obj gives,
    up to the files' 9-decimal rounding)."""
    pos, nrm, faces = SAMPLES[name]()
    return build_mesh(pos, faces, nrm, source=f"{name} (generated)")
