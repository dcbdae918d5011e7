"""The UV mesh's OBJ lines made on the OpenCL device (kernels/obj_text.cl),
byte for byte what Python's ``%`` formatting writes.

A 1.3M-face mesh's OBJ holds 5 M coordinates and 1.3 M face lines.
Python formats the coordinates one by one: 1.9 s of CPU for that mesh, all
of it holding the GIL on the writer's thread while the bake's own threads
wait for it (its cold bake at 1024² took 1.7-2.2 s less with the
coordinates left out).  The kernel writes every line into a slot of its
own, one work-item a line, and copies them one after the other; the host
formats only what the kernel leaves to it (NaN, infinities, numbers far
outside the kernel's exact range: see obj_text.cl) and then takes the
chunk with those lines in place.

The device is the one the process already has (the bake's: a CPU device
first, with float64); without one, or without float64, the caller formats
by Python (``mesh_writers._rows``)."""

from __future__ import annotations

import numpy as np

PROGRAM = "obj_text.cl"
CHUNK = 1 << 18  # lines a launch: a slot buffer of 20 MB at most
# Fewer lines than this are Python's: it formats them in a few ms, less than
# the device's launches and copies (and a small bake then loads no program).
DEVICE_ROWS = 1 << 14
# A mesh file this big likely has DEVICE_ROWS vertices (a plain OBJ's vertex
# line is 25-40 bytes, a binary PLY's vertex and face 25-30): the bake
# builds the program beside the load (bake.mesh_programs).
LIKELY_ROWS_BYTES = 1 << 19


def text_device():
    """The device to format on: one this process already made (a CPU one
    first), with float64; None when there is none, or when it has run a
    user's pattern file (a kernel that may never return would hold the
    device, and the writer's thread would wait on it past a Ctrl-C)."""
    from ..device import existing_device

    device = existing_device(fp64=True)
    return None if device is None or device.user_kernels else device


def _number_slot(cols: int, precision: int) -> int:
    # "vt" + cols * (" " + the longest number the kernel writes: a sign,
    # "0.000" and `precision` digits; a %f's 9 whole digits, point and
    # decimals) + "\n"
    return 3 + cols * (precision + 12)


def number_lines(device, head: str, arr: np.ndarray, kind: str, precision: int) -> bytes:
    """The lines ``head v0 v1 ...`` of arr (N, K) float64, each value as
    ``'%.{precision}{kind}'`` writes it (kind "g" or "f"), one line a row,
    as ASCII.  head: one or two letters; K 1..3."""
    values = np.ascontiguousarray(arr, np.float64)
    n, cols = values.shape
    head_codes = [ord(c) for c in head] + [0]
    slot = _number_slot(cols, precision)
    line = head + f" %.{precision}{kind}" * cols + "\n"

    def launch(cl, queue, prog, lo, hi, text, length):
        buf = cl.Buffer(queue.context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR,
                        hostbuf=values[lo:hi])
        kernel = cl.Kernel(prog, "number_lines")
        kernel(queue, *_grid(hi - lo), buf, np.int32(hi - lo), np.int32(cols),
               np.int32(kind == "f"), np.int32(precision), np.uint8(head_codes[0]),
               np.uint8(head_codes[1]), np.int32(slot), text, length)

    return _lines(device, n, slot, launch, lambda rows: [line % tuple(r) for r in
                                                         values[rows].tolist()])


def face_lines(device, faces: np.ndarray) -> bytes:
    """``f a/a/a b/b/b c/c/c`` for each row of faces (F, 3) int, 1-based
    (positive): what ``%d`` writes, as ASCII."""
    f = np.ascontiguousarray(faces, np.int64)
    n = f.shape[0]
    if n == 0:
        return b""
    width = len(str(int(f.max())))
    slot = 2 + 9 * (width + 1)

    def launch(cl, queue, prog, lo, hi, text, length):
        buf = cl.Buffer(queue.context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR,
                        hostbuf=f[lo:hi])
        kernel = cl.Kernel(prog, "face_lines")
        kernel(queue, *_grid(hi - lo), buf, np.int32(hi - lo), np.int32(slot), text, length)

    return _lines(device, n, slot, launch, None)


def _grid(n: int):
    from ..device import grid_1d

    return grid_1d(n)


def _lines(device, n: int, slot: int, launch, by_host) -> bytes:
    """Every chunk's lines: `launch` writes lines lo..hi into slots, the host
    fills those the kernel left (by_host(rows) -> their text) and the
    slots are squeezed together."""
    cl = device.cl
    prog = device.program(PROGRAM)
    # a queue of its own: the writer runs beside the bake's kernels, and
    # these lines need not wait behind them on the bake's queue
    queue = cl.CommandQueue(device.context, device.device)
    parts = []
    mf = cl.mem_flags
    for lo in range(0, n, CHUNK):
        hi = min(n, lo + CHUNK)
        m = hi - lo
        text = cl.Buffer(device.context, mf.READ_WRITE, m * slot)
        length = cl.Buffer(device.context, mf.READ_WRITE, 4 * m)
        launch(cl, queue, prog, lo, hi, text, length)
        lens = np.empty(m, np.int32)
        _read(cl, queue, lens, length)
        left = np.flatnonzero(lens < 0)
        if left.size:
            parts.append(_with_host_lines(cl, queue, text, lens, left, lo, slot, by_host))
            continue
        offset = np.zeros(m, np.int64)
        np.cumsum(lens[:-1], out=offset[1:])
        total = int(offset[-1]) + int(lens[-1])
        out = cl.Buffer(device.context, mf.WRITE_ONLY, max(1, total))
        off_buf = cl.Buffer(device.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=offset)
        cl.Kernel(prog, "squeeze")(queue, *_grid(m), text, length, off_buf, np.int32(m),
                                    np.int32(slot), out)
        host = np.empty(total, np.uint8)
        _read(cl, queue, host, out)
        parts.append(host.tobytes())
    return b"".join(parts)


def _read(cl, queue, host: np.ndarray, buf) -> None:
    """buf into host once the queue's kernels are done (the bake's own
    kernels all return: text_device takes no device that runs a user's)."""
    cl.enqueue_copy(queue, host, buf)


def _with_host_lines(cl, queue, text, lens, left, lo, slot, by_host) -> bytes:
    """A chunk where the kernel left lines `left` (chunk rows) to the host:
    its slots read back, those lines put in by Python."""
    m = lens.shape[0]
    slots = np.empty((m, slot), np.uint8)
    _read(cl, queue, slots, text)
    extra = [s.encode("ascii") for s in by_host(left + lo)]
    pieces, start = [], 0
    for row, line in zip(left.tolist(), extra, strict=True):
        pieces.append(_squeezed(slots[start:row], lens[start:row]))
        pieces.append(line)
        start = row + 1
    pieces.append(_squeezed(slots[start:], lens[start:]))
    return b"".join(pieces)


def _squeezed(slots: np.ndarray, lens: np.ndarray) -> bytes:
    if lens.size == 0:
        return b""
    return slots[np.arange(slots.shape[1])[None, :] < lens[:, None]].tobytes()
