"""The bench's meshes and error measure, shared by `bake bench` (baker/bench/sweep.py)
and its comparison with Blender (baker/bench/blender.py)."""

from __future__ import annotations

import os

import numpy as np

from ..io.mesh import MeshData

ROTATED_DEG = 30.0


def mesh_dir() -> str:
    """The checkout's meshes/ folder; an installed package falls back to
    generating the same meshes (baker/samples.py) when it is absent."""
    here = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    return os.path.join(here, "meshes")


def load_bench_mesh(name: str, resolution: int, meshes: str) -> MeshData:
    """MeshData with UVs for bench mesh `name` at `resolution` (unwrapped once)."""
    from ..io.mesh import load_mesh
    from ..unwrap.atlas import unwrap

    base = "plane" if name == "plane-rotated" else name
    path = os.path.join(meshes, f"{base}.obj")
    if os.path.exists(path):
        md = load_mesh(path)
    else:  # an installed package without the checkout: the same meshes, generated
        from ..samples import sample_mesh

        md = sample_mesh(base)
    if name == "plane-rotated":
        xy = md.positions[:, :2]
        th = np.deg2rad(ROTATED_DEG)
        rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        uv = (xy - xy.mean(axis=0)) @ rot.T
        uv = uv / (np.abs(uv).max() * 2 / 0.94) + 0.5
        return MeshData(positions=md.positions, faces=md.faces, normals=md.normals, uvs=uv,
                        normals_from_file=True, source=name)
    # unwrap splits vertices along seams: the bench mesh is the unwrapped one
    um = unwrap(md, resolution, resolution, 8, 300.0, [])
    return MeshData(positions=um.positions, faces=um.faces, normals=um.normals, uvs=um.uvs,
                    normals_from_file=True, source=name)


def error_stats(color: np.ndarray, truth: np.ndarray, mask: np.ndarray) -> dict:
    """Errors of color (H, W, >=3) against truth (H, W, 3) on mask (H, W) bool,
    in 8-bit code values: max, p99.9 of per-texel max channel error, RMSE."""
    e = np.abs(color[mask][:, :3].astype(np.float64) - truth[mask]) * 255.0
    if e.size == 0:
        return {"max": 0.0, "p99_9": 0.0, "rmse": 0.0}
    per_texel = e.max(axis=1)
    return {
        "max": float(e.max()),
        "p99_9": float(np.percentile(per_texel, 99.9)),
        "rmse": float(np.sqrt(np.mean(e**2))),
    }


def pooled_point(rows: list[dict], metric: str, seconds) -> tuple[float, float, float]:
    """(summed seconds(row), pooled error, largest max) of rows of one method:
    pooled RMSE is texel-weighted over the rows, a pooled percentile
    (metric "p99_9") the texel-weighted mean of the rows'."""
    n = max(sum(r["texels"] for r in rows), 1)
    if metric == "rmse":
        err = float(np.sqrt(sum(r["error"]["rmse"] ** 2 * r["texels"] for r in rows) / n))
    else:
        err = sum(r["error"][metric] * r["texels"] for r in rows) / n
    return (sum(seconds(r) for r in rows), err, max(r["error"]["max"] for r in rows))
