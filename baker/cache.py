"""Content-keyed geometry cache: the unwrap and the rasterized geometry buffer.

A bake's geometry (the UV mesh xatlas made, and per texel the triangle that
covers it or, in the gutter, the triangle whose plane it continues) depends
on the mesh's content, the UV mode, the resolution and the margin only, not
on any brick, colour or light parameter.  It is stored here so that a
re-bake with new shading parameters skips load, repair, unwrap, raster and
the gutter assignment.

Keys (:func:`geometry_key`) hash the mesh file's bytes (so a warm bake does
not even parse the mesh), ``uv``, width, height, margin, the unwrap options,
the raster's sub-pixel precision, the tool version and a digest of the
geometry stages' source files, xatlas' version and this module's format number.

An entry is two files, written under temporary names in the cache folder and
renamed into place (``os.replace``), the record last, so concurrent writers
of one key cannot interleave and a reader sees a whole entry or none.  An
entry that fails to read (truncated, corrupt, wrong key, wrong shapes, a
checksum that does not match) is ignored, and the bake's rebuild replaces it.
The ext ids are read through a memory map, band by band, like the rest of a
bake, so a warm bake's memory stays bounded too.

Folder: ``--cache-dir``, else ``$BAKER_CACHE_DIR``, else
``$XDG_CACHE_HOME/brick-baker``, else ``~/.cache/brick-baker``.  Geometry goes
in its ``geometry/`` sub-folder.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import secrets
import zipfile
import zlib
from dataclasses import dataclass, field

import numpy as np

from . import __version__

FORMAT = 1
ENV_DIR = "BAKER_CACHE_DIR"
ENV_DISABLE = "BAKER_NO_CACHE"
_CHUNK = 1 << 20


def default_cache_dir() -> str:
    """$BAKER_CACHE_DIR, else $XDG_CACHE_HOME/brick-baker, else ~/.cache/brick-baker."""
    env = os.environ.get(ENV_DIR)
    if env:
        return os.path.abspath(os.path.expanduser(env))
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = xdg if xdg else os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.abspath(os.path.join(base, "brick-baker"))


def cache_disabled_by_env() -> bool:
    return os.environ.get(ENV_DISABLE, "").strip().lower() not in ("", "0", "false", "no")


# ------------------------------------------------------------------ keys ---
def _hash_file(h, path: str) -> None:
    with open(path, "rb") as fh:
        while True:
            chunk = fh.read(_CHUNK)
            if not chunk:
                break
            h.update(chunk)


def _gltf_buffers(path: str) -> list[str]:
    """External files a .gltf references (buffers and images), which are part
    of its content: a changed .bin must change the key."""
    try:
        with open(path, "rb") as fh:
            doc = json.load(fh)
    except (OSError, ValueError):
        return []
    folder = os.path.dirname(os.path.abspath(path))
    out = []
    for group in ("buffers", "images"):
        for item in doc.get(group, []) or []:
            uri = item.get("uri") if isinstance(item, dict) else None
            if isinstance(uri, str) and uri and not uri.startswith("data:"):
                from urllib.parse import unquote

                out.append(os.path.join(folder, unquote(uri)))
    return out


def file_digest(path: str | os.PathLike) -> str:
    """sha256 hex of a mesh file's bytes (and, for .gltf, of the files it references)."""
    path = os.fspath(path)
    h = hashlib.sha256()
    _hash_file(h, path)
    if path.lower().endswith(".gltf"):
        for extra in _gltf_buffers(path):
            h.update(b"\0" + os.path.basename(extra).encode())
            if os.path.isfile(extra):
                _hash_file(h, extra)
    return h.hexdigest()


def arrays_digest(*arrays: np.ndarray | None) -> str:
    """sha256 hex of arrays' dtypes, shapes and bytes (None hashes as absent)."""
    h = hashlib.sha256()
    for a in arrays:
        if a is None:
            h.update(b"none;")
            continue
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape};".encode())
        h.update(a.data)
    return h.hexdigest()


def mesh_digest(md) -> str:
    """Content digest of a loaded MeshData (for meshes passed as objects)."""
    return arrays_digest(md.positions, md.faces, md.normals, md.uvs)


# the modules whose code decides a cached geometry (besides the version)
GEOMETRY_SOURCES = ("mesh.py", "unwrap.py", "_unwrap_worker.py", "raster.py", "texel.py",
                    "gutter.py", "cache.py", "raster.cl", "baker.h")


