"""``disn batch``'s inputs -> jobs: image files, folders (recursive), list files (text: one path
or URI a line; CSV/TSV/Parquet: one column) and fsspec URIs, with output names as
``disn reconstruct`` gives them in a folder run.
"""

from __future__ import annotations

import os
from pathlib import Path

from disn_cli.cluster_storage import filesystem, is_uri, join_uri, local_path
from disn_cli.errors import DisnError, InputError, OutputError, UsageError

#: Inputs read as list files (one path or URI a line; CSV/TSV/Parquet: one column).
LIST_SUFFIXES = (".txt", ".lst", ".list", ".csv", ".tsv", ".parquet", ".pq")
#: Columns tried, in order, when a CSV/Parquet list file is given without --column.
DEFAULT_COLUMNS = ("input", "path", "uri", "url", "image", "file")
_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".webp", ".bmp", ".tif", ".tiff", ".gif")


class BatchJob:
    """One input and where its mesh goes (plain strings: jobs travel to actors as dicts).

    A plain class rather than a dataclass, which costs about a millisecond to build at import."""

    __slots__ = ("name", "source", "output", "target", "local_in", "local_out", "relative")

    def __init__(
        self, name: str, source: str, output: str, target: str, local_in: bool, local_out: bool, relative: str
    ):
        self.name = name  # the input as shown in messages and the table
        self.source = source  # absolute local path or a URI, as the actor reads it
        self.output = output  # the mesh as shown in the table (local: as given; URI: the URI)
        self.target = target  # absolute local path or URI, as the actor writes it
        self.local_in = local_in
        self.local_out = local_out
        self.relative = relative  # output stem relative to the output folder

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__slots__}


def _read_list_entries(raw: str, column: str | None) -> list[str]:
    """The entries of a list file (text: one a line, '#' comments; CSV/TSV/Parquet: a column),
    relative entries resolved against the list file's folder."""
    local = local_path(raw)
    suffix = Path(raw).suffix.lower()
    try:
        if local is not None:
            if not os.path.isfile(local):
                raise InputError(f"{raw}: list file not found")
            opener = open(local, "rb")  # noqa: SIM115 - closed below
        else:
            fs, path = filesystem(raw)
            opener = fs.open(path, "rb")
        with opener as fh:
            data = fh.read()
    except DisnError:
        raise
    except (OSError, ValueError) as exc:
        raise InputError(f"{raw}: cannot read the list file ({exc})") from None
    if suffix in (".parquet", ".pq"):
        entries = _parquet_column(raw, data, column)
    elif suffix in (".csv", ".tsv"):
        entries = _csv_column(raw, data, column, "\t" if suffix == ".tsv" else ",")
    else:
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError:
            raise InputError(f"{raw}: list file is not UTF-8 text") from None
        entries = [line.strip() for line in text.splitlines()]
        entries = [e for e in entries if e and not e.startswith("#")]
    if not entries:
        raise InputError(f"{raw}: list file names no inputs")
    if local is not None:
        base = os.path.dirname(os.path.abspath(local))
        return [e if is_uri(e) or os.path.isabs(e) else os.path.join(base, e) for e in entries]
    base = raw.rsplit("/", 1)[0]
    return [e if is_uri(e) or e.startswith("/") else join_uri(base, e) for e in entries]


def _pick_column(raw: str, names: list[str], column: str | None) -> str:
    if column is not None:
        if column not in names:
            raise UsageError(f"--column {column}: {raw} has no such column (columns: {', '.join(names)})")
        return column
    for candidate in DEFAULT_COLUMNS:
        if candidate in names:
            return candidate
    if len(names) == 1:
        return names[0]
    raise UsageError(f"{raw}: which column holds the inputs? pass --column (columns: {', '.join(names)})")


