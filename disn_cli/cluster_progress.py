"""What ``disn batch`` says on stderr: the progress line (done / failed / skipped, rate, ETA),
error and warning lines, and the summary at the end of a run.
"""

from __future__ import annotations

import sys
import time


def _one_line(message: str) -> str:
    return "".join(c.encode("unicode_escape").decode("ascii") if ord(c) < 32 or ord(c) == 127 else c for c in message)


def _error_line(message: str) -> None:
    sys.stderr.write(f"disn: error: {_one_line(message)}\n")
    sys.stderr.flush()


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds >= 3600:
        return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m"
    if seconds >= 60:
        return f"{seconds // 60}m{seconds % 60:02d}s"
    return f"{seconds}s"


class Progress:
    """done / failed / skipped, rate and ETA on stderr: one updated line on a terminal, a plain
    line every ``interval`` seconds otherwise."""

    def __init__(self, total: int, quiet: bool):
        self.total = total
        self.quiet = quiet
        self.tty = sys.stderr.isatty()
        self.interval = 1.0 if self.tty else 10.0
        self.t0 = time.monotonic()
        self.last = self.t0
        self.done = self.failed = self.skipped = 0
        self.shown = False

    def line(self) -> str:
        elapsed = time.monotonic() - self.t0
        finished = self.done + self.failed + self.skipped
        rate = 60.0 * (self.done + self.failed) / elapsed if elapsed > 0 else 0.0
        left = self.total - finished
        eta = _duration(left / (rate / 60.0)) if rate > 0 and left else "-"
        return (
            f"disn batch: {finished}/{self.total} ({self.done} done, {self.failed} failed, {self.skipped} skipped) "
            f"{rate:.1f} images/min, ETA {eta}"
        )

    def update(self, force: bool = False) -> None:
        now = time.monotonic()
        if self.quiet or (not force and now - self.last < self.interval):
            return
        self.last = now
        if self.tty:
            sys.stderr.write("\r\033[K" + self.line())
            self.shown = True
        else:
            sys.stderr.write(self.line() + "\n")
        sys.stderr.flush()

    def clear(self) -> None:
        if self.shown:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()
            self.shown = False

    def error(self, message: str) -> None:
        self.clear()
        _error_line(message)

    def warning(self, message: str) -> None:
        self.clear()
        sys.stderr.write(f"disn: warning: {_one_line(message)}\n")
        sys.stderr.flush()


def summary_line(
    counts: dict[str, int],
    seconds: float,
    stats: dict,
    start_s: float | None,
    joined: bool,
    unfinished: int | None,
) -> str:
    """The last line of a run: the counts and rate, the workers (how many, peak memory, how many
    replaced), Ray's start-up time and, after a signal (``unfinished`` not None), how many inputs
    did not finish."""
    worked = counts["done"] + counts["failed"]
    rate = 60.0 * counts["done"] / seconds if seconds > 0 and counts["done"] else 0.0
    parts = [
        f"disn batch: {counts['done']} done, {counts['skipped']} skipped, {counts['failed']} failed "
        f"in {seconds:.1f} s ({rate:.1f} images/min)"
    ]
    if worked and stats:
        peak = stats.get("peak_rss_mib")
        parts.append(f"{stats['actors']} workers" + (f", peak memory per worker {peak:.0f} MiB" if peak else ""))
        if stats.get("replaced"):
            parts.append(f"{stats['replaced']} worker{'s' if stats['replaced'] > 1 else ''} replaced")
    if start_s is not None:
        what = "Ray connect" if joined else "local Ray start"
        parts.append(f"{what} {start_s:.1f} s")
        if stats.get("first_ready_s") is not None:
            parts.append(f"first worker ready {stats['first_ready_s']:.1f} s")
    if unfinished is not None:
        parts.append(f"interrupted: {unfinished} not finished")
    return "; ".join(parts)
