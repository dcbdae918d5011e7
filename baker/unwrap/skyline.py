"""The skyline layout on an OpenCL CPU device (kernels/skyline.cl).

The same placements as :func:`baker.unwrap.layouts.numpy_skyline_layout`,
its NumPy twin, exactly (integer cells, the same leftmost-lowest rule and
the same tallest, widest, index order: tests/test_skyline.py compares them
for equality).  A layout is one sequential pass over the boxes, so it runs
as one work-item, on a CPU device: the bake's own when it is a CPU
(``device.cpu_device``), so a bake starts no second context for it.  A
search lays out the same boxes some twenty times; a layout of 3,000 boxes
takes about a millisecond here, 70 ms in the twin's Python loop.
"""

from __future__ import annotations

import numpy as np

# With no CPU device in the process yet (a bake on a GPU, a script that
# only packs), the layout starts one of its own for this many boxes and
# more; fewer are laid out by the twin, whose search of them costs less
# than a context's start and the kernel's build (0.2-0.3 s together).
OWN_CONTEXT_BOXES = 1000

# whether the kernel builds on a device: {device.Device: bool}
_BUILT: dict = {}


def layout_device(boxes: int = OWN_CONTEXT_BOXES):
    """The device.Device a layout of `boxes` boxes runs on, or None (no
    OpenCL CPU device, none yet and too few boxes to start one, or the
    kernel does not build there): the NumPy twin then."""
    from ..device import cpu_device

    dev = cpu_device(create=boxes >= OWN_CONTEXT_BOXES)
    if dev is None:
        return None
    if dev not in _BUILT:
        try:
            dev.kernel("skyline.cl", "skyline")
            _BUILT[dev] = True
        except (RuntimeError, dev.cl.Error):  # a driver that cannot build it: the twin
            _BUILT[dev] = False
    return dev if _BUILT[dev] else None


def runs_on(device) -> bool:
    """Whether the layout would run on `device` (a device.Device): a CPU."""
    return device.is_cpu


def device_layout(device, fx: np.ndarray, fy: np.ndarray, last: np.ndarray, ny: np.ndarray,
                  cells: int, s: int, height: int) -> np.ndarray | None:
    """The layout of boxes in placement order on `device` (a device.Device):
    fx, fy (B,) cells each box takes with its gap, last (B,) the last cell
    it may start at (>= 0), ny (B,) its height in texels (<= height), all
    int32; `cells` the skyline's width in cells of `s` texels.  Returns (B, 2)
    int32 lower-left cell of each box, or None if they do not fit."""
    cl = device.cl
    b = fx.size
    q, ctx = device.queue, device.context
    flags = cl.mem_flags
    ins = [cl.Buffer(ctx, flags.READ_ONLY | flags.COPY_HOST_PTR,
                     hostbuf=np.ascontiguousarray(a, np.int32)) for a in (fx, fy, last, ny)]
    scratch = [cl.Buffer(ctx, flags.READ_WRITE, 4 * (cells + 1)) for _ in range(3)]
    at_buf = cl.Buffer(ctx, flags.WRITE_ONLY, 8 * b)
    placed_buf = cl.Buffer(ctx, flags.WRITE_ONLY, 4)
    device.kernel("skyline.cl", "skyline")(
        q, (1,), (1,), *ins, np.int32(b), np.int32(cells), np.int32(s), np.int64(height),
        *scratch, at_buf, placed_buf)
    placed = np.zeros(1, np.int32)
    cl.enqueue_copy(q, placed, placed_buf)
    if int(placed[0]) < b:
        return None
    at = np.empty((b, 2), np.int32)
    cl.enqueue_copy(q, at, at_buf)
    return at
