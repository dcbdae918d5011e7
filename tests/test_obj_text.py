"""The OBJ lines the device writes (kernels/obj_text.cl, baker/io/obj_lines.py)
against their reference, Python's own ``%`` formatting (mesh_writers._rows,
_face_rows).

Tolerance: none.  glibc's printf rounds exactly (ties to even) and the
kernel decides the same rounding exactly, so the text must be the same,
byte for byte; a last digit off anywhere fails."""

from __future__ import annotations

import io

import numpy as np
import pytest

from baker.io import mesh_writers, obj_lines

# the formats the OBJ writes (positions, UVs, normals) and a few more, so the
# branches for other digit counts are tried too
FORMATS = [("g", 17), ("f", 9), ("g", 9), ("g", 1), ("g", 3), ("g", 15), ("g", 16),
           ("f", 0), ("f", 3)]

SPECIAL = np.array([
    0.0, -0.0, 1.0, -1.0, 0.5, 0.1, 0.3, 1 / 3, 2 / 3, 1.5, 2.5, 9.5, 0.95, 0.00095,
    1e-4, 9.99999999999999999e-5, 1e-5, 1.5e-17, 1e-14, 9.99999999e-15, 1e-300,
    5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 1e22, 1e15, 1e16, 1e17,
    9.9999999999999999, 0.99999999999999999, 99999999999999999.0, 123456789012345678.0,
    100.0, 123.0, 1e8, 99999999.5, 999999999.4, 0.9999999995, 5e-10, 1.5e-9, 2.5e-9,
    0.1234567895, 4503599627370497.0, 4503599627370496.5, 9007199254740993.0,
    np.nan, np.inf, -np.inf,
])


def by_python(head: str, arr: np.ndarray, kind: str, precision: int) -> str:
    buf = io.StringIO()
    mesh_writers._rows(buf, head + f" %.{precision}{kind}" * arr.shape[1], arr)
    return buf.getvalue()


def values(seed: int, n: int = 6000) -> np.ndarray:
    """(n, 3) float64 of one of five kinds by seed: uniform, every magnitude,
    short decimals, halfway cases, any bit pattern."""
    rng = np.random.default_rng(seed)
    kind = seed % 5
    if kind == 0:
        return rng.uniform(-1, 1, (n, 3))
    if kind == 1:
        return rng.standard_normal((n, 3)) * 10.0 ** rng.integers(-20, 20, (n, 3))
    if kind == 2:
        return np.round(rng.uniform(-1, 1, (n, 3)), int(rng.integers(1, 12)))
    if kind == 3:  # k + 1/2 over a power of ten: ties at some digit count
        return (rng.integers(-10**6, 10**6, (n, 3)) + 0.5) / 10.0 ** rng.integers(0, 12, (n, 3))
    return rng.integers(0, 2**64, (n, 3), dtype=np.uint64).view(np.float64)


def assert_same(got: bytes, want: str) -> None:
    text = got.decode("ascii")
    if text != want:
        bad = [(a, b) for a, b in zip(text.splitlines(), want.splitlines(), strict=False)
               if a != b]
        pytest.fail(f"{len(bad)} lines differ, e.g. {bad[:3]}")


@pytest.mark.parametrize("kind,precision", FORMATS)
def test_number_lines_are_pythons(device, kind, precision):
    assert_same(obj_lines.number_lines(device, "v", SPECIAL[:, None], kind, precision),
                by_python("v", SPECIAL[:, None], kind, precision))
    for seed in range(10):
        arr = values(seed)
        assert_same(obj_lines.number_lines(device, "vn", arr, kind, precision),
                    by_python("vn", arr, kind, precision))


def test_lines_left_to_the_host_keep_their_place(device, monkeypatch):
    # NaN, infinities and %f past 1e9 are the host's: a chunk with some of
    # them among the kernel's lines, over several chunks
    monkeypatch.setattr(obj_lines, "CHUNK", 257)
    rng = np.random.default_rng(7)
    arr = rng.uniform(-2, 2, (2000, 2))
    arr[rng.integers(0, 2000, 40), rng.integers(0, 2, 40)] = rng.choice(
        [np.nan, np.inf, -np.inf, 3e12, -1e300], 40)
    for kind, precision in (("f", 9), ("g", 17)):
        assert_same(obj_lines.number_lines(device, "vt", arr, kind, precision),
                    by_python("vt", arr, kind, precision))


