"""USD in and out (OpenUSD's ``usd-core`` package, an optional dependency).

Reading: every ``UsdGeom.Mesh`` of the stage that would render (visible,
purpose default or render; instances included) as triangles in world space,
with its normals and ``st`` UVs where it has them, like a glTF scene; and
(``read_usd_scene``) the scene's nodes, so the UV mesh can keep them.

Writing: the UV mesh as ``Mesh`` prims (``primvars:st`` and normals per
vertex, since the UV mesh's vertices are already split along seams; no
subdivision) bound to one ``UsdPreviewSurface`` material whose
``UsdUVTexture`` reads the baked texture, with ``upAxis``, ``metersPerUnit``
and a ``defaultPrim``: from a USD scene one per source mesh at its own path,
in its own space (``uv_scene_stage``), else (``--flatten``, other inputs)
the one ``/baked/mesh``.  A ``.usdz`` packages a crate layer and the texture.

``pxr`` is imported inside functions only (through :func:`pxr_modules`), so
the tool works without usd-core until a USD file is read or written, which
then fails as bad input (exit 2) saying to install it.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from ..errors import BakeInputError

USD_EXTS = (".usd", ".usda", ".usdc", ".usdz")
# the texture files a .usdz may hold (OpenUSD's FileExtensionValidator)
USDZ_TEXTURES = (".png", ".exr", ".jpg", ".jpeg")
ROOT, MESH, LOOKS, MATERIAL = "/baked", "/baked/mesh", "/baked/Looks", "/baked/Looks/brick"
INSTALL_HINT = "install usd-core (pip install usd-core, or brick-baker[usd])"


def pxr_modules(what: str) -> SimpleNamespace:
    """OpenUSD's Python modules, or BakeInputError (exit 2) saying to install
    usd-core; `what` says what needed them (e.g. "reading wall.usda")."""
    try:
        from pxr import Gf, Kind, Sdf, Usd, UsdGeom, UsdShade, Vt
    except ImportError:
        raise BakeInputError(f"{what} needs OpenUSD: {INSTALL_HINT}") from None
    return SimpleNamespace(Gf=Gf, Kind=Kind, Sdf=Sdf, Usd=Usd, UsdGeom=UsdGeom,
                           UsdShade=UsdShade, Vt=Vt)


def is_usd(path: str) -> bool:
    return os.path.splitext(path)[1].lower() in USD_EXTS


@dataclass(frozen=True)
class SceneUnits:
    """The stage metadata a written USD declares: glTF's (Y up, metres) unless
    the baked mesh came from a USD stage, whose own values are kept (the UV
    mesh keeps its coordinates, so it must keep their meaning)."""

    up_axis: str = "Y"
    meters_per_unit: float = 1.0


GLTF_UNITS = SceneUnits()


def stage_units(path: str) -> SceneUnits:
    """The upAxis and metersPerUnit of a USD file (defaults for other files)."""
    if not is_usd(path):
        return GLTF_UNITS
    m = pxr_modules(f"reading {path}")
    stage = _open_stage(m, path, load=False)
    return SceneUnits(str(m.UsdGeom.GetStageUpAxis(stage)),
                      float(m.UsdGeom.GetStageMetersPerUnit(stage)))


def _open_stage(m: SimpleNamespace, path: str, load: bool = True):
    try:
        stage = m.Usd.Stage.Open(path, m.Usd.Stage.LoadAll if load else m.Usd.Stage.LoadNone)
    except Exception as exc:  # pxr raises Tf.ErrorException on unreadable files
        # "Error in 'pxr...::UsdStage::Open' at line N in file ... : 'why'": keep the why
        why = (str(exc).strip().splitlines() or ["unreadable"])[-1].rsplit(" : ", 1)[-1]
        raise BakeInputError(f"cannot read mesh {path}: not a readable USD file "
                             f"({why.strip(chr(39))[:160]}); re-export it") from None
    if stage is None:
        raise BakeInputError(f"cannot read mesh {path}: not a readable USD file; re-export it")
    return stage


def layer_files(path: str) -> list[str]:
    """The other layer files a USD file composes (sublayers, references,
    payloads), which are part of its geometry: a changed one must change its
    cache key.  Empty without usd-core (the bake then fails on the import)."""
    try:
        from pxr import Sdf, UsdUtils
    except ImportError:
        return []
    try:
        layers = UsdUtils.ComputeAllDependencies(Sdf.AssetPath(path))[0]
    except Exception:  # noqa: BLE001 - an unreadable file fails its load instead
        return []
    root = os.path.realpath(path)
    found = {os.path.realpath(lay.realPath) for lay in layers if lay.realPath}
    return sorted(f for f in found if f != root and os.path.isfile(f))


# ---------------------------------------------------------------- reading


@dataclass(frozen=True)
class SceneNode:
    """One prim of a USD scene as a written UV mesh keeps it: its path, its
    local transform (4, 4) float64 (column vectors, relative to its parent),
    its world transform, whether it is a mesh (part: its index among
    read_usd's parts) and whether it was an instance proxy."""

    path: str
    local: np.ndarray
    world: np.ndarray
    part: int | None = None
    instance: bool = False

    @property
    def name(self) -> str:
        return self.path.rsplit("/", 1)[-1]

    @property
    def parent(self) -> str:
        return self.path.rsplit("/", 1)[0] or "/"


@dataclass
class MeshScene:
    """A UV mesh's source scene, to write it object by object: the nodes
    (SceneNode, parents first), the default prim's path and (F,) int64 the
    part of each of the UV mesh's faces."""

    nodes: list
    default_prim: str
    face_part: np.ndarray

    def objects(self) -> list:
        """The nodes written: meshes with faces, and their ancestors."""
        parts = set(np.unique(self.face_part).tolist())
        meshes = [n for n in self.nodes if n.part in parts]
        keep = {n.path for n in meshes}
        for n in meshes:
            p = n.parent
            while p != "/":
                keep.add(p)
                p = p.rsplit("/", 1)[0] or "/"
        return [n for n in self.nodes if n.path in keep]

    def instances(self) -> int:
        """How many of the meshes written were instance proxies."""
        return sum(1 for n in self.objects() if n.part is not None and n.instance)


def read_usd_scene(path: str) -> tuple[list[tuple[np.ndarray, ...]], list[SceneNode], str]:
    """read_usd's parts, the scene's nodes (every mesh part and its
    ancestors, parents before children, in traversal order) and the stage's
    default prim path ("" for none)."""
    m = pxr_modules(f"reading {path}")
    stage = _open_stage(m, path)
    time = m.Usd.TimeCode.EarliestTime()
    cache = m.UsdGeom.XformCache(time)
    parts, nodes = _read_parts(m, stage, time, cache, with_paths=True)
    scene: dict[str, SceneNode] = {}
    for (prim, part) in nodes:
        chain = []
        p = prim.GetParent()
        while p and not p.IsPseudoRoot():
            chain.append(p)
            p = p.GetParent()
        for anc in reversed(chain):
            key = str(anc.GetPath())
            if key not in scene:
                scene[key] = _node(m, anc, cache, None)
        scene[str(prim.GetPath())] = _node(m, prim, cache, part)
    default = stage.GetDefaultPrim()
    return parts, list(scene.values()), str(default.GetPath()) if default else ""


def _node(m: SimpleNamespace, prim, cache, part: int | None) -> SceneNode:
    if prim.IsA(m.UsdGeom.Xformable):
        local = np.array(cache.GetLocalTransformation(prim)[0], dtype=np.float64).T
    else:
        local = np.eye(4)
    world = np.array(cache.GetLocalToWorldTransform(prim), dtype=np.float64).T
    return SceneNode(str(prim.GetPath()), local, world, part, bool(prim.IsInstanceProxy()))


def read_usd(path: str) -> list[tuple[np.ndarray, ...]]:
    """The meshes of a USD file as parts (positions, faces, normals or None,
    uvs or None, transform), in the layout of baker.io.mesh: positions (V, 3)
    float64 object space, faces (F, 3) int64 counter-clockwise, normals
    (V, 3) float64, uvs (V, 2) float64 (v up, as USD's st), transform (4, 4)
    float64 object-to-world (column vectors).  Polygons are triangulated as
    fans, holes left out; raises BakeInputError if the file cannot be read."""
    m = pxr_modules(f"reading {path}")
    stage = _open_stage(m, path)
    time = m.Usd.TimeCode.EarliestTime()  # an animated mesh bakes at its first sample
    return _read_parts(m, stage, time, m.UsdGeom.XformCache(time))[0]


def _read_parts(m: SimpleNamespace, stage, time, cache, with_paths: bool = False):
    """(parts as read_usd returns them, [(prim, part index)] when with_paths)."""
    parts, prims = [], []
    for prim in stage.Traverse(m.Usd.TraverseInstanceProxies()):
        if not prim.IsA(m.UsdGeom.Mesh) or not _renders(m, prim, time):
            continue
        part = _mesh_arrays(m, m.UsdGeom.Mesh(prim), time)
        if part is not None:
            # USD multiplies row vectors (p * M): transpose for column vectors
            xf = np.array(cache.GetLocalToWorldTransform(prim), dtype=np.float64).T
            if with_paths:
                prims.append((prim, len(parts)))
            parts.append((*part, xf))
    return parts, prims


def _renders(m: SimpleNamespace, prim, time) -> bool:
    img = m.UsdGeom.Imageable(prim)
    if img.ComputeVisibility(time) == m.UsdGeom.Tokens.invisible:
        return False
    return img.ComputePurpose() in (m.UsdGeom.Tokens.default_, m.UsdGeom.Tokens.render)


def _mesh_arrays(m: SimpleNamespace, mesh, time):
    """(positions, faces, normals, uvs) of one Mesh prim, or None if it has no faces."""
    points = mesh.GetPointsAttr().Get(time)
    counts = mesh.GetFaceVertexCountsAttr().Get(time)
    indices = mesh.GetFaceVertexIndicesAttr().Get(time)
    if points is None or counts is None or indices is None or len(counts) == 0:
        return None
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    counts = np.asarray(counts, dtype=np.int64)
    indices = np.asarray(indices, dtype=np.int64)
    where = str(mesh.GetPath())
    if counts.sum() != indices.size or (counts < 0).any():
        raise BakeInputError(f"{where}: faceVertexCounts do not add up to faceVertexIndices")
    if indices.size and (indices.min() < 0 or indices.max() >= points.shape[0]):
        raise BakeInputError(f"{where}: a face refers to a point the mesh does not have")
    holes = np.asarray(mesh.GetHoleIndicesAttr().Get(time) or [], dtype=np.int64)
    tris = _fan_corners(counts, holes)  # (T, 3) indices into the face-vertex corners
    if mesh.GetOrientationAttr().Get(time) == m.UsdGeom.Tokens.leftHanded:
        tris = tris[:, ::-1]
    normals = _normals(m, mesh, time, counts)
    uvs = _st(m, mesh, time, counts)
    return _weld(indices, points, normals, uvs, tris)


def _fan_corners(counts: np.ndarray, holes: np.ndarray) -> np.ndarray:
    """(T, 3) int64 corner numbers (into faceVertexIndices) of the fan
    triangles of every polygon with 3 or more corners, holes left out."""
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    keep = counts >= 3
    if holes.size:
        keep[holes[(holes >= 0) & (holes < counts.size)]] = False
    starts, sizes = starts[keep], counts[keep]
    fans = sizes - 2
    first = np.repeat(starts, fans)
    step = np.arange(fans.sum()) - np.repeat(np.cumsum(fans) - fans, fans)
    return np.stack([first, first + step + 1, first + step + 2], axis=1)


def _corner_values(m: SimpleNamespace, values, interp: str, counts: np.ndarray,
                   indices: np.ndarray) -> np.ndarray | None:
    """(C, K) float64 values of a (flattened) primvar at each of the C
    face-vertex corners, or None when its size does not fit its interpolation
    (such a primvar is ignored, as a renderer would)."""
    if values is None:
        return None
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 2 or values.shape[0] == 0:
        return None
    t, n = m.UsdGeom.Tokens, values.shape[0]
    if interp in (t.vertex, t.varying) and n > int(indices.max(initial=0)):
        return values[indices]
    if interp == t.faceVarying and n == indices.size:
        return values
    if interp == t.uniform and n == counts.size:
        return np.repeat(values, counts, axis=0)
    if interp == t.constant and n == 1:
        return np.repeat(values, indices.size, axis=0)
    return None


def _normals(m: SimpleNamespace, mesh, time, counts: np.ndarray) -> np.ndarray | None:
    """The mesh's normals per corner: primvars:normals, else the normals attribute."""
    indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get(time), dtype=np.int64)
    pv = m.UsdGeom.PrimvarsAPI(mesh).GetPrimvar("normals")
    if pv and pv.HasAuthoredValue():
        return _corner_values(m, pv.ComputeFlattened(time), pv.GetInterpolation(), counts,
                              indices)
    attr = mesh.GetNormalsAttr()
    if attr.HasAuthoredValue():
        return _corner_values(m, attr.Get(time), mesh.GetNormalsInterpolation(), counts,
                              indices)
    return None


