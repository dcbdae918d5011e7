"""One bake's use of the geometry cache: the lookup, the writer, the report."""

from __future__ import annotations

import os

from ..io.mesh import MeshData, mesh_from_trimesh
from .charts_entry import ChartsCache
from .entry import Geometry, GeometryCache, GeometryWriter
from .keys import charts_salt, file_digest, geometry_key, mesh_digest


class GeometryLookup:
    """One bake's use of the cache: ``lookup`` before load, ``writer`` after a
    miss (fed each band's ext ids, committed at the end), ``status`` and
    ``report()`` for the --json report.  With no cache (None) every call is a
    no-op and the bake runs in full."""

    def __init__(self, cache: GeometryCache | None, params):
        self.cache = cache
        self.params = params
        self.key: str | None = None
        self.hit = False
        self.corrupt = False
        self._lookup_error: str | None = None
        self._writer: GeometryWriter | None = None
        self._charts: ChartsCache | None = None

    def lookup(self, mesh) -> Geometry | None:
        """The cached geometry of `mesh` (a path, MeshData or trimesh object), or None."""
        if self.cache is None or self.params.texel_density is not None or self.params.udim:
            # the density decides the resolution only after the pack, and a
            # UDIM bake rasterizes tile by tile: neither keys a geometry entry
            # (their charts are still cached)
            return None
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
        self.key = geometry_key(digest, self.params)
        geom = self.cache.load(self.key, self.params.width, self.params.height)
        if geom is None and self.cache.last_error:
            self.corrupt = True
            self._lookup_error = self.cache.last_error
        self.hit = geom is not None
        return geom

    def writer(self, uvmesh, notes: list) -> GeometryWriter | None:
        """A writer for this bake's entry (after a miss), or None; the
        report follows its outcome."""
        if self.cache is None or self.key is None:
            return None
        self._writer = self.cache.writer(self.key, uvmesh, notes, self.params.width,
                                         self.params.height)
        return self._writer

    def charts_cache(self) -> ChartsCache | None:
        """The charts entries beside the geometry (a re-bake at another
        resolution, margin or density re-packs them), or None with no cache."""
        if self.cache is None:
            return None
        if self._charts is None:
            self._charts = ChartsCache(self.cache.folder, charts_salt(), self.cache.max_bytes)
        return self._charts

    @property
    def stored(self) -> bool:
        return self._writer is not None and self._writer.committed

    @property
    def error(self) -> str | None:
        """Why an entry was ignored or not stored, for the bake's warnings."""
        if self._writer is not None and self._writer.error:
            return self._writer.error
        if self._lookup_error is None and self._charts is not None:
            return self._charts.last_error
        return self._lookup_error

    @property
    def status(self) -> str:
        if self.cache is None:
            return "disabled"
        if self.hit:
            return "hit: load, unwrap, raster and gutter ids served from cache"
        if self.params.udim:
            return "charts only (--udim: tiles are rasterized afresh)"
        if self.params.texel_density is not None:
            return "charts only (--texel-density: the resolution follows the pack)"
        if self.key is None:
            return "not used (mesh not readable)"
        what = "stored" if self.stored else "not stored"
        return f"miss ({'corrupt entry ignored, ' if self.corrupt else ''}{what})"

    def report(self) -> dict:
        if self.cache is None:
            return {"enabled": False}
        return {"enabled": True, "dir": self.cache.root, "key": self.key, "hit": self.hit,
                "stored": self.stored, "corrupt_entry_ignored": self.corrupt}
