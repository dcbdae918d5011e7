"""Shared fixtures: the OpenCL device, generated meshes, image comparison.

Image comparison rule (one rule for every image test): a texel passes when
its display value is within 1/255 of the reference in every channel; a test
passes when at least 99.9 % of the compared texels pass.  Texels within a
small distance of a brick/mortar edge are excluded from comparisons where
a sample point's side of the edge is decided by rounding (stated per test).
On failure the result, reference and difference images are written under
tests/_failures/.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import settings
from patterns import checker  # tests/patterns: a pattern only the tests know

import baker.params  # noqa: F401  (the table first: the checker joins it as a late pattern)
from baker.patterns import register

# every test sees the checker registered, as a plug-in would be: the suite
# of tests/test_pattern_conformance.py runs on it as on the package's patterns
register(checker)

# CI runs the property tests on a fixed, reproducible set of examples (a red
# CI must mean a change broke something, not that a new example was drawn);
# locally every run draws new ones.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MESHES = os.path.join(ROOT, "meshes")
SHARED_MESHES = os.path.join(os.path.dirname(ROOT), "shared", "meshes")
FAILURES = os.path.join(ROOT, "tests", "_failures")
TOL = 1.0 / 255.0
PASS_FRACTION = 0.999


def shared_mesh(name: str) -> str:
    """The path of ../shared/meshes/NAME; the calling test skips if that file is absent."""
    path = os.path.join(SHARED_MESHES, name)
    if not os.path.isfile(path):
        pytest.skip(f"{path} not present")
    return path


@pytest.fixture(scope="session", autouse=True)
def _session_bake_cache(tmp_path_factory):
    """The CLI and `bake batch` cache geometry by default: keep the tests off
    the user's cache folder (session scope: before any module fixture bakes)."""
    old = os.environ.get("BAKER_CACHE_DIR")
    os.environ["BAKER_CACHE_DIR"] = str(tmp_path_factory.mktemp("baker-cache"))
    yield
    if old is None:
        os.environ.pop("BAKER_CACHE_DIR", None)
    else:
        os.environ["BAKER_CACHE_DIR"] = old


@pytest.fixture(scope="session")
def _session_binaries(tmp_path_factory):
    """One folder of kernel binaries (baker/device.py BinaryCache) for every
    test's cache folder: a kernel binary depends on the program only, never
    on a test's bakes, and each of the suite's CLI processes would build and
    store its programs again otherwise."""
    return str(tmp_path_factory.mktemp("kernel-binaries"))


@pytest.fixture(scope="session")
def _session_devices(tmp_path_factory):
    """One folder of the devices' build probes (baker/device.py
    device_builds) for every test's cache folder, for the same reason: a
    machine with several OpenCL devices would probe them in every process."""
    return str(tmp_path_factory.mktemp("device-probes"))


@pytest.fixture(autouse=True)
def _private_bake_cache(_session_bake_cache, _session_binaries, _session_devices,
                        tmp_path_factory, monkeypatch):
    """And each test its own folder, so no test reads an earlier test's
    entries (a test of the cold path must run it, and sets a cache folder
    of its own, with no binaries)."""
    folder = tmp_path_factory.mktemp("baker-cache")
    os.symlink(_session_binaries, folder / "binaries")
    os.symlink(_session_devices, folder / "devices")
    monkeypatch.setenv("BAKER_CACHE_DIR", str(folder))


RING_PIECE = 600  # faces per piece of ring_charts: the 4,608-face ring -> 8 pieces


@pytest.fixture(scope="module")
def ring():
    """A 4,608-face torus (the unwrap's and the pack's tests)."""
    from baker.io.mesh import build_mesh
    from baker.samples import torus

    p, n, f = torus(64, 36)
    return build_mesh(p, f, n)


@pytest.fixture(scope="module")
def ring_charts(ring):
    """The ring's charts, in pieces of RING_PIECE faces (44 charts)."""
    from baker.unwrap.charts import chart_mesh

    return chart_mesh(ring, piece_faces=RING_PIECE, jobs=2)


@pytest.fixture
def sigint_raises():
    """Python's own SIGINT handler (KeyboardInterrupt in the main thread)
    for a test that interrupts itself: a process started in the background
    of a non-interactive shell inherits SIGINT ignored, Python then installs
    no handler, and the bake keeps an ignored SIGINT ignored, as it should."""
    import signal

    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


@pytest.fixture(scope="session")
def device():
    from baker.device import get_device

    return get_device(None)


def plane_mesh(n: int = 4, size: float = 2.0, uv_transform=None, z: float = 0.0):
    """A flat n x n grid in z = `z` facing +z, with UVs = affine image of xy.

    uv_transform: (2, 3) affine map from (x, y, 1) to (u, v); default maps
    [-size/2, size/2]^2 onto [0.05, 0.95]^2."""
    from scripts_meshes import plane

    pos, nrm, faces = plane(n, size)
    pos[:, 2] = z
    if uv_transform is None:
        s = 0.9 / size
        uv_transform = np.array([[s, 0, 0.5], [0, s, 0.5]])
    uv = np.c_[pos[:, :2], np.ones(len(pos))] @ np.asarray(uv_transform).T
    return pos, nrm, faces, uv


def save_failure(name: str, result: np.ndarray, reference: np.ndarray) -> str:
    """Write result / reference / |difference| PNGs for a failed image test."""
    import OpenImageIO as oiio

    os.makedirs(FAILURES, exist_ok=True)
    diff = np.abs(result.astype(np.float64) - reference.astype(np.float64))
    diff = diff / max(diff.max(), 1e-12)
    for tag, img in (("result", result), ("reference", reference), ("diff", diff)):
        img = np.clip(np.asarray(img, np.float64), 0, 1)
        img = img[..., None] if img.ndim == 2 else img
        out = oiio.ImageBuf(np.ascontiguousarray((img * 255 + 0.5).astype(np.uint8)))
        out.write(os.path.join(FAILURES, f"{name}_{tag}.png"))
    return FAILURES


def assert_images_close(name, result, reference, valid=None, tol=TOL, fraction=PASS_FRACTION):
    """The one image rule (see module docstring). result/reference (H, W, C)."""
    result = np.asarray(result, np.float64)
    reference = np.asarray(reference, np.float64)
    err = np.abs(result - reference)
    err = err.max(axis=-1) if err.ndim == 3 else err
    if valid is None:
        valid = np.ones(err.shape, bool)
    ok = err[valid] <= tol + 1e-9
    frac = ok.mean() if ok.size else 1.0
    if frac < fraction:
        where = save_failure(name, result, reference)
        raise AssertionError(
            f"{name}: only {100 * frac:.3f}% of {ok.size} texels within {tol * 255:.2f}/255 "
            f"(need {100 * fraction:.1f}%), max error {err[valid].max() * 255:.2f}/255; "
            f"images in {where}"
        )
    return frac
