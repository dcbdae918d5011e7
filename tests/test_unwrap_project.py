"""The projection charting prototype (baker/unwrap/project.py, issue 22)."""

import numpy as np
import trimesh

from baker.io.mesh import mesh_from_trimesh
from baker.reference.kernels import raster_coverage_count
from baker.unwrap.pack import pack_charts
from baker.unwrap.project import project_charts
from baker.unwrap.quality import mean_anisotropy


def test_projection_charts_pack_without_overlap_and_low_anisotropy():
    mesh = mesh_from_trimesh(trimesh.creation.torus(major_radius=1.0, minor_radius=0.4,
                                                    major_sections=64, minor_sections=32))
    charts = project_charts(mesh, 0, 60.0, 32)
    assert sorted(np.unique(charts.chart)) == list(range(charts.n_charts))
    assert charts.faces.shape == mesh.faces.shape
    # every chart vertex is its mesh vertex, projected
    assert np.array_equal(np.sort(np.unique(charts.vmapping)), np.arange(mesh.positions.shape[0]))
    packed = pack_charts(charts, 512, 512, 4)
    assert not (raster_coverage_count(packed.uvs, charts.faces, 512, 512) > 1).any()
    assert mean_anisotropy(packed.uvs, charts.faces, mesh.positions[charts.vmapping]) < 1.10