def _csv_column(raw: str, data: bytes, column: str | None, delimiter: str) -> list[str]:
    import csv
    import io

    try:
        reader = csv.DictReader(io.StringIO(data.decode("utf-8-sig")), delimiter=delimiter)
        names = list(reader.fieldnames or [])
        if not names:
            raise InputError(f"{raw}: list file has no header row")
        col = _pick_column(raw, names, column)
        return [(row.get(col) or "").strip() for row in reader if (row.get(col) or "").strip()]
    except (UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{raw}: not a readable CSV file ({exc})") from None


def _parquet_column(raw: str, data: bytes, column: str | None) -> list[str]:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise UsageError(f"{raw}: Parquet list files need pyarrow (pip install 'disn[ray]')") from None
    try:
        table = pq.read_table(pa.BufferReader(data))
    except (pa.ArrowException, OSError) as exc:
        raise InputError(f"{raw}: not a readable Parquet file ({exc})") from None
    col = _pick_column(raw, list(table.column_names), column)
    return [str(v).strip() for v in table.column(col).to_pylist() if v is not None and str(v).strip()]


def _walk_local(folder: str) -> list[str]:
    """Images of a local folder, recursively, as ``disn reconstruct`` finds them: by content, or
    by an image extension (so that a broken file is reported, not skipped); symlinked folders
    are not followed."""
    from disn_cli.image import is_image_file

    found = []
    for root, dirs, files in os.walk(folder, followlinks=False):
        dirs.sort()
        for f in sorted(files):
            p = os.path.join(root, f)
            if is_image_file(p) or (Path(f).suffix.lower() in _IMAGE_SUFFIXES and not os.path.isdir(p)):
                found.append(p)
    return found


def _expand(raw: str, column: str | None, from_list: bool = False) -> list[tuple[str, str, str, bool]]:
    """One input argument -> [(name, source, relative stem, local)]."""
    local = local_path(raw)
    if not from_list and Path(raw).suffix.lower() in LIST_SUFFIXES:
        items = []
        for entry in _read_list_entries(raw, column):
            items += _expand(entry, column, from_list=True)
        return items
    if local is not None:
        if os.path.isdir(local):
            found = _walk_local(local)
            if not found:
                raise InputError(f"{raw}: folder holds no image files")
            items = []
            for p in found:
                rel = Path(os.path.relpath(p, local)).with_suffix("").as_posix()
                shown = str(Path(raw) / os.path.relpath(p, local)) if not is_uri(raw) else p
                items.append((shown, os.path.abspath(p), rel, True))
            return items
        return [(raw, os.path.abspath(local), Path(local).stem or "mesh", True)]
    fs, path = filesystem(raw)
    try:
        is_dir = fs.isdir(path)
    except OSError as exc:
        raise InputError(f"{raw}: cannot list ({exc})") from None
    if is_dir:
        try:
            files = sorted(fs.find(path))
        except OSError as exc:
            raise InputError(f"{raw}: cannot list ({exc})") from None
        protocol = raw.split("://", 1)[0]
        base = path.rstrip("/") + "/"
        items = []
        for p in files:
            if Path(p).suffix.lower() not in _IMAGE_SUFFIXES or not p.startswith(base):
                continue
            rel_file = p[len(base) :]
            uri = f"{protocol}://{p}"
            items.append((uri, uri, Path(rel_file).with_suffix("").as_posix(), False))
        if not items:
            raise InputError(f"{raw}: folder holds no image files")
        return items
    return [(raw, raw, Path(path).stem or "mesh", False)]


def plan_jobs(inputs: list[str], output: str, fmt: str, column: str | None = None) -> list[BatchJob]:
    """Inputs -> jobs, with output names as ``disn reconstruct`` gives them in a folder run
    (folders mirrored, files by their base name, a repeated stem numbered ``_1``, ``_2``...)."""
    items = []
    for raw in inputs:
        if raw == "-":
            raise UsageError("disn batch reads files, folders, list files or URIs, not stdin")
        items += _expand(raw, column)
    if not items:
        raise InputError("no inputs")
    out_local = local_path(output)
    jobs, seen = [], set()
    for name, source, rel, local_in in items:
        parts = Path(rel).parts
        if not parts or ".." in parts or Path(rel).is_absolute():
            raise OutputError(f"{name}: output name would escape {output}")
        stem, n = rel, 0
        while stem in seen:
            n += 1
            stem = f"{rel}_{n}"
        seen.add(stem)
        file = f"{stem}.{fmt}"
        if out_local is not None:
            shown = str(Path(output) / file) if not is_uri(output) else os.path.join(out_local, file)
            target = os.path.abspath(os.path.join(out_local, file))
        else:
            shown = target = join_uri(output, file)
        jobs.append(BatchJob(name, source, shown, target, local_in, out_local is not None, stem))
    return jobs
