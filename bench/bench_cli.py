"""Start-up latency of the CLI: ``disn --help``, ``disn --version`` and ``disn reconstruct --help``
as processes (median and best of N), and the import time of the command module.

    python bench/bench_cli.py [--runs 10]
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine_line, make_parser, table  # noqa: E402
from bench.timing import disn_command  # noqa: E402


def wall(cmd: list[str], runs: int) -> list[float]:
    subprocess.run(cmd, capture_output=True)  # warm the file cache
    out = []
    for _ in range(runs):
        t = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True)
        out.append(time.perf_counter() - t)
        if proc.returncode != 0:
            raise SystemExit(f"{' '.join(cmd)}: exit {proc.returncode}: {proc.stderr.decode()[-300:]}")
    return out


def main(argv=None) -> int:
    parser = make_parser(__doc__)
    parser.add_argument("--runs", type=int, default=10)
    args = parser.parse_args(argv)
    disn = disn_command()
    rows = []
    cases = [
        ("disn --help", [*disn, "--help"]),
        ("disn --version", [*disn, "--version"]),
        ("disn reconstruct --help", [*disn, "reconstruct", "--help"]),
        ("python -c pass (interpreter alone)", [sys.executable, "-c", "pass"]),
        ("python -c 'import disn_cli.app'", [sys.executable, "-c", "import disn_cli.app"]),
    ]
    for name, cmd in cases:
        t = wall(cmd, args.runs)
        rows.append([name, float(np.median(t)), float(min(t))])
    print(machine_line(f"launcher: {' '.join(Path(c).name for c in disn)}") + "\n")
    print(table(["command", f"median s ({args.runs} runs)", "best s"], rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
