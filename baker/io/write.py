"""The write stage: the texture band by band and the UV mesh beside it,
staged under temporary names and renamed into place together on commit."""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..colour import encode_display
from .files import Transaction, as_write_error
from .mesh_writers import MeshTexture, mesh_format
from .textures import TextureSink, sibling
from .usd import GLTF_UNITS, SceneUnits


class OutputWriter:
    """Everything one bake writes.

    texture: path or None (nothing is written); mesh_out: UV mesh path or ""
    (none); units: the stage metadata a USD mesh declares.  ``write_band``
    takes colour (rows, W, 4) float32 display RGB + coverage and the extra
    outputs of those rows; ``commit`` renames every file into place and
    returns their paths; ``abort`` removes them all, so a failed bake leaves
    earlier files untouched."""

    def __init__(self, texture: str | None, mesh_out: str, uvmesh, params,
                 aov_names: tuple[str, ...], header: dict, keeps_color: bool,
                 units: SceneUnits = GLTF_UNITS, outer: Transaction | None = None,
                 siblings: Callable[..., str] = sibling):
        self.texture, self.mesh_out, self.uvmesh = texture, mesh_out, uvmesh
        # with `outer` (a UDIM bake's tiles), commit hands the staged files to
        # it, so every tile is renamed into place together
        self.outer = outer
        self.mesh_fmt = mesh_format(mesh_out) if texture is not None and mesh_out else None
        self.txn, self.mesh_txn = Transaction(), Transaction()
        self.pool = ThreadPoolExecutor(1)
        self.sink = self.mesh_job = self.glb_rgb = None
        if texture is None:
            return
        self.mesh_texture = MeshTexture(texture, raw=bool(params.raw), units=units)
        w, h = params.width, params.height
        try:
            if self.mesh_fmt is not None and not self.mesh_fmt.embeds_texture:
                # the OBJ (or USD layer) is formatted while the bands shade and encode
                self.mesh_job = self.pool.submit(self.mesh_fmt.write, self.mesh_txn, mesh_out,
                                                 uvmesh, self.mesh_texture)
            elif (self.mesh_fmt is not None and self.mesh_fmt.needs_rgb(texture)
                  and not keeps_color):
                self.glb_rgb = np.zeros((h, w, 3), np.uint8)  # the GLB embeds an 8-bit copy
            self.sink = TextureSink(self.txn, texture, w, h, params, aov_names, header,
                                    siblings)
        except BaseException:
            self.abort()
            raise

    def device_encoding(self):
        """The texture's DeviceEncoding (textures.py), or None: the host encodes."""
        return None if self.sink is None else self.sink.device_encoding()

    @property
    def needs_color(self) -> bool:
        """Whether write_band needs the float colour beside device-encoded pixels."""
        return self.glb_rgb is not None

    def write_band(self, r0: int, color: np.ndarray | None, aovs: dict,
                   encoded: np.ndarray | None = None) -> None:
        if self.sink is not None:
            self.sink.write_band(r0, color, aovs, encoded)
        if self.glb_rgb is not None:
            self.glb_rgb[r0 : r0 + color.shape[0]] = encode_display(color[..., :3], 8)

    def commit(self, color: np.ndarray | None) -> list[str]:
        """color: the whole (H, W, 4) image when the bake kept it, else None.
        A write the system refuses (a full disk ...) raises BakeWriteError."""
        try:
            return self._commit(color)
        except OSError as exc:
            refused = self._refused(exc)
            if refused is None:
                raise
            raise refused from None

    def _refused(self, exc: OSError):
        """The BakeWriteError naming the file an OSError of a writer was
        writing (the UV mesh's unless its filename says otherwise), or None."""
        final = self.mesh_out
        for txn in (self.txn, self.mesh_txn):
            for tmp, f in txn.staged:
                if exc.filename is not None and os.path.abspath(os.fspath(exc.filename)) == tmp:
                    final = f
        staged = self.txn.staged_path(final) or self.mesh_txn.staged_path(final)
        return as_write_error(exc, final, staged)

    def _commit(self, color: np.ndarray | None) -> list[str]:
        if self.sink is None:
            self.pool.shutdown()
            return []
        outputs = self.sink.close()
        self.sink = None
        if self.mesh_fmt is not None and self.mesh_fmt.embeds_texture:
            outputs += self._write_embedding(color)
        elif self.mesh_fmt is not None:
            outputs += self.mesh_job.result()
            self.txn.adopt(self.mesh_txn)
        if self.outer is None:
            self.txn.commit()
        else:
            self.outer.adopt(self.txn)
        self.pool.shutdown()
        return outputs

    def _write_embedding(self, color: np.ndarray | None) -> list[str]:
        """Stage a UV mesh that holds the texture, now that it is written."""
        rgb = None
        if self.mesh_fmt.needs_rgb(self.texture):
            rgb = self.glb_rgb if self.glb_rgb is not None else encode_display(
                color[..., :3], 8)
        texture = MeshTexture(self.texture, self.mesh_texture.raw, self.mesh_texture.units,
                              staged=self.txn.staged_path(self.texture), rgb=rgb)
        return self.mesh_fmt.write(self.txn, self.mesh_out, self.uvmesh, texture)

    def abort(self) -> None:
        if self.sink is not None:
            self.sink.discard()
            self.sink = None
        if self.mesh_job is not None:
            self.mesh_job.exception()  # let it finish staging before the abort
        self.txn.abort()
        self.mesh_txn.abort()
        self.pool.shutdown()
