"""Entry point of the ``disn`` command.  ``--version`` answers before any heavy import."""

from __future__ import annotations

import os
import sys


def main(argv: list[str] | None = None) -> int:
    """Run the CLI and return its exit code (importable: tests and other tools call this)."""
    args = sys.argv[1:] if argv is None else argv
    if args in (["--version"], ["-V"]):
        from disn_cli import __version__

        print(f"disn {__version__}")
        return 0
    # numpy asks the kernel for transparent huge pages on every array of 4 MB or more
    # (madvise).  While the kernel has to make them, each first touch of fresh memory is
    # several times slower (here: up to 0.21 s instead of 0.04-0.05 s for one 257^3 float32
    # grid, 0.3-0.5 s of a 256^3 reconstruction at worst; about equal, 0.95-1.00x, when huge
    # pages are at hand; bench/bench_hugepages.py, docs/PERFORMANCE.md).  A reconstruction mostly touches fresh
    # memory once, so the CLI takes the steady setting.  numpy reads the variable at import,
    # so it is set before any import of numpy; a value the user set wins.
    os.environ.setdefault("NUMPY_MADVISE_HUGEPAGE", "0")
    value = os.environ["NUMPY_MADVISE_HUGEPAGE"]
    try:
        int(value)  # numpy's own parse: anything else makes its import fail
    except ValueError:
        sys.stderr.write(f"disn: error: NUMPY_MADVISE_HUGEPAGE={value!r}: must be an integer (0 or 1) or unset\n")
        return 2
    from disn_cli.signals import install_start_up_handler

    install_start_up_handler()
    try:
        from disn_cli.app import run

        return run(args)
    except KeyboardInterrupt:  # Ctrl-C during the imports, before run() handles it
        return 130


def console() -> None:
    """The ``disn`` script: :func:`main`, then exit without the interpreter's teardown.

    Every output file is complete (written, fsync'ed and renamed) and every worker pool shut
    down before ``main`` returns; what the teardown would still do is free memory and unload
    onnxruntime, which took about 0.07 s per run here (docs/PERFORMANCE.md).  Only the standard
    streams are left to flush.
    """
    try:
        code = main()
    except KeyboardInterrupt:  # Ctrl-C between main's own handlers
        code = 130
    try:
        sys.stdout.flush()
    except (BrokenPipeError, OSError):  # a closed pipe: nothing more can be said there
        code = code or 1
    try:
        sys.stderr.flush()
    except (BrokenPipeError, OSError):
        pass
    os._exit(code)


if __name__ == "__main__":
    console()
