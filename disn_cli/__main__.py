"""Entry point of the ``disn`` command.  ``--version`` answers before any heavy import."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if args in (["--version"], ["-V"]):
        from disn_cli import __version__

        print(f"disn {__version__}")
        return 0
    from disn_cli.app import run

    return run(args)


if __name__ == "__main__":
    sys.exit(main())