def _st(m: SimpleNamespace, mesh, time, counts: np.ndarray) -> np.ndarray | None:
    """The mesh's texture coordinates per corner: the primvar "st", else the
    first texCoord2f primvar (e.g. Blender's "UVMap")."""
    indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get(time), dtype=np.int64)
    api = m.UsdGeom.PrimvarsAPI(mesh)
    pv = api.GetPrimvar("st")
    if not (pv and pv.HasAuthoredValue()):
        uv_types = (m.Sdf.ValueTypeNames.TexCoord2fArray, m.Sdf.ValueTypeNames.Float2Array,
                    m.Sdf.ValueTypeNames.TexCoord2dArray)
        found = [p for p in api.GetPrimvarsWithAuthoredValues() if p.GetTypeName() in uv_types]
        if not found:
            return None
        pv = found[0]
    return _corner_values(m, pv.ComputeFlattened(time), pv.GetInterpolation(), counts, indices)


def _weld(indices: np.ndarray, points: np.ndarray, normals: np.ndarray | None,
          uvs: np.ndarray | None, tris: np.ndarray):
    """One vertex per distinct (point, normal, uv) among the corners the
    triangles use (so a mesh with per-point attributes keeps its points and a
    faceVarying one splits only along its seams), ordered by point.

    indices (C,) int64 point per corner; normals (C, 3), uvs (C, 2) per
    corner or None; tris (T, 3) corner numbers.  Returns (positions, faces,
    normals, uvs) as read_usd describes them."""
    if tris.shape[0] == 0:
        return None
    used = tris.reshape(-1)
    cols = [indices[used, None].astype(np.float64)]
    cols += [a[used] for a in (normals, uvs) if a is not None]
    key = np.where(np.isfinite(k := np.concatenate(cols, axis=1)), k, np.inf)
    # np.unique sorts by point first: a mesh whose attributes are all per point
    # keeps its points in their order (those that faces use)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    corner = used[first]
    faces = inverse.reshape(-1, 3).astype(np.int64)
    return (points[indices[corner]], faces,
            None if normals is None else normals[corner],
            None if uvs is None else uvs[corner])


