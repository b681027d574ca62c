"""The progress of a batch (or a turntable), counted in frames: a tqdm bar with the rate and ETA
on a terminal; elsewhere (a log file, CI) one line at every further 10 % of the frames, with the
ETA, or nothing when the command asks for quiet."""
from __future__ import annotations

import sys
import time

PROG = "renderer"


def _clock(seconds: float) -> str:
    seconds = int(round(max(seconds, 0.0)))
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


class Progress:
    """Frames done out of `total`, `done` of them already before this run (skipped, they do
    not count towards the rate). `update(n)` adds n frames, `close()` ends the bar. Writes to
    `stream` (default stderr); `enabled=False` writes nothing. `label` names the command
    ("renderer: batch"); `log_lines=False` writes nothing when `stream` is not a terminal."""

    def __init__(self, total: int, done: int = 0, stream=None, enabled: bool = True,
                 label: str = "batch", log_lines: bool = True):
        self.stream = sys.stderr if stream is None else stream
        self.label = label
        self.total, self.done, self.start_done = total, done, done
        self.failed = 0
        self.enabled = enabled and total > done
        self.start = time.perf_counter()
        self.bar = None
        self.next_tenth = done * 10 // max(total, 1) + 1
        if self.enabled and _isatty(self.stream):
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=done, unit="frame", desc=f"{PROG}: {label}",
                            file=self.stream, dynamic_ncols=True, smoothing=0.1)
        elif not log_lines:
            self.enabled = False

    def update(self, frames: int, failed: bool = False) -> None:
        self.done += frames
        if failed:
            self.failed += frames
        if not self.enabled:
            return
        if self.bar is not None:
            if failed:
                self.bar.set_postfix_str(f"{self.failed} failed")
            self.bar.update(frames)
            return
        tenth = self.done * 10 // max(self.total, 1)
        if tenth >= self.next_tenth:
            self.next_tenth = tenth + 1
            elapsed = time.perf_counter() - self.start
            rate = (self.done - self.start_done) / elapsed if elapsed > 0 else 0.0
            eta = (self.total - self.done) / rate if rate > 0 else 0.0
            failed = f", {self.failed} failed" if self.failed else ""
            print(f"{PROG}: {self.label}: {self.done}/{self.total} frames ({100 * self.done // self.total} %"
                  f"{failed}), {rate:.1f} frames/s, ETA {_clock(eta)}",
                  file=self.stream, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _isatty(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False