@functools.lru_cache(maxsize=4)
def sources_digest(names: tuple[str, ...] | None = None) -> str:
    """sha256 hex of the package's own source files (all .py, .cl and .h when
    names is None): a stale cache entry or batch key never outlives a code change,
    even one made without a version bump."""
    import glob

    from .device import kernel_dir

    here = os.path.dirname(os.path.abspath(__file__))
    kdir = kernel_dir()
    if names is None:
        files = sorted(glob.glob(os.path.join(here, "*.py")))
        for pattern in ("*.cl", "*.h"):
            files += sorted(glob.glob(os.path.join(kdir, pattern)))
    else:
        files = [os.path.join(kdir if n.endswith((".cl", ".h")) else here, n) for n in names]
    h = hashlib.sha256()
    for f in files:
        h.update(os.path.basename(f).encode() + b"\0")
        try:
            with open(f, "rb") as fh:
                h.update(fh.read())
        except OSError:
            h.update(b"missing")
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def _xatlas_version() -> str:
    from importlib import metadata

    try:
        return metadata.version("xatlas")
    except metadata.PackageNotFoundError:
        return "unknown"


def geometry_key(mesh_id: str, params) -> str:
    """Cache key of a bake's geometry: mesh content digest + everything that
    decides the unwrap, the raster and the gutter assignment."""
    from .texel import SUBPIXEL
    from .unwrap import ATTEMPTS

    doc = {
        "format": FORMAT,
        "version": __version__,
        "sources": sources_digest(GEOMETRY_SOURCES),
        "xatlas": _xatlas_version(),
        "mesh": mesh_id,
        "uv": params.uv,
        "width": params.width,
        "height": params.height,
        "margin": params.margin,
        "unwrap_attempts": [sorted(a.items()) for a in ATTEMPTS],
        "subpixel": SUBPIXEL,
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def _pid_alive(pid: int) -> bool:
    """Whether process `pid` may still write: it exists and is not a zombie
    (a killed process whose parent, also killed, has not been reaped yet)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            stat = fh.read()
    except OSError:
        return True  # no procfs: assume it runs
    end = stat.rfind(b")")  # "pid (comm) state ...": comm may hold spaces
    return stat[end + 2 : end + 3] != b"Z"


def remove_dead_temps(pattern: str) -> int:
    """Delete files matching the glob `pattern` named ``...tmp-<pid>-...`` whose
    writer (a process on this machine) is gone: what a killed run left.
    Returns how many were removed."""
    import glob

    removed = 0
    for path in glob.glob(pattern):
        tail = path.rsplit(".tmp-", 1)[-1]
        try:
            pid = int(tail.split("-", 1)[0])
        except ValueError:
            continue
        if pid != os.getpid() and not _pid_alive(pid):
            try:
                os.unlink(path)
                removed += 1
            except OSError:
                pass
    return removed


# --------------------------------------------------------------- entries ---
@dataclass
class Geometry:
    """A bake's cached geometry.

    uvmesh: the UVMesh as baked; ext: (H, W) int32 ext ids, a read-only
    memory map (see kernels/brick.cl: > 0 covered by triangle ext - 1, < 0
    gutter texel continuing triangle -ext - 1, 0 empty), read band by band so
    a warm bake's memory stays bounded; notes: the warnings load and unwrap
    gave when the entry was made (replayed on a hit)."""

    uvmesh: object
    ext: np.ndarray
    notes: list = field(default_factory=list)

    @property
    def ids(self) -> np.ndarray:
        """(H, W) int32 triangle id + 1 where covered, 0 elsewhere."""
        return np.maximum(self.ext, 0)


_ARRAYS = ("positions", "normals", "uvs", "faces", "vmapping")


def _crc_of(arr: np.ndarray) -> int:
    """crc32 of an array's bytes, a few MiB at a time (bounded memory)."""
    flat = arr.reshape(-1)
    step = 1 << 22
    crc = 0
    for i in range(0, flat.size, step):
        crc = zlib.crc32(np.ascontiguousarray(flat[i : i + step]).data, crc)
    return crc


class GeometryCache:
    """A folder of geometry entries: ``<key>.ext.npy`` (the (H, W) int32 ext
    ids, memory-mappable) and ``<key>.npz`` (the UV mesh, the notes, the ext
    file's shape and crc32).  The .npz is renamed into place last, so it is
    the entry's commit record.

    ``load`` never raises for a bad entry: it returns None (the bake rebuilds
    it and the rebuild replaces it).  Writes never raise for a full or
    read-only disk (the bake goes on; the reason is in ``last_error``)."""

    def __init__(self, root: str | os.PathLike | None = None):
        self.root = os.path.abspath(os.fspath(root)) if root else default_cache_dir()
        self.folder = os.path.join(self.root, "geometry")
        self.last_error: str | None = None

    def path(self, key: str) -> str:
        return os.path.join(self.folder, f"{key}.npz")

    def ext_path(self, key: str) -> str:
        return os.path.join(self.folder, f"{key}.ext.npy")

    def load(self, key: str, width: int, height: int) -> Geometry | None:
        self.last_error = None
        path = self.path(key)
        if not os.path.exists(path):
            return None
        try:
            return self._read(key, width, height)
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
            self.last_error = f"ignored a corrupt cache entry {path} ({type(exc).__name__}: " \
                f"{str(exc)[:80]}); rebuilt it"
            return None

    def _read(self, key: str, width: int, height: int) -> Geometry:
        from .unwrap import UVMesh

        with np.load(self.path(key), allow_pickle=False) as data:
            meta = json.loads(bytes(data["meta"]).decode("utf-8"))
            if meta.get("key") != key or meta.get("format") != FORMAT:
                raise ValueError("entry does not match its key")
            arr = {k: data[k] for k in _ARRAYS}  # reading checks each member's CRC
        ext = np.load(self.ext_path(key), mmap_mode="r", allow_pickle=False)
        v = arr["positions"].shape[0]
        faces = arr["faces"]
        ok = (
            arr["positions"].shape == (v, 3)
            and arr["normals"].shape == (v, 3)
            and arr["uvs"].shape == (v, 2)
            and arr["vmapping"].shape == (v,)
            and faces.ndim == 2 and faces.shape[1] == 3
            and (faces.size == 0 or (faces.min() >= 0 and faces.max() < v))
            and ext.shape == (height, width) and ext.dtype == np.int32
            and list(meta.get("ext_shape", [])) == [height, width]
        )
        if not ok:
            raise ValueError("entry has inconsistent shapes")
        if _crc_of(ext) != meta.get("ext_crc32"):
            raise ValueError("the ext ids do not match their checksum")
        uvmesh = UVMesh(
            positions=arr["positions"], normals=arr["normals"], uvs=arr["uvs"],
            faces=faces, vmapping=arr["vmapping"], source=str(meta["source"]),
            charts=int(meta["charts"]),
        )
        return Geometry(uvmesh=uvmesh, ext=ext, notes=list(meta.get("notes", [])))

    def writer(self, key: str, uvmesh, notes: list, width: int, height: int) -> GeometryWriter:
        return GeometryWriter(self, key, uvmesh, notes, width, height)

    def store(self, key: str, geom: Geometry) -> bool:
        """Write a whole entry at once; True if it was written."""
        h, w = geom.ext.shape
        wr = self.writer(key, geom.uvmesh, geom.notes, w, h)
        wr.write_band(0, geom.ext)
        return wr.commit()


class GeometryWriter:
    """Builds one entry band by band (a memory-mapped temporary .npy), then
    renames it into place; any failure to write disables it quietly."""

    def __init__(self, cache: GeometryCache, key: str, uvmesh, notes: list, width: int,
                 height: int):
        self.cache, self.key, self.uvmesh = cache, key, uvmesh
        self.notes = list(notes)
        self.shape = (height, width)
        self.ext = None
        self.tmp_ext = self.tmp_npz = None
        self.ok = True
        try:
            os.makedirs(cache.folder, exist_ok=True)
            remove_dead_temps(os.path.join(cache.folder, ".*.tmp-*"))
            tag = f"tmp-{os.getpid()}-{secrets.token_hex(4)}"
            self.tmp_ext = os.path.join(cache.folder, f".{key}.{tag}.npy")
            self.tmp_npz = os.path.join(cache.folder, f".{key}.{tag}.npz")
            self.ext = np.lib.format.open_memmap(self.tmp_ext, mode="w+", dtype=np.int32,
                                                 shape=self.shape)
        except OSError as exc:
            self._fail(exc)

    def _fail(self, exc: OSError) -> None:
        self.ok = False
        self.cache.last_error = f"could not write the geometry cache in {self.cache.folder}: " \
            f"{exc}"
        self.abort()

    def write_band(self, r0: int, ext: np.ndarray) -> None:
        if self.ok:
            self.ext[r0 : r0 + ext.shape[0]] = ext

    def commit(self) -> bool:
        if not self.ok:
            return False
        u = self.uvmesh
        try:
            self.ext.flush()
            crc = _crc_of(self.ext)
            self.ext = None  # unmap
            meta = {"key": self.key, "format": FORMAT, "version": __version__,
                    "source": u.source, "charts": int(u.charts), "notes": self.notes,
                    "ext_shape": list(self.shape), "ext_crc32": crc}
            with open(self.tmp_npz, "wb") as fh:
                np.savez(
                    fh,
                    meta=np.frombuffer(json.dumps(meta).encode("utf-8"), np.uint8),
                    positions=np.asarray(u.positions, np.float64),
                    normals=np.asarray(u.normals, np.float64),
                    uvs=np.asarray(u.uvs, np.float64),
                    faces=np.asarray(u.faces, np.int64),
                    vmapping=np.asarray(u.vmapping, np.int64),
                )
            os.replace(self.tmp_ext, self.cache.ext_path(self.key))
            os.replace(self.tmp_npz, self.cache.path(self.key))  # the commit record
            self.tmp_ext = self.tmp_npz = None
            return True
        except OSError as exc:
            self._fail(exc)
            return False

    def abort(self) -> None:
        self.ext = None
        for tmp in (self.tmp_ext, self.tmp_npz):
            if tmp is not None:
                try:
                    os.unlink(tmp)
                except OSError:
                    pass
        self.tmp_ext = self.tmp_npz = None


def open_cache(cache: bool | None, cache_dir: str | os.PathLike | None) -> GeometryCache | None:
    """The GeometryCache a bake uses, or None.

    cache=None (the Python API's default) caches only when a cache_dir is
    given; True uses cache_dir or the default folder; False never caches.
    $BAKER_NO_CACHE=1 turns caching off everywhere."""
    if cache_disabled_by_env():
        return None
    if cache is None:
        cache = cache_dir is not None
    if not cache:
        return None
    return GeometryCache(cache_dir)


class GeometryLookup:
    """One bake's use of the cache: ``lookup`` before load, ``store`` after the
    gutter assignment; ``status``/``report()`` for the --json report.  With
    no cache (None) every call is a no-op and the bake runs in full."""

    def __init__(self, cache: GeometryCache | None, params):
        self.cache = cache
        self.params = params
        self.key: str | None = None
        self.hit = False
        self.stored = False
        self.corrupt = False
        self.error: str | None = None

    def lookup(self, mesh, timings: dict) -> Geometry | None:
        """The cached geometry of `mesh` (a path, MeshData or trimesh object), or None.
        Hashing and reading time goes to timings["cache"]."""
        if self.cache is None:
            return None
        import time

        from .mesh import MeshData, mesh_from_trimesh

        t0 = time.perf_counter()
        try:
            if isinstance(mesh, str | os.PathLike):
                if not os.path.isfile(mesh):
                    return None  # load_mesh reports the problem
                digest = "file:" + file_digest(mesh)
            else:
                md = mesh if isinstance(mesh, MeshData) else mesh_from_trimesh(mesh)
                digest = "arrays:" + mesh_digest(md)
        except OSError:
            return None
        finally:
            timings["cache"] = timings.get("cache", 0.0) + time.perf_counter() - t0
        t0 = time.perf_counter()
        self.key = geometry_key(digest, self.params)
        geom = self.cache.load(self.key, self.params.width, self.params.height)
        if geom is None and self.cache.last_error:
            self.corrupt = True
            self.error = self.cache.last_error
        self.hit = geom is not None
        timings["cache"] += time.perf_counter() - t0
        return geom

    def writer(self, uvmesh, notes: list) -> _TimedWriter | None:
        """A writer for this bake's entry (after a miss), or None."""
        if self.cache is None or self.key is None:
            return None
        w = self.cache.writer(self.key, uvmesh, notes, self.params.width, self.params.height)
        return _TimedWriter(self, w)

    @property
    def status(self) -> str:
        if self.cache is None:
            return "disabled"
        if self.hit:
            return "hit: load, unwrap, raster and gutter ids served from cache"
        if self.key is None:
            return "not used (mesh not readable)"
        what = "stored" if self.stored else "not stored"
        return f"miss ({'corrupt entry ignored, ' if self.corrupt else ''}{what})"

    def report(self) -> dict:
        if self.cache is None:
            return {"enabled": False}
        return {"enabled": True, "dir": self.cache.root, "key": self.key, "hit": self.hit,
                "stored": self.stored, "corrupt_entry_ignored": self.corrupt}


class _TimedWriter:
    """GeometryWriter calls that record their time and outcome for a bake."""

    def __init__(self, lookup: GeometryLookup, writer: GeometryWriter):
        self.lookup, self.w = lookup, writer

    def write_band(self, r0: int, ext: np.ndarray, timings: dict) -> None:
        import time

        t0 = time.perf_counter()
        self.w.write_band(r0, ext)
        timings["cache"] = timings.get("cache", 0.0) + time.perf_counter() - t0

    def commit(self, timings: dict) -> None:
        import time

        t0 = time.perf_counter()
        self.lookup.stored = self.w.commit()
        if not self.lookup.stored:
            self.lookup.error = self.w.cache.last_error
        timings["cache"] = timings.get("cache", 0.0) + time.perf_counter() - t0

    def abort(self) -> None:
        self.w.abort()
