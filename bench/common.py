"""Shared scaffolding of the benchmarks: the argument parser, the machine line and the markdown
result tables every script prints."""

from __future__ import annotations

import argparse
import os
import platform


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} logical cores, Python {platform.python_version()}"


def make_parser(doc: str) -> argparse.ArgumentParser:
    """A benchmark's argument parser, described by the first line of its module docstring."""
    return argparse.ArgumentParser(description=doc.split("\n")[0])


def machine_line(*notes: str) -> str:
    """``Machine: <cpu>; <notes>; <load average>``: the first line of every benchmark's output."""
    from bench.timing import load_note

    return "; ".join([f"Machine: {machine()}", *notes, load_note()])


def table(headers: list[str], rows: list[list]) -> str:
    def fmt(x):
        return f"{x:.4g}" if isinstance(x, float) else str(x)

    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(fmt(x) for x in r) + " |" for r in rows]
    return "\n".join(lines)


def section(title: str, headers: list[str], rows: list[list]) -> str:
    """One result table: ``### title``, a blank line, the table and a newline (printed, or joined
    with newlines, it leaves a blank line before the next section)."""
    return f"### {title}\n\n{table(list(headers), rows)}\n"
