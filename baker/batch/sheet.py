"""The batch contact sheet (``bake batch ... --contact-sheet SHEET.png``):
every baked (or up-to-date) job's preview in a grid, each with its name.

Each job is drawn from the files it wrote (its UV mesh and colour texture),
with its own camera and parameters (baker/preview/draw.py), so skipped jobs
appear too.  During a batch each job is drawn as soon as it finishes, on a
thread of the batch's own process (``SheetViews``: that process only waits
on its workers meanwhile), so that after the last job only the grid is left
to compose.  The sheet is composed with OpenImageIO's ImageBufAlgo (over a
neutral grey, labels by render_text) and written atomically as an 8-bit
sRGB PNG.
"""

from __future__ import annotations

import math
import os

from ..errors import BakeInputError
from ..io.mesh_writers import default_mesh_out
from .keys import job_params
from .manifest import Job

TILE = (256, 256)  # default preview size per job
LABEL_H = 24  # pixels under each tile for its name
BACKGROUND = (0.18, 0.18, 0.18, 1.0)


def job_view(job: Job, report: dict, size: tuple[int, int], device):
    """(name, (H, W, 4) float32 preview or None, note) of one job."""
    from ..preview.draw import read_texture, render_views, udim_view
    from ..unwrap.udim import PATTERN, tile_path

    name = os.path.basename(job.out)
    mesh_path = default_mesh_out(job.out) if job.mesh_out is None else job.mesh_out
    if report["status"] == "failed" or not mesh_path:
        return name, None, "failed" if report["status"] == "failed" else "no UV mesh"
    try:
        from ..io.mesh import load_mesh

        mesh = load_mesh(mesh_path)
        params = job_params(job)
        if params.udim:  # its tiles, side by side as one texture
            mesh, texture = udim_view(mesh, tile_path(job.out, PATTERN))
        else:
            texture = read_texture(job.out)
        views = render_views(device, mesh, params, size, ("texture",), texture)
        return name, views["texture"], ""
    except (BakeInputError, OSError) as exc:
        return name, None, str(exc).splitlines()[0][:40]


def job_views(jobs: list[Job], reports: list[dict], size: tuple[int, int], device):
    """[(name, (H, W, 4) float32 preview or None, note)] in manifest order."""
    return [job_view(job, report, size, device)
            for job, report in zip(jobs, reports, strict=True)]


class SheetViews:
    """The contact sheet of a running batch: each job's view drawn on one
    thread of this process as the job's report arrives (``add``), the device
    opened there first, so that ``write`` after the last job only composes
    the grid.  A batch's own process only waits on its workers while they
    bake, so the drawing costs the batch no time of its own."""

    def __init__(self, size: tuple[int, int] = TILE, device=None):
        from concurrent.futures import ThreadPoolExecutor

        self.size = size
        self.thread = ThreadPoolExecutor(1, thread_name_prefix="contact-sheet")
        self.device = self.thread.submit(_open_device, device)
        self.views: dict[int, object] = {}

    def add(self, job: Job, report: dict) -> None:
        """Draw this finished (or skipped, or failed) job's view."""
        self.views[job.index] = self.thread.submit(
            lambda: job_view(job, report, self.size, self.device.result()))

    def write(self, path: str, jobs: list[Job]) -> dict:
        """Compose and write the sheet of `jobs` (each one added before);
        {"path", "jobs" drawn, "missing" names}."""
        import OpenImageIO as oiio

        from ..preview.draw import write_png

        views = [self.views[job.index].result() for job in jobs]
        write_png(path, compose(views, self.size).get_pixels(oiio.FLOAT))
        return {"path": path, "jobs": sum(v[1] is not None for v in views),
                "missing": [v[0] for v in views if v[1] is None]}

    def close(self) -> None:
        """Stop drawing (what is queued is dropped; a view being drawn ends)."""
        self.thread.shutdown(wait=True, cancel_futures=True)


def _open_device(device):
    from ..device import get_device

    return device or get_device(None)


def compose(views: list, size: tuple[int, int], columns: int | None = None):
    """An OpenImageIO ImageBuf (RGBA float): the previews over grey in a
    grid of `columns` (default ~square), each name rendered beneath it."""
    import OpenImageIO as oiio
    from OpenImageIO import ImageBufAlgo as iba

    w, h = size
    cols = columns or max(1, math.ceil(math.sqrt(len(views))))
    rows = max(1, math.ceil(len(views) / cols))
    cell_h = h + LABEL_H
    sheet = iba.fill(BACKGROUND, oiio.ROI(0, cols * w, 0, rows * cell_h, 0, 1, 0, 4))
    for k, (name, pixels, note) in enumerate(views):
        x, y = (k % cols) * w, (k // cols) * cell_h
        if pixels is not None:
            tile = oiio.ImageBuf(pixels)
            # un-premultiplied preview -> premultiplied for `over`
            iba.premult(tile, tile)
            iba.paste(sheet, x, y, 0, 0, iba.over(tile, iba.fill(BACKGROUND, tile.roi)))
        label = f"{name} ({note})" if note else name
        most = max(8, w // 8)  # characters of the 14-pixel font that fit the tile
        if len(label) > most:
            label = label[:most - 3] + "..."
        iba.render_text(sheet, x + 6, y + h + LABEL_H - 7, label, 14, "", (1, 1, 1, 1))
    return sheet


def write_contact_sheet(path: str, jobs: list[Job], reports: list[dict],
                        size: tuple[int, int] = TILE, device=None) -> dict:
    """Draw and write the sheet of finished jobs; {"path", "jobs" drawn,
    "missing" names}."""
    sheet = SheetViews(size, device)
    try:
        for job, report in zip(jobs, reports, strict=True):
            sheet.add(job, report)
        return sheet.write(path, jobs)
    finally:
        sheet.close()
