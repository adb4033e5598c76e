"""Every file the CLI writes (meshes, preview and input PNGs, JSON) goes through here.

One rule for all of them: the data is written to a hidden temporary file in the destination's
folder, fsync'ed, then renamed onto the final name (no-clobber unless ``force``), and the folder
is fsync'ed.  Readers see the old file or the complete new one, never a partial one, and a
temporary file never outlives a failure that Python sees (an exception, SIGINT, SIGTERM).

Temporary names are ``.<name>.<pid>-<8 hex>.tmp``, shortened so that they fit whenever the final
name fits the file system's name limit.  A writer killed by SIGKILL leaves one behind; the pid in
the name lets the next run recognise it as stale (no live process of that pid) and remove it:
:func:`remove_stale_temps`.  Writers before 0.8 named them ``.<name>.<8 hex>.tmp`` (no pid, never
shortened); one of those is stale once unmodified for :data:`OLD_TEMP_MIN_AGE_S` (a writer
writes and renames its temporary within seconds).

:class:`Commit` stages several files and publishes them together: the mesh first, then its side
files, so that a failed mesh leaves no preview or input PNG behind.
"""

from __future__ import annotations

import errno
import os
import re
import secrets
import time
from collections.abc import Iterable

from disn_cli.errors import OutputError

#: The name limit assumed where the file system does not say (Linux, macOS, Windows: 255).
DEFAULT_NAME_MAX = 255
_TEMP_RE = re.compile(r"^\.(?P<base>.+)\.(?P<pid>[0-9]+)-[0-9a-f]{8}\.tmp$", re.DOTALL)
#: The temporaries of writers before 0.8: ``.<name>.<8 hex>.tmp``, no pid.
_OLD_TEMP_RE = re.compile(r"^\.(?P<base>.+)\.[0-9a-f]{8}\.tmp$", re.DOTALL)
#: An old-naming temporary unmodified this long (seconds) is stale: no pid tells whether its
#: writer still runs.
OLD_TEMP_MIN_AGE_S = 300


def output_error(path: str | os.PathLike, exc: OSError, what: str = "file") -> OutputError:
    """The one-line OutputError for an OSError while writing ``path`` (the same words for
    every kind of output)."""
    return OutputError(f"{path}: {failure_reason(path, exc, what)}")


def failure_reason(path: str | os.PathLike, exc: OSError, what: str = "file") -> str:
    """Why writing ``path`` failed, in words (``output_error``'s text after the name)."""
    parent = os.path.dirname(os.path.abspath(path))
    code = exc.errno
    if code in (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC)):
        why = f"no space left on the device of {parent}"
    elif code == errno.EFBIG:
        why = "file too large (file system or process limit)"
    elif code in (errno.EACCES, errno.EPERM):
        why = f"permission denied: cannot write in {parent}"
    elif code == errno.EROFS:
        why = f"{parent} is on a read-only file system"
    elif code == errno.ENOENT and os.path.isdir(parent):  # e.g. /proc: no new files there
        why = f"cannot create files in {parent}"
    elif code == errno.ENOENT:
        why = f"directory {parent} does not exist"
    elif code == errno.ENOTDIR:
        why = f"{parent} is not a directory"
    elif code == errno.EISDIR:
        why = "is a directory"
    elif code == errno.ENAMETOOLONG:
        why = "file name too long for the file system"
    else:
        why = f"cannot write the {what}: {exc.strerror or exc}"
    return why


