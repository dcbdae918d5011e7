"""One way to time a bake's stages: ``with clock("shade"): ...``."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager


class StageClock:
    """Seconds per named stage, summed over every block timed under that name.

    A stage can be entered many times (once per band); ``seconds`` holds the
    totals in the order the names were given."""

    def __init__(self, names: tuple[str, ...], on_enter: Callable[[str], None] | None = None):
        self.seconds: dict[str, float] = dict.fromkeys(names, 0.0)
        self.on_enter = on_enter  # e.g. a progress line naming the stage

    @contextmanager
    def __call__(self, name: str) -> Iterator[None]:
        if self.on_enter is not None:
            self.on_enter(name)
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t0

    def total(self) -> float:
        return sum(self.seconds.values())
