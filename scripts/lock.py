"""The lock file (constraints.txt): write it from a fresh resolve, or check it against one.

Every install of the project (README, .ci/run, the tests' fresh-venv checks) passes
``-c constraints.txt``, so the same versions are installed on every machine whatever the
registry holds today.  pyproject.toml keeps bounded ranges (what the code supports); the lock
pins one tested point inside them.

    python scripts/lock.py write    # resolve the project with every extra, pin the result
    python scripts/lock.py check    # exit 1 when the lock no longer matches the project

``check`` resolves the project (``pip install --dry-run --report``) twice:

1. with the lock: it fails when the resolve needs a package the lock does not pin (a new
   dependency or extra not yet locked), when a pin is no longer used (stale lock), or when a pin
   falls outside pyproject's bounds (pip cannot resolve);
2. without the lock: a fresh resolve inside pyproject's bounds.  Every package whose fresh
   version differs from its pin is listed; with ``--strict`` (or ``DISN_LOCK_STRICT=1``) any
   such difference fails too.  CI runs the plain form: an unpinned, stale or out-of-bounds lock
   fails it, drift is printed (a release on the registry after a commit must not fail that
   commit's CI).  A newer release inside the bounds means: run ``write``, run the tests, commit
   the new lock.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LOCK = ROOT / "constraints.txt"
PROJECT_NAME = "disn"
# Every extra: the lock covers the largest install any command of README or CI makes.
EXTRAS = "train,dev,simplify,ray"
# torch comes from a local CPU build; the requirement alone would let pip pick a CUDA build.
BASE_REQUIREMENTS = ["torch==2.13.0"]
HEADER = (
    "# The lock: exact versions of every package an install of disn (all extras) resolves to.\n"
    "# Written by `python scripts/lock.py write`; checked in CI by `python scripts/lock.py check`.\n"
    "# Use with: pip install -c constraints.txt ...\n"
)


def canonical(name: str) -> str:
    """PEP 503 normalised package name."""
    return re.sub(r"[-_.]+", "-", name).lower()


def _extras_present() -> str:
    """The extras pyproject.toml declares, among ``EXTRAS`` (a missing extra is not an error)."""
    text = (ROOT / "pyproject.toml").read_text()
    declared = [e for e in EXTRAS.split(",") if re.search(rf"^{e}\s*=", text, re.M)]
    return ",".join(declared)


def resolve(use_lock: bool) -> dict[str, str]:
    """{canonical name: version} of a fresh resolve of the project with every extra."""
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "report.json"
        command = [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--dry-run",
            "--ignore-installed",
            "--quiet",
            "--report",
            str(report),
            *BASE_REQUIREMENTS,
            f".[{_extras_present()}]",
        ]
        if use_lock:
            command[4:4] = ["-c", str(LOCK)]
        done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
        if done.returncode != 0:
            tail = (done.stderr or done.stdout).strip().splitlines()[-5:]
            raise SystemExit("lock: pip could not resolve the project:\n  " + "\n  ".join(tail))
        items = json.loads(report.read_text())["install"]
    versions = {canonical(i["metadata"]["name"]): i["metadata"]["version"] for i in items}
    versions.pop(PROJECT_NAME, None)
    return versions


def read_lock() -> dict[str, str]:
    """{canonical name: version} pinned in constraints.txt."""
    pins = {}
    for line in LOCK.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, version = line.split("==")
            pins[canonical(name)] = version.strip()
    return pins


def _public(version: str) -> str:
    """A version without its local label (torch's ``+cpu``): constraints match it either way."""
    return version.split("+", 1)[0]


def write() -> int:
    versions = resolve(use_lock=False)
    lines = [f"{name}=={_public(v)}" for name, v in sorted(versions.items())]
    LOCK.write_text(HEADER + "\n".join(lines) + "\n")
    print(f"lock: wrote {len(lines)} pins to {LOCK.name}")
    return 0


def check(strict: bool) -> int:
    pins = read_lock()
    locked = resolve(use_lock=True)
    problems = []
    for name in sorted(set(locked) - set(pins)):
        problems.append(f"{name} {locked[name]} is installed but not pinned")
    for name in sorted(set(pins) - set(locked)):
        problems.append(f"{name}=={pins[name]} is pinned but no longer installed")
    fresh = resolve(use_lock=False)
    drift = [
        f"{name}: locked {pins[name]}, a fresh resolve gives {_public(fresh[name])}"
        for name in sorted(set(fresh) & set(pins))
        if _public(fresh[name]) != pins[name]
    ]
    drift += [f"{name}: a fresh resolve adds it" for name in sorted(set(fresh) - set(pins))]
    for line in problems:
        print(f"lock: {line}")
    for line in drift:
        print(f"lock: drift: {line}")
    if problems or (strict and drift):
        print("lock: run `python scripts/lock.py write`, then the tests, and commit constraints.txt")
        return 1
    print(f"lock: {len(pins)} pins match the project" + (f" ({len(drift)} drifted upstream)" if drift else ""))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("command", choices=["write", "check"])
    parser.add_argument(
        "--strict",
        action="store_true",
        default=os.environ.get("DISN_LOCK_STRICT") == "1",
        help="check: a fresh resolve that differs from the lock fails too",
    )
    args = parser.parse_args(argv)
    return write() if args.command == "write" else check(args.strict)


if __name__ == "__main__":
    sys.exit(main())
