"""The geometry cache's entry format: reading and writing one entry.

An entry is two files, written under temporary names in the cache folder and
renamed into place (baker/io/files.py), the record last, so concurrent writers
of one key cannot interleave and a reader sees a whole entry or none.  An
entry that fails to read (truncated, corrupt, wrong key, wrong shapes, a
checksum that does not match) is ignored, and the bake's rebuild replaces it.
The ext ids are read through a memory map, band by band, like the rest of a
bake, so a warm bake's memory stays bounded too.
"""

from __future__ import annotations

import json
import os
import zipfile
import zlib
from dataclasses import dataclass, field

import numpy as np

from ..io.files import Transaction, sweep_dead_temps
from ..paths import default_cache_dir
from ..unwrap.atlas import UVMesh
from ..version import __version__
from .size import DEFAULT_MAX, prune, touch

FORMAT = 1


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

    def __init__(self, root: str | os.PathLike | None = None,
                 max_bytes: int | None = DEFAULT_MAX):
        self.root = os.path.abspath(os.fspath(root)) if root else default_cache_dir()
        self.folder = os.path.join(self.root, "geometry")
        self.last_error: str | None = None
        # the size cap (baker/cache/size.py; None: unlimited), applied after each store
        self.max_bytes = max_bytes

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
            geom = self._read(key, width, height)
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
            self.last_error = f"ignored a corrupt cache entry {path} ({type(exc).__name__}: " \
                f"{str(exc)[:80]}); rebuilt it"
            return None
        touch(path)  # used now: the last to be evicted
        return geom

    def _read(self, key: str, width: int, height: int) -> Geometry:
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
    renames it into place; any failure to write disables it quietly.

    ``committed`` says whether the entry was stored; ``error`` why not."""

    def __init__(self, cache: GeometryCache, key: str, uvmesh, notes: list, width: int,
                 height: int):
        self.cache, self.key, self.uvmesh = cache, key, uvmesh
        self.notes = list(notes)
        self.shape = (height, width)
        self.ext = None
        self.ok = True
        self.committed = False
        self.error: str | None = None
        # staged in this order, so the .npz, the entry's commit record, is renamed last
        self.txn = Transaction()
        try:  # staging makes the folder: a cache path that cannot be one fails here
            self.tmp_ext = self.txn.stage(cache.ext_path(key))
            self.tmp_npz = self.txn.stage(cache.path(key))
            os.makedirs(cache.folder, exist_ok=True)
            sweep_dead_temps(cache.folder)
            self.ext = np.lib.format.open_memmap(self.tmp_ext, mode="w+", dtype=np.int32,
                                                 shape=self.shape)
        except OSError as exc:
            self._fail(exc)

    def _fail(self, exc: OSError) -> None:
        self.ok = False
        self.error = f"could not write the geometry cache in {self.cache.folder}: {exc}"
        self.cache.last_error = self.error
        self.abort()

    def write_band(self, r0: int, ext: np.ndarray) -> None:
        """ext: (rows, W) int32 ext ids of rows r0 : r0 + rows."""
        if self.ok:
            self.ext[r0 : r0 + ext.shape[0]] = ext

    def commit(self) -> bool:
        """Write the record and rename the entry into place; True if stored."""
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
            self.txn.commit()
        except OSError as exc:
            self._fail(exc)
            return False
        self.committed = True
        prune(self.cache.folder, self.cache.max_bytes, keep=self.key)
        return True

    def abort(self) -> None:
        self.ext = None
        self.txn.abort()