# ---------------------------------------------------------------- writing


def uv_mesh_stage(uvmesh, texture_asset: str, color_space: str, units: SceneUnits):
    """An in-memory stage: the UV mesh under the default prim ``/baked``,
    bound to a UsdPreviewSurface whose diffuse colour is the baked texture.

    uvmesh: baker.unwrap.atlas.UVMesh (positions (V, 3), normals (V, 3), uvs (V, 2)
    float64, faces (F, 3) int64; stored as USD's float32 types).
    texture_asset: the texture's path relative to the written layer;
    color_space: UsdUVTexture's sourceColorSpace ("sRGB" or "raw")."""
    m = pxr_modules("writing a USD mesh")
    stage = m.Usd.Stage.CreateInMemory()
    stage.GetRootLayer().documentation = "written by brick-baker"
    m.UsdGeom.SetStageUpAxis(stage, units.up_axis)
    m.UsdGeom.SetStageMetersPerUnit(stage, units.meters_per_unit)
    root = m.UsdGeom.Xform.Define(stage, ROOT).GetPrim()
    stage.SetDefaultPrim(root)
    m.Usd.ModelAPI(root).SetKind(m.Kind.Tokens.component)
    mesh = _define_mesh(m, stage, uvmesh)
    m.UsdGeom.Scope.Define(stage, LOOKS)
    material = _define_material(m, stage, texture_asset, color_space)
    m.UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    return stage


