"""Content-keyed geometry cache: the unwrap and the rasterized geometry buffer.

A bake's geometry (the UV mesh xatlas made, and per texel the triangle that
covers it or, in the gutter, the triangle whose plane it continues) depends
on the mesh's content, the UV mode, the resolution and the margin only, not
on any brick, colour or light parameter.  It is stored here so that a
re-bake with new shading parameters skips load, repair, unwrap, raster and
the gutter assignment.

- ``policy``: whether to cache and where (``--cache-dir``, else
  ``$BAKER_CACHE_DIR``, else ``$XDG_CACHE_HOME/brick-baker``, else
  ``~/.cache/brick-baker``; ``$BAKER_NO_CACHE``), and reaping the
  temporary files a killed run left.
- ``keys``: content digests and the geometry key.
- ``entry``: the entry format, its reader and its band-by-band writer.
- ``charts_entry``: the charts entry kind (charts apart from packing, keyed
  by geometry and chart options only).
- ``lookup``: one bake's use of the cache, and its report.
"""

from .charts_entry import ChartsCache
from .entry import FORMAT, Geometry, GeometryCache, GeometryWriter
from .keys import file_digest, geometry_key, mesh_digest, sources_digest
from .lookup import GeometryLookup
from .policy import cache_disabled_by_env, default_cache_dir, open_cache, sweep_cache_temps

__all__ = ["ChartsCache", "FORMAT", "Geometry", "GeometryCache", "GeometryWriter", "GeometryLookup",
           "file_digest", "geometry_key", "mesh_digest", "sources_digest",
           "cache_disabled_by_env", "default_cache_dir", "open_cache", "sweep_cache_temps"]
