"""A terminal line that says which stage runs, for how long, and how far.

Every stage that can take more than a second (load, unwrap, raster, the
shading of the bands, writing) shows here, refreshed twice a second, so a
long unwrap is never silent. The CLI uses it on a terminal only; the Python
API takes any callable that wraps the band iterator (e.g. tqdm), and calls
``stage(name, done, total)`` on it where it has one.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterable, Iterator
from typing import TextIO


class StageProgress:
    """One tqdm line: ``bake: unwrap 12/40 pieces 00:03``."""

    def __init__(self, file: TextIO = sys.stderr, refresh: float = 0.5):
        from tqdm import tqdm

        self.bar = tqdm(total=None, desc="bake", bar_format="{desc} {elapsed}", leave=False,
                        file=file)
        self._name, self._count = "", ""
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._tick, args=(refresh,), daemon=True)
        self._thread.start()

    def _tick(self, every: float) -> None:
        while not self._stop.wait(every):
            with self._lock:
                self.bar.refresh()

    def _show(self) -> None:
        with self._lock:
            self.bar.set_description_str(f"bake: {self._name}{self._count}", refresh=True)

    def stage(self, name: str, done: int | None = None, total: int | None = None,
              unit: str = "") -> None:
        """The stage running now, with done of total units where it counts them."""
        if name != self._name or done is not None:
            self._name = name
            self._count = "" if done is None else f" {done}/{total} {unit}".rstrip()
            self._show()

    def __call__(self, bands: Iterable[int]) -> Iterator[int]:
        """Wrap the band iterator: shade + write, band i of n."""
        starts = list(bands)
        for i, r0 in enumerate(starts):
            self.stage("shade and write", i, len(starts), "bands")
            yield r0
        self.stage("write", len(starts), len(starts), "bands")

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.bar.close()