def _define_mesh(m: SimpleNamespace, stage, uvmesh, path: str = MESH,
                 transform: np.ndarray | None = None):
    """The Mesh prim at `path` (uvmesh: positions, normals, uvs, faces in its
    own space; `transform` (4, 4) float64 its local transform, as one double
    matrix op).  Far from the origin (frames.placement) its points are
    relative to their centre, which an xformOp:translate holds as a double3
    (applied first), so float32 points keep their precision."""
    from .frames import placement

    vt, tokens = m.Vt, m.UsdGeom.Tokens
    offset = placement(uvmesh.positions)
    local = uvmesh.positions if offset is None else uvmesh.positions - offset
    points = np.ascontiguousarray(local, dtype=np.float32)
    faces = np.ascontiguousarray(uvmesh.faces, dtype=np.int32)
    mesh = m.UsdGeom.Mesh.Define(stage, path)
    if transform is not None and not np.array_equal(transform, np.eye(4)):
        mesh.AddTransformOp(m.UsdGeom.XformOp.PrecisionDouble).Set(_matrix(m, transform))
    if offset is not None:
        mesh.AddTranslateOp(m.UsdGeom.XformOp.PrecisionDouble).Set(
            m.Gf.Vec3d(*(float(v) for v in offset)))
    mesh.CreatePointsAttr(vt.Vec3fArray.FromNumpy(points))
    mesh.CreateFaceVertexCountsAttr(vt.IntArray.FromNumpy(np.full(faces.shape[0], 3, np.int32)))
    mesh.CreateFaceVertexIndicesAttr(vt.IntArray.FromNumpy(faces.reshape(-1)))
    mesh.CreateExtentAttr(vt.Vec3fArray.FromNumpy(np.stack([points.min(0), points.max(0)])))
    # a Mesh subdivides (Catmull-Clark) unless told not to: these are final triangles
    mesh.CreateSubdivisionSchemeAttr(tokens.none)
    mesh.CreateNormalsAttr(vt.Vec3fArray.FromNumpy(
        np.ascontiguousarray(uvmesh.normals, dtype=np.float32)))
    mesh.SetNormalsInterpolation(tokens.vertex)
    st = m.UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", m.Sdf.ValueTypeNames.TexCoord2fArray,
                                                   tokens.vertex)
    st.Set(vt.Vec2fArray.FromNumpy(np.ascontiguousarray(uvmesh.uvs, dtype=np.float32)))
    return mesh


