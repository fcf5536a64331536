"""Progress of long commands (``tdhl eval``, ``reproduce``, ``tune``): a bar with an ETA on a
terminal, plain throttled lines in a log, and a channel from worker processes.

Work is counted in *units* (evaluation trials, training control ticks). A worker process reports
the units it finishes with :func:`report`; the parent drains them from the queue it handed to
:func:`init_worker` and moves its :class:`Progress`. In the parent itself (a serial run),
:func:`local_sink` routes :func:`report` straight to the bar. Everything goes to stderr, so a
``--json`` command's stdout stays exactly one object.
"""

from __future__ import annotations

import contextlib
import queue as queue_mod
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any, TextIO

from tdhl.util import worker_init

_sink: Callable[[tuple[str, float]], None] | None = None
"""Where :func:`report` sends ``(tag, units)`` in this process (None: nowhere)."""
_tag = ""
"""The item (cell key) this process works on now; see :func:`tagged`."""


def report(units: float) -> None:
    """Say that ``units`` of work are finished (trials, ticks); a no-op without a sink."""
    if _sink is not None:
        _sink((_tag, float(units)))


@contextlib.contextmanager
def tagged(tag: str) -> Iterator[None]:
    """Reports made while the block runs belong to item ``tag`` (a cell's key)."""
    global _tag
    saved, _tag = _tag, tag
    try:
        yield
    finally:
        _tag = saved


@contextlib.contextmanager
def local_sink(progress: Progress) -> Iterator[None]:
    """Route :func:`report` in this process to ``progress`` while the block runs — and on to
    the sink that was there before (a worker's channel to its parent), so nested progress
    (an evaluation inside a reproduce cell) still reaches the outer bar."""
    global _sink
    saved = _sink

    def both(item: tuple[str, float]) -> None:
        progress.advance(item[1], item[0])
        if saved is not None:
            saved(item)

    _sink = both
    try:
        yield
    finally:
        _sink = saved


def init_worker(channel: Any | None = None) -> None:
    """Pool initializer: :func:`tdhl.util.worker_init`, then :func:`report` into ``channel``
    (a multiprocessing queue the parent drains with :func:`drain`)."""
    global _sink
    worker_init()
    _sink = None if channel is None else channel.put


def drain(channel: Any, progress: Progress, timeout_s: float = 0.0) -> None:
    """Move ``progress`` by every report waiting in ``channel`` (waiting up to ``timeout_s``
    for the first)."""
    block = timeout_s > 0
    while True:
        try:
            tag, units = channel.get(timeout=timeout_s) if block else channel.get_nowait()
        except (queue_mod.Empty, OSError, EOFError, ValueError):
            return
        progress.advance(float(units), str(tag))
        block = False


def format_duration(seconds: float) -> str:
    """``75`` → ``1m15s``; ``3725`` → ``1h02m``."""
    s = max(0, round(seconds))
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{(s % 3600) // 60:02d}m"


class Progress:
    """Progress over ``total`` units of work, shown as a tqdm bar on a terminal or as plain
    lines (at most one per ``every_s`` seconds, plus one per :meth:`finish`) otherwise.

    ``enabled=False`` shows nothing (the counts are still kept).
    """

    def __init__(
        self,
        total: float,
        desc: str,
        unit: str,
        enabled: bool = True,
        stream: TextIO | None = None,
        every_s: float = 10.0,
        tty: bool | None = None,
    ) -> None:
        self.total = max(float(total), 0.0)
        self.desc = desc
        self.unit = unit
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.every_s = every_s
        self.done = 0.0
        self.items_done = 0
        self.items_total = 0
        self.start = time.perf_counter()
        self._last_line = -1e9
        self._reported: dict[str, float] = {}
        self._bar: Any = None
        is_tty = tty if tty is not None else bool(getattr(self.stream, "isatty", bool)())
        if enabled and is_tty:
            from tqdm import tqdm

            self._bar = tqdm(
                total=self.total,
                desc=desc,
                unit=unit,
                file=self.stream,
                dynamic_ncols=True,
                smoothing=0.1,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} {unit} "
                "[{elapsed}<{remaining}]{postfix}",
            )
        elif enabled:
            self._line(force=True)

    def eta_s(self) -> float | None:
        """Seconds left at the rate so far (None before any work is done)."""
        if self.done <= 0:
            return None
        rate = self.done / max(time.perf_counter() - self.start, 1e-9)
        return max(self.total - self.done, 0.0) / rate

    def _line(self, force: bool = False, label: str = "") -> None:
        now = time.perf_counter()
        if not force and now - self._last_line < self.every_s:
            return
        self._last_line = now
        eta = self.eta_s()
        pct = 100.0 * self.done / self.total if self.total > 0 else 100.0
        items = f", {self.items_done}/{self.items_total} cells" if self.items_total else ""
        text = (
            f"{self.desc}: {pct:3.0f}% ({self.done:.0f}/{self.total:.0f} {self.unit}{items}), "
            f"{format_duration(now - self.start)} elapsed, ETA "
            f"{'?' if eta is None else format_duration(eta)}"
        )
        if label:
            text += f"  {label}"
        print(text, file=self.stream, flush=True)

    def advance(self, units: float, tag: str = "") -> None:
        """``units`` more of the work (of item ``tag``) are done."""
        units = min(units, max(self.total - self.done, 0.0))
        self._reported[tag] = self._reported.get(tag, 0.0) + units
        self.done += units
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(units)
        else:
            self._line()

    def finish(self, tag: str, units: float, label: str = "") -> None:
        """Item ``tag`` (a cell of ``units`` work) is finished: the part of it not reported yet
        is done, and (plain mode) a line names it."""
        self.items_done += 1
        rest = max(units - self._reported.pop(tag, 0.0), 0.0)
        self.done += min(rest, max(self.total - self.done, 0.0))
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(0)
            self._bar.n = self.done
            if self.items_total:
                self._bar.set_postfix_str(f"{self.items_done}/{self.items_total} cells")
            self._bar.refresh()
        else:
            self._line(force=True, label=label)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