@pytest.mark.parametrize("digits", [1, 2, 5, 9, 10, 12, 19])
def test_face_lines_are_pythons(device, digits, monkeypatch):
    monkeypatch.setattr(obj_lines, "CHUNK", 300)
    rng = np.random.default_rng(digits)
    top = np.iinfo(np.int64).max if digits == 19 else 10 ** digits
    faces = rng.integers(1, top, (1000, 3))
    buf = io.StringIO()
    mesh_writers._face_rows(buf, faces)
    assert_same(obj_lines.face_lines(device, faces), buf.getvalue())
    assert obj_lines.face_lines(device, np.zeros((0, 3), np.int64)) == b""


def test_the_obj_is_the_same_with_and_without_the_device(device, monkeypatch):
    from baker.samples import torus

    positions, normals, faces = torus(40, 20)
    uvmesh = type("UV", (), {})()
    uvmesh.positions = positions * np.pi  # long decimals
    uvmesh.normals = normals
    uvmesh.uvs = np.random.default_rng(0).uniform(0, 1, (positions.shape[0], 2))
    uvmesh.faces = faces
    monkeypatch.setattr(mesh_writers, "DEVICE_ROWS", 1)  # every part on the device
    monkeypatch.setattr(mesh_writers, "text_device", lambda: device)
    on_device = mesh_writers.obj_bytes(uvmesh, "x.mtl")
    monkeypatch.setattr(mesh_writers, "text_device", lambda: None)
    assert on_device == mesh_writers.obj_bytes(uvmesh, "x.mtl")
    assert on_device.count(b"\nf ") == faces.shape[0]


def test_a_device_that_fails_hands_the_lines_to_python(device, monkeypatch):
    uvmesh = type("UV", (), {})()
    uvmesh.positions = np.random.default_rng(1).uniform(-1, 1, (30, 3))
    uvmesh.normals = uvmesh.positions / np.linalg.norm(uvmesh.positions, axis=1)[:, None]
    uvmesh.uvs = np.random.default_rng(2).uniform(0, 1, (30, 2))
    uvmesh.faces = np.arange(30).reshape(10, 3)
    monkeypatch.setattr(mesh_writers, "text_device", lambda: None)
    want = mesh_writers.obj_bytes(uvmesh, None)

    def out_of_memory(*args, **kwargs):
        raise device.cl.Error("simulated: out of device memory")

    monkeypatch.setattr(mesh_writers, "DEVICE_ROWS", 1)
    monkeypatch.setattr(mesh_writers, "text_device", lambda: device)
    monkeypatch.setattr(mesh_writers, "face_lines", out_of_memory)
    assert mesh_writers.obj_bytes(uvmesh, None) == want


def test_a_device_that_ran_a_users_pattern_is_not_used(device, monkeypatch):
    # its kernel may never return: the writer must not wait on that device
    if not device.has_fp64:
        pytest.skip("the device has no float64: Python writes every OBJ")
    import baker.device as dev_module

    monkeypatch.setattr(dev_module, "existing_device", lambda fp64=False: device)
    # the session's device may have built a user's pattern in an earlier test
    monkeypatch.setattr(device, "user_kernels", False)
    assert obj_lines.text_device() is device
    monkeypatch.setattr(device, "user_kernels", True)
    assert obj_lines.text_device() is None


def test_a_small_mesh_is_written_by_python_and_builds_no_program(device, monkeypatch, tmp_path):
    from baker.bake import mesh_programs

    def no_device(*args, **kwargs):
        raise AssertionError("a small mesh's lines went to the device")

    uvmesh = type("UV", (), {})()
    uvmesh.positions = np.zeros((obj_lines.DEVICE_ROWS - 1, 3))
    uvmesh.uvs, uvmesh.normals = uvmesh.positions[:, :2], uvmesh.positions
    uvmesh.faces = np.zeros((10, 3), np.int64)
    monkeypatch.setattr(mesh_writers, "text_device", lambda: device)
    monkeypatch.setattr(mesh_writers, "number_lines", no_device)
    monkeypatch.setattr(mesh_writers, "face_lines", no_device)
    assert mesh_writers.obj_bytes(uvmesh, None).count(b"\nv ") == obj_lines.DEVICE_ROWS - 1
    # the program is built beside the load only for a mesh file big enough
    monkeypatch.setattr(obj_lines, "text_device", lambda: device)
    small, big = tmp_path / "small.obj", tmp_path / "big.obj"
    small.write_bytes(b"v 0 0 0\n")
    with open(big, "wb") as fh:
        fh.truncate(obj_lines.LIKELY_ROWS_BYTES)
    assert mesh_programs(device, str(small), "x.png", "x.obj") == []
    assert mesh_programs(device, str(big), "x.png", "x.obj") == [(obj_lines.PROGRAM, None)]
    assert mesh_programs(device, str(big), "x.png", "x.glb") == []
    assert mesh_programs(device, str(big), None, "x.obj") == []