def _matrix(m: SimpleNamespace, transform: np.ndarray):
    """A (4, 4) float64 column-vector transform as USD's row-vector Matrix4d."""
    return m.Gf.Matrix4d(*(float(v) for v in np.asarray(transform, np.float64).T.reshape(-1)))


def uv_scene_stage(uvmesh, scene: MeshScene, texture_asset: str, color_space: str,
                   units: SceneUnits):
    """An in-memory stage keeping the source scene: every mesh at its own
    path, in its own space (its local transform kept), under its ancestors
    (Xforms with their local transforms), each with its part of the UV mesh
    and all bound to one UsdPreviewSurface (``<root>/Looks/brick``, root the
    default prim).  Instance proxies become meshes of their own: each has
    its own UVs in the atlas."""
    from .frames import object_arrays

    m = pxr_modules("writing a USD mesh")
    stage = m.Usd.Stage.CreateInMemory()
    stage.GetRootLayer().documentation = "written by brick-baker"
    m.UsdGeom.SetStageUpAxis(stage, units.up_axis)
    m.UsdGeom.SetStageMetersPerUnit(stage, units.meters_per_unit)
    nodes = scene.objects()
    paths = {n.path for n in nodes}
    meshes = []
    for node in nodes:
        if node.part is None:
            xf = m.UsdGeom.Xform.Define(stage, node.path)
            if not np.array_equal(node.local, np.eye(4)):
                xf.AddTransformOp(m.UsdGeom.XformOp.PrecisionDouble).Set(
                    _matrix(m, node.local))
            continue
        faces = uvmesh.faces[scene.face_part == node.part]
        p, n, uv, f = object_arrays(uvmesh.positions, uvmesh.normals, uvmesh.uvs, faces,
                                    node.world)
        part = SimpleNamespace(positions=p, normals=n, uvs=uv, faces=f)
        meshes.append(_define_mesh(m, stage, part, node.path, node.local))
    root = scene.default_prim if scene.default_prim in paths else "/" + \
        nodes[0].path.split("/")[1]
    stage.SetDefaultPrim(stage.GetPrimAtPath(root))
    looks = f"{root}/Looks"
    while any(p == looks or p.startswith(looks + "/") for p in paths):
        looks += "_baked"
    m.UsdGeom.Scope.Define(stage, looks)
    material = _define_material(m, stage, texture_asset, color_space, f"{looks}/brick")
    for mesh in meshes:
        m.UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    return stage


