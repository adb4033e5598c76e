"""User-facing errors: one class per kind of failure, each with its documented exit code.

Raise these with a one-line message that names the file and the fix; the CLI prints
``disn: error: <message>`` and exits with ``exit_code`` (a traceback only with ``--debug``).
"""

from __future__ import annotations


class DisnError(Exception):
    """Base class; ``exit_code`` is the process exit status the CLI uses."""

    exit_code = 1


class UsageError(DisnError):
    """Bad flag value or combination (exit 2, like typer/click usage errors)."""

    exit_code = 2


class InputError(DisnError):
    """An input file is missing, unreadable, not an image, truncated, empty, or has no object."""

    exit_code = 3


class OutputError(DisnError):
    """The output exists (no --force), is unwritable, or the disk is full."""

    exit_code = 4


class ModelError(DisnError):
    """A model file is missing, corrupt, fails its checksum or has incompatible conventions."""

    exit_code = 5


class MeshError(DisnError):
    """The predicted field has no surface at the requested level (nothing to mesh)."""

    exit_code = 6
