"""Push-pull fill on the OpenCL device (kernels/fill.cl).

The same fill as :func:`baker.reference.gutter.push_pull` (its NumPy twin), run on
the shaded colour while it is still in device memory: a bake then needs no
host pass over the image for it.  The sums are the twin's, in its order;
only the division may round differently on a device whose float division
is not correctly rounded.
"""

from __future__ import annotations

import numpy as np


def pyramid_shapes(h: int, w: int) -> list[tuple[int, int]]:
    """Shapes of pyramid levels 1.. (halved, rounding up) down to (1, 1)."""
    shapes = []
    while True:
        h, w = (h + 1) // 2, (w + 1) // 2
        shapes.append((h, w))
        if (h, w) == (1, 1):
            return shapes


def enqueue_push_pull(device, color_buf, ext_buf, h: int, w: int, pool=None) -> None:
    """Enqueue the fill of color_buf in place.

    color_buf: (h, w, 4) float32 RGB + coverage on the device (RGB of
    texels whose ext id is 0 is replaced, coverage kept); ext_buf: (h, w)
    int32 ext ids (0 = unknown).  Uses device.queue (in order): anything
    enqueued after it sees the filled colour.  pool: a device.BufferPool
    to take the pyramid's levels from (kept for the next band), else new."""
    cl = device.cl
    q, ctx = device.queue, device.context
    shapes = pyramid_shapes(h, w)
    if pool is None:
        levels = [cl.Buffer(ctx, cl.mem_flags.READ_WRITE, 16 * a * b) for a, b in shapes]
    else:
        levels = [pool.get(f"fill level {i}", 16 * a * b) for i, (a, b) in enumerate(shapes)]
    k = {n: device.kernel("fill.cl", n) for n in ("pp_reduce0", "pp_reduce", "pp_pull",
                                                  "pp_fill")}
    i32 = np.int32
    h1, w1 = shapes[0]
    # (pp_reduce0 makes four level-1 texels a work-item)
    k["pp_reduce0"](q, (-(-w1 // 4), h1), None, color_buf, ext_buf, i32(h), i32(w), i32(h1),
                    i32(w1), levels[0])
    for i in range(len(shapes) - 1):
        (a, b), (a2, b2) = shapes[i], shapes[i + 1]
        k["pp_reduce"](q, (b2, a2), None, levels[i], i32(a), i32(b), i32(a2), i32(b2),
                       levels[i + 1])
    top = len(shapes) - 1
    for i in range(top, -1, -1):
        a, b = shapes[i]
        coarser = levels[i + 1] if i < top else levels[i]
        wc = shapes[i + 1][1] if i < top else b
        k["pp_pull"](q, (b, a), None, levels[i], i32(a), i32(b), coarser, i32(wc),
                     i32(i == top))
    k["pp_fill"](q, (-(-w // 4), h), None, color_buf, ext_buf, i32(h), i32(w), levels[0],
                 i32(w1))  # (four texels a work-item)


def push_pull_device(device, color: np.ndarray, ext: np.ndarray) -> np.ndarray:
    """Run the device fill on host arrays (for tests): color (H, W, 4) float32,
    ext (H, W) int32; returns the filled (H, W, 4) float32 copy."""
    cl = device.cl
    mf = cl.mem_flags
    h, w = ext.shape
    out = np.ascontiguousarray(color, np.float32).copy()
    cbuf = cl.Buffer(device.context, mf.READ_WRITE | mf.COPY_HOST_PTR, hostbuf=out)
    ebuf = cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR,
                     hostbuf=np.ascontiguousarray(ext, np.int32))
    enqueue_push_pull(device, cbuf, ebuf, h, w)
    cl.enqueue_copy(device.queue, out, cbuf)
    return out