def _define_material(m: SimpleNamespace, stage, texture_asset: str, color_space: str,
                     path: str = MATERIAL):
    types, shade = m.Sdf.ValueTypeNames, m.UsdShade
    material = shade.Material.Define(stage, path)
    surface = shade.Shader.Define(stage, f"{path}/PreviewSurface")
    surface.CreateIdAttr("UsdPreviewSurface")
    surface.CreateInput("roughness", types.Float).Set(1.0)  # as the GLB: matte, no metal
    surface.CreateInput("metallic", types.Float).Set(0.0)
    texture = shade.Shader.Define(stage, f"{path}/BakedTexture")
    texture.CreateIdAttr("UsdUVTexture")
    texture.CreateInput("file", types.Asset).Set(texture_asset)
    texture.CreateInput("sourceColorSpace", types.Token).Set(color_space)
    # the atlas lies in [0, 1]: clamp, rather than the "useMetadata" default
    texture.CreateInput("wrapS", types.Token).Set("clamp")
    texture.CreateInput("wrapT", types.Token).Set("clamp")
    reader = shade.Shader.Define(stage, f"{path}/stReader")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", types.String).Set("st")
    texture.CreateInput("st", types.Float2).ConnectToSource(
        reader.ConnectableAPI(), "result", shade.AttributeType.Output, types.Float2)
    surface.CreateInput("diffuseColor", types.Color3f).ConnectToSource(
        texture.ConnectableAPI(), "rgb", shade.AttributeType.Output, types.Float3)
    material.CreateSurfaceOutput().ConnectToSource(
        surface.ConnectableAPI(), "surface", shade.AttributeType.Output, types.Token)
    return material


def export_layer(stage, path: str) -> None:
    """Write the stage's root layer to `path` (.usda text or .usdc crate, by
    its extension; a temporary name keeps it)."""
    if not stage.GetRootLayer().Export(path):
        raise OSError(f"OpenUSD could not write {path}")


def write_usdz(path: str, stage, layer_tmp: str, layer_name: str, texture_file: str,
               texture_name: str) -> None:
    """Write a .usdz at `path`: the stage as the crate layer `layer_name`
    (first, as the format requires), then the texture file as `texture_name`;
    stored uncompressed and 64-byte aligned by OpenUSD's zip writer.
    `layer_tmp`: a temporary .usdc path to export the layer through (removed)."""
    m = pxr_modules("writing a .usdz")
    export_layer(stage, layer_tmp)
    try:
        writer = m.Sdf.ZipFileWriter.CreateNew(path)
        for source, name in ((layer_tmp, layer_name), (texture_file, texture_name)):
            with _stamped(source):
                writer.AddFile(source, name)
        writer.Save()
    finally:
        os.unlink(layer_tmp)


DOS_EPOCH = 315532800  # 1980-01-01 00:00:00 UTC, the earliest time a zip entry holds


@contextmanager
def _stamped(path: str) -> Iterator[None]:
    """The zip writer stamps each entry with its file's mtime (as local time):
    give the file SOURCE_DATE_EPOCH's time (else 1980-01-01), as UTC whatever
    the time zone, while it is added, so a .usdz is byte-identical for the
    same inputs; the file's own times are put back after."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    utc = max(int(epoch) if epoch.isdigit() else DOS_EPOCH, DOS_EPOCH)
    stamp = time.mktime(time.gmtime(utc))  # the local time that reads as `utc`
    st = os.stat(path)
    os.utime(path, (stamp, stamp))
    try:
        yield
    finally:
        os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))


def validation_errors(path: str) -> list[str]:
    """OpenUSD's verdict on a file: every registered validator run on its
    stage (usd-core 26.x's UsdValidation); one line per error, warnings left out."""
    m = pxr_modules(f"validating {path}")
    from pxr import UsdValidation

    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    stage = _open_stage(m, path)
    errors = UsdValidation.ValidationContext(validators).Validate(stage)
    return [f"{e.GetName()}: {e.GetMessage()}" for e in errors
            if e.GetType() == UsdValidation.ValidationErrorType.Error]
