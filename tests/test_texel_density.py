"""--texel-density (baker/unwrap/density.py): the square side follows from the
packed charts (a multiple of 4), the density reached is reported and
recorded in the EXR header; too dense is refused up front.  A 1,152-face
torus, margin 2, sides of ~100 texels."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

import baker
from baker.errors import BakeInputError
from baker.io.mesh import build_mesh
from baker.params import make_params
from baker.samples import torus
from baker.unwrap.density import MAX_SIDE, SIDE_STEP, round_side

MESHES = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "meshes")


@pytest.fixture(scope="module")
def donut():
    p, n, f = torus(32, 18)
    return build_mesh(p, f, n)


def test_round_side():
    assert [round_side(s) for s in (0.5, 4, 4.01, 101)] == [4, 4, 8, 104]


def test_density_decides_the_resolution(donut, tmp_path):
    import OpenImageIO as oiio

    out = tmp_path / "t.exr"
    r = baker.bake(donut, out, texel_density=30, margin=2, uv="unwrap", mesh_out="")
    side = r.resolution[0]
    assert r.resolution == (side, side) and side % SIDE_STEP == 0 and 40 < side < 400
    rep = r.summary()["unwrap"]
    assert rep["texel_density_requested"] == 30 and rep["resolution"] == [side, side]
    assert rep["texel_density"] >= 30 * 0.98  # area-weighted mean of what the pack reached
    spec = oiio.ImageInput.open(str(out)).spec()
    assert (spec.width, spec.height) == (side, side)
    head = json.loads(spec.getattribute("baker:params"))
    assert head["texel_density"] == 30 and head["resolution"] == [side, side]
    assert head["texel_density_reached"] == pytest.approx(rep["texel_density"])
    # deterministic, and a denser request gives a larger side
    again = baker.bake(donut, None, texel_density=30, margin=2, uv="unwrap")
    assert again.resolution == r.resolution
    assert baker.bake(donut, None, texel_density=60, margin=2, uv="unwrap").resolution[0] > side


def test_density_and_resolution_refused_together():
    with pytest.raises(BakeInputError, match="not both"):
        make_params(texel_density=10, resolution=256)
    with pytest.raises(BakeInputError, match="positive"):
        make_params(texel_density=-1)


def test_too_dense_refused_up_front(tmp_path):
    out = tmp_path / "t.exr"
    r = subprocess.run([sys.executable, "-m", "baker.cli", os.path.join(MESHES, "torus.obj"),
                        "--out", str(out), "--texel-density", "1e6", "--no-cache"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert f"at most {MAX_SIDE}" in r.stderr and "texels a side" in r.stderr
    assert list(tmp_path.iterdir()) == []
