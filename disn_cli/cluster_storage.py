"""Where ``disn batch`` reads and writes: local paths and fsspec URIs (file://, s3://, gs://...).

Local paths are plain strings; every other protocol goes through fsspec, imported on first use
(``pip install 'disn[ray]'`` plus the protocol's own fsspec package).
"""

from __future__ import annotations

import re

from disn_cli.errors import UsageError


def is_uri(text: str) -> bool:
    return re.match(r"^[A-Za-z][A-Za-z0-9+.-]*://", text) is not None


def local_path(text: str) -> str | None:
    """The local path of ``text`` (a path or a file:// URI), or None for another protocol."""
    if not is_uri(text):
        return text
    if text.lower().startswith("file://"):
        from urllib.parse import unquote, urlparse

        return unquote(urlparse(text).path) or "/"
    return None


def filesystem(uri: str):
    """(fsspec file system, path inside it) of a URI; one line on failure."""
    try:
        import fsspec
    except ImportError:
        raise UsageError(f"{uri}: URIs need fsspec (pip install 'disn[ray]')") from None
    try:
        return fsspec.core.url_to_fs(uri)
    except (ImportError, ValueError) as exc:
        protocol = uri.split("://", 1)[0]
        raise UsageError(f"{uri}: no file system for {protocol}:// ({exc}); install its fsspec package") from None


def put(fs, path: str, data: bytes) -> None:
    """Store ``data`` at ``path`` of an fsspec file system in one put of the complete object
    (object stores publish it whole or not at all)."""
    parent = path.rsplit("/", 1)[0]
    if parent:
        fs.makedirs(parent, exist_ok=True)  # object stores: nothing to do
    fs.pipe_file(path, data)


def join_uri(base: str, relative: str) -> str:
    """``relative`` under the URI or path ``base``, joined with '/'."""
    return base.rstrip("/") + "/" + relative
