"""Progress of long work: a tqdm bar on a terminal, a heartbeat log line elsewhere.

tqdm hides itself when stderr is not a terminal (CI logs, ``dvc repro > log``), which left CI
silent for a quarter of an hour at a time. :class:`Progress` draws the bar on a terminal and
otherwise logs ``desc: k/n unit (p %), elapsed, ETA`` at the start, every ``every_s`` seconds
(``LEEWAY_HEARTBEAT_S``, default 60) and at the end.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from collections.abc import Iterable, Iterator

log = logging.getLogger("leeway.progress")


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


class Progress:
    def __init__(self, total: float, desc: str, unit: str = "it", enabled: bool = True, leave: bool = True,
                 every_s: float | None = None, tty: bool | None = None):
        self.total, self.n, self.desc, self.unit = total, 0.0, desc, unit
        self.enabled = enabled
        self.every_s = float(os.environ.get("LEEWAY_HEARTBEAT_S", 60)) if every_s is None else every_s
        self._t0 = self._last = time.perf_counter()
        self._postfix = ""
        tty = sys.stderr.isatty() if tty is None else tty
        self._bar = None
        if enabled and tty:
            from tqdm import tqdm
            self._bar = tqdm(total=total, desc=desc, unit=unit, leave=leave)
        elif enabled:
            self._beat("started")

    def _beat(self, what: str = "") -> None:
        el = time.perf_counter() - self._t0
        pct = f" ({100 * self.n / self.total:.0f} %)" if self.total else ""
        eta = f", ETA {_clock(el * (self.total - self.n) / self.n)}" if self.total and 0 < self.n < self.total else ""
        post = f" [{self._postfix}]" if self._postfix else ""
        log.info("%s: %g/%g %s%s, %s elapsed%s%s%s", self.desc, round(self.n, 1), self.total, self.unit, pct,
                 _clock(el), eta, post, f" ({what})" if what else "")
        self._last = time.perf_counter()

    def _tick(self) -> None:
        if self._bar is None and self.enabled and time.perf_counter() - self._last >= self.every_s:
            self._beat()

    def update(self, k: float = 1) -> None:
        self.set_n(self.n + k)

    def set_n(self, n: float) -> None:
        self.n = n
        if self._bar is not None:
            self._bar.n = n
            self._bar.refresh()
        self._tick()

    def set_total(self, total: float) -> None:
        """A new estimate of the total (e.g. the early-stopping horizon of a training run)."""
        self.total = total
        if self._bar is not None:
            self._bar.total = total
            self._bar.refresh()

    def set_postfix(self, **values) -> None:
        self._postfix = ", ".join(f"{k}={v}" for k, v in values.items())
        if self._bar is not None:
            self._bar.set_postfix(**values)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self.enabled:
            self._beat("done")
        self.enabled = False

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def track(items: Iterable, desc: str, unit: str = "it", total: int | None = None, **kw) -> Iterator:
    """Iterate ``items`` with a :class:`Progress`."""
    items = list(items) if total is None else items
    with Progress(len(items) if total is None else total, desc, unit, **kw) as p:
        for item in items:
            yield item
            p.update()