def name_max(directory: str) -> int:
    """The longest file name (bytes) the file system of ``directory`` takes."""
    try:
        return int(os.pathconf(directory, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):
        return DEFAULT_NAME_MAX


def temp_name(name: str, limit: int = DEFAULT_NAME_MAX, pid: int | None = None) -> str:
    """A hidden temporary name for final name ``name`` that fits ``limit`` bytes whenever
    ``name`` does: ``.<name>.<pid>-<8 hex>.tmp``, with ``name`` shortened as needed."""
    tail = f".{os.getpid() if pid is None else pid}-{secrets.token_hex(4)}.tmp"
    base = name
    while base and len(os.fsencode(f".{base}{tail}")) > limit:
        base = base[:-1]
    return f".{base or '_'}{tail}"


def _own_temp(entry: str) -> tuple[str, int] | None:
    """(base, pid) when ``entry`` is a temporary name of :func:`temp_name`, else None."""
    m = _TEMP_RE.match(entry)
    return (m.group("base"), int(m.group("pid"))) if m else None


def _old_temp(entry: str) -> str | None:
    """The final name when ``entry`` is a temporary name of the writers before 0.8, else None."""
    m = _OLD_TEMP_RE.match(entry)
    return m.group("base") if m else None


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # EPERM: alive, someone else's
        return True
    return True


def remove_stale_temps(paths: Iterable[str | os.PathLike]) -> list[str]:
    """Remove the temporary files that writers of ``paths`` left when killed (their pid is no
    longer running); returns the removed paths.  Only names of :func:`temp_name` whose base is
    one of the final names (or its shortened form) are touched, and names of the writers before
    0.8 (``.<name>.<8 hex>.tmp``) whose name is one of the final names, once unmodified for
    :data:`OLD_TEMP_MIN_AGE_S`."""
    by_dir: dict[str, set[str]] = {}
    for p in paths:
        directory, name = os.path.split(os.path.abspath(os.fspath(p)))
        by_dir.setdefault(directory, set()).add(name)
    removed = []
    for directory, names in by_dir.items():
        try:
            entries = os.listdir(directory)
        except OSError:
            continue
        for entry in entries:
            full = os.path.join(directory, entry)
            if _is_stale(entry, names, directory, full) and _remove_file(full):
                removed.append(full)
    return removed


def _is_stale(entry: str, names: set[str], directory: str, full: str) -> bool:
    """Whether folder entry ``entry`` is a stale temporary of one of the final ``names``."""
    own = _own_temp(entry)
    if own is None:
        old_base = _old_temp(entry)
        if old_base is None or old_base not in names:
            return False
        try:
            return time.time() - os.lstat(full).st_mtime >= OLD_TEMP_MIN_AGE_S
        except OSError:
            return False
    base, pid = own
    if base not in names and not any(n.startswith(base) and len(n) > len(base) for n in names):
        return False
    if base not in names and len(os.fsencode(entry)) < name_max(directory) - 8:
        return False  # a shortened base only comes with a name near the limit
    return not (pid == os.getpid() or _pid_alive(pid))


def _remove_file(full: str) -> bool:
    """Unlink ``full`` when it is a regular file (never a link or a folder); whether it went."""
    try:
        if os.path.isfile(full) and not os.path.islink(full):
            os.unlink(full)
            return True
    except OSError:
        pass
    return False


def is_complete(path: str | os.PathLike) -> bool:
    """An earlier output counts as done (``--skip-existing``) when it is a non-empty regular file
    that can be read; an empty or unreadable one is redone."""
    try:
        if not os.path.isfile(path) or os.path.getsize(path) == 0:
            return False
        with open(path, "rb") as f:
            return bool(f.read(1))
    except OSError:
        return False


def make_folders(folder: str | os.PathLike) -> list[str]:
    """``mkdir -p`` without recursion (a folder may be nested thousands of levels deep; pathlib's
    and os.makedirs' recursion would run out of stack first).  Raises OSError like mkdir.
    Returns the folders this call created, outermost first (not those another process made
    meanwhile)."""
    folder = os.path.abspath(os.fspath(folder))
    missing = []
    while not os.path.isdir(folder):
        if os.path.lexists(folder):
            raise FileExistsError(errno.EEXIST, "exists and is not a folder", folder)
        parent = os.path.dirname(folder)
        if parent == folder:
            break
        missing.append(folder)
        folder = parent
    created = []
    for path in reversed(missing):
        try:
            os.mkdir(path)
        except FileExistsError:
            if not os.path.isdir(path):
                raise
        else:
            created.append(path)
    return created


def remove_empty_folders(folders: Iterable[str | os.PathLike]) -> None:
    """Remove those of ``folders`` (outermost first, as :func:`make_folders` returns them) that
    are empty, innermost first: a folder with anything in it, or gone, is left as it is."""
    for folder in reversed(list(folders)):
        try:
            os.rmdir(folder)
        except OSError:
            pass


def fsync_dir(directory: str) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _exists_error(path: str) -> OutputError:
    return OutputError(f"{path}: already exists; pass --force to overwrite")


def _publish_no_clobber(tmp: str, path: str) -> None:
    """Rename tmp to path unless path exists (atomically where the file system has links)."""
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise _exists_error(path) from None
    except OSError:  # no hard links here (e.g. FAT, some network file systems)
        if os.path.lexists(path):
            raise _exists_error(path) from None
        os.replace(tmp, path)
        return
    try:
        os.unlink(tmp)
    except OSError:  # the output is complete; a stray hard link is all that is left
        pass


def check_replaceable(path: str | os.PathLike) -> None:
    """Refuse a destination that exists and is not a regular file or a symlink (a device such
    as /dev/full, a FIFO, a socket): the rename would replace the node itself."""
    import stat

    try:
        mode = os.lstat(path).st_mode
    except OSError:
        return
    if not (stat.S_ISREG(mode) or stat.S_ISLNK(mode) or stat.S_ISDIR(mode)):
        raise OutputError(f"{path}: exists and is not a regular file; disn writes files (use -o - for a stream)")


class Commit:
    """Files staged as complete temporaries, published together by :meth:`publish` (in the
    order they were added) or all removed by :meth:`discard`.  As a context manager, an
    exception (SIGINT and SIGTERM included) discards whatever was not published."""

    def __init__(self) -> None:
        self._staged: list[tuple[str, str, str, bool]] = []  # (tmp, final, what, force)

    def add(self, path: str | os.PathLike, data: bytes, what: str = "file", force: bool = False) -> int:
        """Write ``data`` to a temporary file beside ``path`` (fsync'ed); returns its size.
        Raises OutputError when ``path`` exists (without ``force``), is a folder, or cannot be
        written."""
        path_str = os.fspath(path)
        if os.path.isdir(path_str):
            raise OutputError(f"{path_str}: is a directory")
        check_replaceable(path_str)
        if not force and os.path.lexists(path_str):
            raise _exists_error(path_str)
        directory, name = os.path.split(os.path.abspath(path_str))
        limit = name_max(directory)
        if len(os.fsencode(name)) > limit:
            raise OutputError(f"{path_str}: file name too long for the file system ({limit} bytes at most)")
        tmp = None
        try:
            for _ in range(100):
                candidate = os.path.join(directory, temp_name(name, limit))
                # staged before it exists: an interrupt right after the open still removes it
                self._staged.append((candidate, path_str, what, force))
                try:
                    fd = os.open(candidate, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
                except FileExistsError:  # not ours: forget it, never remove it
                    self._staged.pop()
                    continue
                except OSError:  # nothing created
                    self._staged.pop()
                    raise
                tmp = candidate
                break
            else:
                raise OutputError(f"{path_str}: cannot create a temporary file in {directory}")
            with os.fdopen(fd, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
        except OSError as exc:
            self._drop(tmp)
            raise output_error(path_str, exc, what) from None
        except BaseException:
            self._drop(tmp)
            raise
        return len(data)

    def _drop(self, tmp: str | None) -> None:
        if tmp is None:
            return
        self._staged = [s for s in self._staged if s[0] != tmp]
        try:
            os.unlink(tmp)
        except OSError:
            pass

    def publish(self) -> None:
        """Rename every staged file onto its final name, in order; fsync their folders."""
        folders = []
        try:
            while self._staged:
                tmp, final, what, force = self._staged[0]
                try:
                    if force:
                        os.replace(tmp, final)
                    else:
                        _publish_no_clobber(tmp, final)
                except OSError as exc:
                    raise output_error(final, exc, what) from None
                self._staged.pop(0)
                folders.append(os.path.dirname(os.path.abspath(final)))
        finally:
            for folder in dict.fromkeys(folders):
                fsync_dir(folder)

    def discard(self) -> None:
        for tmp, *_ in self._staged:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        self._staged.clear()

    def __enter__(self) -> Commit:
        return self

    def __exit__(self, *exc_info) -> None:
        self.discard()  # nothing left after a successful publish


def write_atomic(path: str | os.PathLike, data: bytes, what: str = "file", force: bool = False) -> int:
    """Write one file atomically (see the module doc); returns the number of bytes."""
    with Commit() as commit:
        n = commit.add(path, data, what, force)
        commit.publish()
    return n


def png_bytes(picture) -> bytes:
    """A PIL image as PNG bytes."""
    import io

    buf = io.BytesIO()
    picture.save(buf, format="PNG")
    return buf.getvalue()
