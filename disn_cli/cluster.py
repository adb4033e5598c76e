"""``disn batch``: reconstruct many images on a Ray cluster (a local one or one you operate).

The driver (this process) expands the inputs (files, folders, list files, fsspec URIs) into jobs,
starts or joins Ray, and hands the jobs to reconstruction actors, at most ``--in-flight`` per
actor so that memory stays flat however many inputs there are.  Each actor holds one
:class:`disn_cli.runtime.Model` (the ONNX sessions, loaded once per actor), reads its inputs
itself and writes its meshes itself (local or shared paths: temp + rename through
:func:`disn_cli.mesh.write_mesh_atomic`; object stores: one put of the complete object), then
returns the row of the results table; no image or mesh passes through the driver.  The meshes
are the bytes ``disn reconstruct`` writes for the same input and options (the same
:func:`disn_cli.pipeline.reconstruct` and exporters).

The results table (``results.jsonl``, one JSON object a line, and ``results.parquet``) lives
beside the meshes and has one row per input with the fields of ``reconstruct --json``, plus
``model_version`` and ``attempts``.  Locally the rows are appended as they arrive, so a killed
driver loses none that finished; the table is rewritten deduplicated at the end of every run.
A rerun with ``--skip-existing`` skips the inputs whose mesh exists (a mesh is only ever
complete) and keeps their rows.

Ray is imported inside the command only: ``disn --help`` and ``disn reconstruct`` never load it.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import sys
import time
from pathlib import Path

import typer

from disn_cli.errors import DisnError, InputError, ModelError, OutputError, UsageError

EXIT_SOME_FAILED = 1
EXIT_SIGINT = 130
EXIT_SIGTERM = 143

RESULTS_JSONL = "results.jsonl"
RESULTS_PARQUET = "results.parquet"
LOCK_NAME = ".disn-batch.lock"

#: Inputs read as list files (one path or URI a line; CSV/TSV/Parquet: one column).
LIST_SUFFIXES = (".txt", ".lst", ".list", ".csv", ".tsv", ".parquet", ".pq")
#: Columns tried, in order, when a CSV/Parquet list file is given without --column.
DEFAULT_COLUMNS = ("input", "path", "uri", "url", "image", "file")
_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".webp", ".bmp", ".tif", ".tiff", ".gif")
#: Actor deaths (node lost, out of memory) after which the run stops instead of replacing them.
MAX_ACTOR_REPLACEMENTS = 20
WORKER_DIED = "worker process died while reconstructing (node lost or out of memory)"
#: Seconds between full rewrites of the table on object stores (locally rows are appended).
REMOTE_TABLE_INTERVAL_S = 30.0


# --- storage: local paths and fsspec URIs --------------------------------------------------------


def _is_uri(text: str) -> bool:
    return re.match(r"^[A-Za-z][A-Za-z0-9+.-]*://", text) is not None


def _local_path(text: str) -> str | None:
    """The local path of ``text`` (a path or a file:// URI), or None for another protocol."""
    if not _is_uri(text):
        return text
    if text.lower().startswith("file://"):
        from urllib.parse import unquote, urlparse

        return unquote(urlparse(text).path) or "/"
    return None


def _filesystem(uri: str):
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


def _put(fs, path: str, data: bytes) -> None:
    """Store ``data`` at ``path`` of an fsspec file system in one put of the complete object
    (object stores publish it whole or not at all)."""
    parent = path.rsplit("/", 1)[0]
    if parent:
        fs.makedirs(parent, exist_ok=True)  # object stores: nothing to do
    fs.pipe_file(path, data)


def _join(base: str, relative: str) -> str:
    return base.rstrip("/") + "/" + relative


# --- planning: inputs -> jobs --------------------------------------------------------------------


class BatchJob:
    """One input and where its mesh goes (plain strings: jobs travel to actors as dicts).

    A plain class rather than a dataclass: this module is imported by every ``disn`` command,
    and building a dataclass costs about a millisecond."""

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
    local = _local_path(raw)
    suffix = Path(raw).suffix.lower()
    try:
        if local is not None:
            if not os.path.isfile(local):
                raise InputError(f"{raw}: list file not found")
            opener = open(local, "rb")  # noqa: SIM115 - closed below
        else:
            fs, path = _filesystem(raw)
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
        return [e if _is_uri(e) or os.path.isabs(e) else os.path.join(base, e) for e in entries]
    base = raw.rsplit("/", 1)[0]
    return [e if _is_uri(e) or e.startswith("/") else _join(base, e) for e in entries]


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
    local = _local_path(raw)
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
                shown = str(Path(raw) / os.path.relpath(p, local)) if not _is_uri(raw) else p
                items.append((shown, os.path.abspath(p), rel, True))
            return items
        return [(raw, os.path.abspath(local), Path(local).stem or "mesh", True)]
    fs, path = _filesystem(raw)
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
    out_local = _local_path(output)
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
            shown = str(Path(output) / file) if not _is_uri(output) else os.path.join(out_local, file)
            target = os.path.abspath(os.path.join(out_local, file))
        else:
            shown = target = _join(output, file)
        jobs.append(BatchJob(name, source, shown, target, local_in, out_local is not None, stem))
    return jobs


# --- the worker (a Ray actor) --------------------------------------------------------------------


class BatchWorker:
    """One reconstruction worker: the model's sessions, loaded once; one job at a time.

    Wrapped with ``ray.remote`` by the driver; importable by reference on every node."""

    def __init__(
        self,
        model_dir: str | None,
        threads: int,
        precision: str,
        spin: bool,
        options: dict,
        fmt: str,
        force: bool,
        skip_existing: bool,
    ):
        t = time.perf_counter()
        self.fmt, self.force, self.skip_existing = fmt, force, skip_existing
        self.error = None
        self.model = None
        self.model_version = None
        try:
            from disn_cli.pipeline import Options
            from disn_cli.runtime import Model

            self.options = Options(**options)
            self.model = Model(
                Path(model_dir) if model_dir else None, threads=threads, precision=precision, spinning=spin
            )
            self.model_version = self.model.manifest.get("model_version")
        except DisnError as exc:
            self.error = (str(exc), exc.exit_code)
        self.load_seconds = time.perf_counter() - t

    def ready(self) -> dict:
        import socket

        return {
            "error": self.error,
            "pid": os.getpid(),
            "node": socket.gethostname(),
            "load_seconds": self.load_seconds,
        }

    def peak_rss_mib(self) -> float:
        import resource

        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux, bytes on macOS
        return peak / (1024 * 1024) if sys.platform == "darwin" else peak / 1024

    def _exists(self, job: dict) -> bool:
        if job["local_out"]:
            return os.path.lexists(job["target"])
        fs, path = _filesystem(job["target"])
        return fs.exists(path)

    def _read(self, job: dict):
        if job["local_in"]:
            return Path(job["source"])
        fs, path = _filesystem(job["source"])
        try:
            return fs.cat_file(path)
        except FileNotFoundError:
            raise InputError(f"{job['name']}: file not found") from None
        except (OSError, ValueError) as exc:
            raise InputError(f"{job['name']}: cannot read ({type(exc).__name__}: {exc})") from None

    def _write(self, job: dict, result) -> int:
        from disn_cli import mesh as mesh_mod
        from disn_cli import output

        if job["local_out"]:
            target = Path(job["target"])
            try:
                output.make_folders(target.parent)
            except FileExistsError:
                raise OutputError(f"{job['output']}: {target.parent} is not a folder") from None
            except OSError as exc:
                raise output.output_error(job["output"], exc, "mesh") from None
            return mesh_mod.write_mesh_atomic(result.mesh, target, self.fmt, force=self.force)
        data = mesh_mod.mesh_bytes(result.mesh, self.fmt)
        fs, path = _filesystem(job["target"])
        try:
            _put(fs, path, data)
        except (OSError, ValueError) as exc:
            raise OutputError(f"{job['output']}: cannot write the mesh ({type(exc).__name__}: {exc})") from None
        return len(data)

    def run(self, job: dict) -> dict:
        """Reconstruct one job and write its mesh; returns its row (never raises for one input)."""
        from disn_cli import pipeline

        t0 = time.perf_counter()
        try:
            if self.error is not None:
                raise ModelError(self.error[0])
            if self._exists(job):
                if self.skip_existing:
                    return {"input": job["name"], "output": job["output"], "status": "skipped"}
                if not self.force:
                    raise OutputError(_exists_message(job["output"]))
            result = pipeline.reconstruct(self.model, self._read(job), job["name"], self.options)
            t = time.perf_counter()
            written = self._write(job, result)
            result.seconds["write"] = time.perf_counter() - t
        except DisnError as exc:
            if isinstance(exc, OutputError) and self.skip_existing and self._exists_quietly(job):
                # another writer finished it meanwhile (a driver killed just before)
                return {"input": job["name"], "output": job["output"], "status": "skipped"}
            return _failed_row(job["name"], job["output"], str(exc), exc.exit_code, self.model_version)
        except Exception as exc:  # noqa: BLE001 - one bad input never kills the run
            message = f"{job['name']}: internal error: {type(exc).__name__}: {exc}"
            return _failed_row(job["name"], job["output"], message, 1, self.model_version)
        return {
            "input": job["name"],
            "output": job["output"],
            "status": "done",
            "seconds": round(time.perf_counter() - t0, 4),
            "stage_seconds": {k: round(v, 4) for k, v in result.seconds.items()},
            "evaluations": result.evaluations,
            "dense_evaluations": result.dense_evaluations,
            "precision": self.model.precision,
            "vertices": result.mesh.n_vertices,
            "faces": result.mesh.n_faces,
            "bytes": written,
            "camera": result.camera_json(),
            "warnings": list(result.warnings),
            "model_version": self.model_version,
        }

    def _exists_quietly(self, job: dict) -> bool:
        try:
            return self._exists(job)
        except Exception:  # noqa: BLE001
            return False


def _exists_message(output: str) -> str:
    return f"{output}: already exists; pass --force to overwrite (or --skip-existing)"


def _failed_row(name: str, output: str, error: str, exit_code: int, model_version: str | None) -> dict:
    return {
        "input": name,
        "output": output,
        "status": "failed",
        "error": error,
        "exit_code": exit_code,
        "model_version": model_version,
    }


# --- the results table ---------------------------------------------------------------------------

#: Parquet columns (camera, stage_seconds and warnings as JSON text: their keys differ between rows).
_PARQUET_COLUMNS = (
    ("input", "string"),
    ("output", "string"),
    ("status", "string"),
    ("error", "string"),
    ("exit_code", "int32"),
    ("attempts", "int32"),
    ("seconds", "float64"),
    ("vertices", "int64"),
    ("faces", "int64"),
    ("bytes", "int64"),
    ("evaluations", "int64"),
    ("dense_evaluations", "int64"),
    ("precision", "string"),
    ("model_version", "string"),
    ("camera", "string"),
    ("stage_seconds", "string"),
    ("warnings", "string"),
)


def read_rows(text: str) -> dict[str, dict]:
    """Rows of a results.jsonl text by input (the last row of an input wins; a line cut short
    by a killed writer is ignored)."""
    rows = {}
    for line in text.splitlines():
        try:
            row = json.loads(line)
        except ValueError:
            continue
        if isinstance(row, dict) and isinstance(row.get("input"), str):
            rows[row["input"]] = row
    return rows


class ResultsTable:
    """results.jsonl (+ results.parquet) in the output folder; rows keyed by input."""

    def __init__(self, output: str):
        self.output = output
        self.local = _local_path(output)
        self.rows: dict[str, dict] = {}
        self.previous: dict[str, dict] = {}
        self._journal = None
        self._dirty_since: float | None = None

    def _path(self, name: str) -> str:
        return os.path.join(self.local, name) if self.local is not None else _join(self.output, name)

    def _read_text(self, name: str) -> str | None:
        try:
            if self.local is not None:
                with open(self._path(name), encoding="utf-8", errors="replace") as fh:
                    return fh.read()
            fs, path = _filesystem(self._path(name))
            if not fs.exists(path):
                return None
            return fs.cat_file(path).decode("utf-8", errors="replace")
        except FileNotFoundError:
            return None
        except OSError as exc:
            raise OutputError(f"{self._path(name)}: cannot read the results table ({exc})") from None

    def _write_bytes(self, name: str, data: bytes) -> None:
        path = self._path(name)
        try:
            if self.local is not None:
                from disn_cli import output

                output.write_atomic(path, data, "results table", force=True)  # temp + fsync + rename
            else:
                fs, p = _filesystem(path)
                _put(fs, p, data)
        except (OSError, ValueError) as exc:
            raise OutputError(f"{path}: cannot write the results table ({exc})") from None

    def open(self) -> None:
        """Load the previous rows and, locally, start appending to results.jsonl."""
        text = self._read_text(RESULTS_JSONL)
        self.previous = read_rows(text) if text else {}
        if self.local is not None:
            # rewritten first: drops a line cut short by a killed driver, which an append would extend
            self._write_bytes(RESULTS_JSONL, _jsonl(self.previous.values()))
            self._journal = open(self._path(RESULTS_JSONL), "a", encoding="utf-8")  # noqa: SIM115

    def record(self, row: dict) -> None:
        kept = self.previous.get(row["input"]) is row  # already in the file
        self.rows[row["input"]] = row
        if kept:
            return
        if self._journal is not None:
            self._journal.write(json_line(row) + "\n")
            self._journal.flush()
        elif self._dirty_since is None:
            self._dirty_since = time.monotonic()

    def checkpoint(self, order: list[str]) -> None:
        """Object stores: rewrite the whole table now and then (no appends there)."""
        if self._dirty_since is not None and time.monotonic() - self._dirty_since > REMOTE_TABLE_INTERVAL_S:
            self._write_bytes(RESULTS_JSONL, _jsonl(self.ordered(order)))
            self._dirty_since = None

    def ordered(self, order: list[str]) -> list[dict]:
        """This run's rows in input order, then the previous rows of inputs not in this run."""
        merged = {**self.previous, **self.rows}
        names = [n for n in order if n in merged]
        seen = set(names)
        return [merged[n] for n in names] + [row for n, row in self.previous.items() if n not in seen]

    def finish(self, order: list[str]) -> list[str]:
        """Write results.jsonl (deduplicated, in input order) and results.parquet; returns the
        files written."""
        if self._journal is not None:
            self._journal.close()
            self._journal = None
        rows = self.ordered(order)
        self._write_bytes(RESULTS_JSONL, _jsonl(rows))
        written = [self._path(RESULTS_JSONL)]
        parquet = _parquet_bytes(rows)
        if parquet is not None:
            self._write_bytes(RESULTS_PARQUET, parquet)
            written.append(self._path(RESULTS_PARQUET))
        return written


def _jsonl(rows) -> bytes:
    return "".join(json_line(r) + "\n" for r in rows).encode("utf-8")


def json_line(value) -> str:
    """Strict JSON, as ``reconstruct --json`` writes it: non-finite numbers become null."""
    return json.dumps(_finite(value), allow_nan=False)


def _finite(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def _parquet_bytes(rows: list[dict]) -> bytes | None:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return None
    schema = pa.schema([(name, getattr(pa, kind)()) for name, kind in _PARQUET_COLUMNS])
    columns = {}
    for name, kind in _PARQUET_COLUMNS:
        values = [r.get(name) for r in rows]
        if name in ("camera", "stage_seconds", "warnings"):
            values = [None if v is None else json_line(v) for v in values]
        elif kind == "float64":
            values = [v if isinstance(v, (int, float)) and math.isfinite(v) else None for v in values]
        columns[name] = values
    table = pa.table(columns, schema=schema)
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    return sink.getvalue().to_pybytes()


# --- the driver ----------------------------------------------------------------------------------


class _Stop(Exception):
    def __init__(self, code: int):
        self.code = code


class _Signals:
    """SIGINT / SIGTERM: raise at once while no Ray call is running; inside the scheduling loop
    (where an exception raised in a handler would surface from Ray's C++ code as SystemError)
    remember the signal, and the loop raises it after its current wait (at most one second)."""

    def __init__(self) -> None:
        self.deferred = False
        self.code: int | None = None

    def handler(self, signum, frame) -> None:
        code = EXIT_SIGTERM if signum == signal.SIGTERM else EXIT_SIGINT
        if self.deferred and self.code is None:
            self.code = code
            return
        raise _Stop(code)

    def install(self) -> None:
        signal.signal(signal.SIGTERM, self.handler)
        signal.signal(signal.SIGINT, self.handler)

    def check(self) -> None:
        if self.code is not None:
            raise _Stop(self.code)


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


class _Progress:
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


def _lock_output(folder: str):
    """An exclusive lock on the local output folder for this run (released when the process
    ends, also when it is killed); OutputError when another batch run holds it."""
    try:
        import fcntl
    except ImportError:  # no flock: no lock
        return None
    path = os.path.join(folder, LOCK_NAME)
    try:
        fh = open(path, "a")  # noqa: SIM115 - held for the run
    except OSError as exc:
        from disn_cli import output

        raise output.output_error(path, exc, "lock file") from None
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        raise OutputError(f"{folder}: another disn batch is writing to this folder") from None
    return fh


def _remove_stale_temps(jobs: list[BatchJob], folder: str) -> int:
    """Remove the hidden temporary files (``.<name>.<...>.tmp``) that writers of this run's
    outputs and of the results table left when they were killed; called with the output folder
    locked."""
    by_dir: dict[str, set[str]] = {os.path.abspath(folder): {RESULTS_JSONL, RESULTS_PARQUET}}
    for job in jobs:
        if job.local_out:
            directory, name = os.path.split(job.target)
            by_dir.setdefault(directory, set()).add(name)
    removed = 0
    for directory, names in by_dir.items():
        try:
            entries = os.listdir(directory)
        except OSError:
            continue
        for entry in entries:
            if not (entry.startswith(".") and entry.endswith(".tmp")):
                continue
            base = entry[1:].rsplit(".", 2)[0] if entry.count(".") >= 3 else None
            if base not in names:
                continue
            full = os.path.join(directory, entry)
            try:
                if os.path.isfile(full) and not os.path.islink(full):
                    os.unlink(full)
                    removed += 1
            except OSError:
                pass
    return removed


def _existing_outputs(jobs: list[BatchJob], output: str) -> set[str]:
    """Targets of ``jobs`` that exist (object stores: one listing of the output prefix)."""
    local = [j for j in jobs if j.local_out]
    found = {j.target for j in local if os.path.lexists(j.target)}
    if len(local) < len(jobs):
        fs, root = _filesystem(output)
        try:
            listed = set(fs.find(root)) if fs.exists(root) else set()
        except OSError as exc:
            raise OutputError(f"{output}: cannot list ({exc})") from None
        found |= {j.target for j in jobs if not j.local_out and _filesystem(j.target)[1] in listed}
    return found


def _machine_cpus() -> int:
    """CPUs this process may run on (the affinity mask where there is one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def _start_ray(address: str | None, num_cpus: int | None):
    """Start a local Ray bound to 127.0.0.1 (no dashboard), or join ``address``; returns
    (ray module, seconds it took)."""
    try:
        import ray
    except ImportError:
        raise UsageError("disn batch needs Ray: pip install 'disn[ray]'") from None
    import logging

    t = time.perf_counter()
    common = {
        "logging_level": logging.ERROR,
        "log_to_driver": False,
        "runtime_env": {"env_vars": {"NUMPY_MADVISE_HUGEPAGE": "0"}},
    }
    try:
        if address is None:
            ray.init(
                address="local",
                num_cpus=num_cpus or _machine_cpus(),
                include_dashboard=False,
                _node_ip_address="127.0.0.1",
                **common,
            )
        else:
            ray.init(address=address, **common)
    except (ConnectionError, RuntimeError, ValueError, TimeoutError) as exc:
        where = "start a local Ray" if address is None else f"join the Ray cluster at {address}"
        raise UsageError(f"cannot {where}: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
    return ray, time.perf_counter() - t


def _run_on_ray(
    ray,
    todo: list[BatchJob],
    settings: dict,
    actors_wanted: int | None,
    cpus_per_actor: float,
    in_flight: int,
    max_attempts: int,
    take,
    progress: _Progress,
    table: ResultsTable,
    order: list[str],
    signals: _Signals,
) -> dict:
    """Reconstruct ``todo`` on actors; ``take(job, row)`` receives each final row.  Returns
    statistics (actors, peak memory per actor, time to the first ready actor)."""
    from collections import deque

    from ray.exceptions import GetTimeoutError, RayActorError, RayError

    total_cpus = float(ray.cluster_resources().get("CPU", 0.0))
    largest = max((n.get("Resources", {}).get("CPU", 0.0) for n in ray.nodes() if n.get("Alive")), default=0.0)
    if 0 < largest < cpus_per_actor:
        raise UsageError(f"--cpus-per-actor {cpus_per_actor}: no node of the cluster has that many CPUs ({largest:g})")
    n_actors = actors_wanted or max(1, int(total_cpus // cpus_per_actor))
    n_actors = max(1, min(n_actors, len(todo)))
    remote_cls = ray.remote(BatchWorker)
    args = settings  # BatchWorker's arguments

    def new_actor():
        return remote_cls.options(num_cpus=cpus_per_actor, max_restarts=0, max_concurrency=1).remote(**args)

    t0 = time.perf_counter()
    actors = {}  # actor id -> [handle, ready, tasks in flight]
    ready_refs = {}  # ready ref -> actor id
    for _ in range(n_actors):
        handle = new_actor()
        aid = handle._actor_id.hex()
        actors[aid] = [handle, False, 0]
        ready_refs[handle.ready.remote()] = aid
    queue = deque(range(len(todo)))
    errors: dict[int, list[str]] = {}
    tasks = {}  # task ref -> (job index, actor id)
    replacements = 0
    first_ready = None

    def replace(aid):
        nonlocal replacements
        handle = actors.pop(aid)[0]
        try:
            ray.kill(handle, no_restart=True)
        except Exception:  # noqa: BLE001 - already gone
            pass
        replacements += 1
        if replacements > MAX_ACTOR_REPLACEMENTS:
            raise DisnError(f"workers died {replacements} times; stopping (see the Ray logs of the cluster)")
        fresh = new_actor()
        fid = fresh._actor_id.hex()
        actors[fid] = [fresh, False, 0]
        ready_refs[fresh.ready.remote()] = fid

    def finish(index, row):
        if row["status"] != "skipped":
            row["attempts"] = len(errors.get(index, [])) + (0 if row["status"] == "failed" else 1)
        take(todo[index], row)

    def failed_attempt(index, row):
        """Retry, unless the same error came twice (or the attempts are used up)."""
        seen = errors.setdefault(index, [])
        seen.append(row["error"])
        if len(seen) >= max_attempts or (len(seen) >= 2 and seen[-1] == seen[-2]):
            finish(index, row)
        else:
            queue.appendleft(index)

    while queue or tasks:
        for aid, state in list(actors.items()):
            handle, ready, busy = state
            while ready and queue and busy < in_flight:
                index = queue.popleft()
                job = todo[index]
                tasks[handle.run.remote(job.as_dict())] = (index, aid)
                busy += 1
            state[2] = busy
        waiting = list(tasks) + list(ready_refs)
        done, _ = ray.wait(waiting, num_returns=1, timeout=1.0)
        for ref in done:
            if ref in ready_refs:
                aid = ready_refs.pop(ref)
                try:
                    info = ray.get(ref)
                except RayError:
                    if aid in actors:
                        replace(aid)
                    continue
                if info["error"] is not None:
                    message, code = info["error"]
                    err = DisnError(message)
                    err.exit_code = code
                    raise err
                if aid in actors:
                    actors[aid][1] = True
                    if first_ready is None:
                        first_ready = time.perf_counter() - t0
                continue
            index, aid = tasks.pop(ref)
            if aid in actors:
                actors[aid][2] -= 1
            try:
                row = ray.get(ref, timeout=60)
            except (RayActorError, GetTimeoutError):
                row = _failed_row(todo[index].name, todo[index].output, f"{todo[index].name}: {WORKER_DIED}", 1, None)
                if aid in actors:
                    replace(aid)
            except RayError as exc:
                message = f"{todo[index].name}: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
                row = _failed_row(todo[index].name, todo[index].output, message, 1, None)
            if row["status"] == "failed":
                failed_attempt(index, row)
            else:
                finish(index, row)
        signals.check()
        progress.update()
        table.checkpoint(order)
    stats = {"actors": len(actors), "replaced": replacements, "first_ready_s": first_ready, "peak_rss_mib": None}
    try:
        peaks = ray.get([a[0].peak_rss_mib.remote() for a in actors.values() if a[1]], timeout=30)
        stats["peak_rss_mib"] = max(peaks) if peaks else None
    except RayError:
        pass
    for handle, _, _ in actors.values():
        try:
            ray.kill(handle, no_restart=True)
        except Exception:  # noqa: BLE001
            pass
    return stats


def batch(
    inputs: list[str] = typer.Argument(
        ..., metavar="INPUT...", help="Image files, folders (recursive), list files (.txt .csv .parquet) or URIs."
    ),
    output: str = typer.Option(
        ..., "--output", "-o", help="Output folder or URI (file://, s3://, gs://...); results.jsonl goes there too."
    ),
    format: str = typer.Option("obj", "--format", "-f", help="Mesh format: obj, ply, glb, stl, off."),
    ray_address: str | None = typer.Option(
        None,
        "--ray-address",
        help="Join this Ray cluster (auto, ray://host:10001, host:port); default: start a local Ray.",
    ),
    num_cpus: int | None = typer.Option(None, help="CPUs of the local Ray (default: this machine's)."),
    cpus_per_actor: int = typer.Option(1, help="CPU slot of one worker (its onnxruntime threads)."),
    actors: int | None = typer.Option(None, help="Workers (default: the cluster's CPUs / --cpus-per-actor)."),
    in_flight: int = typer.Option(2, help="Images queued per worker at most (backpressure)."),
    max_attempts: int = typer.Option(3, help="Attempts per input; the same error twice ends them earlier."),
    column: str | None = typer.Option(None, help="Column of a CSV/Parquet list file (default: input, path, uri...)."),
    force: bool = typer.Option(False, "--force", help="Overwrite existing outputs."),
    skip_existing: bool = typer.Option(
        False, "--skip-existing", help="Skip inputs whose mesh exists (resume an interrupted run)."
    ),
    resolution: int = typer.Option(256, help="Cells per axis of the final grid."),
    base_resolution: int | None = typer.Option(None, help="Cells per axis of the coarsest octree level."),
    batch_points: int = typer.Option(8192, help="Points per SDF network call."),
    level: float = typer.Option(0.0, help="Iso value of the surface (object units; >0 thickens)."),
    dense: bool = typer.Option(False, "--dense", help="Evaluate the full grid instead of the octree."),
    octree_bound: str = typer.Option("local", "--octree-bound", help="Octree refinement: 'local' or 'lipschitz'."),
    foreground_ratio: float = typer.Option(0.8, help="Object size in the model image (longer side / image side)."),
    keep_framing: bool = typer.Option(False, "--keep-framing", help="Do not re-crop the object."),
    color: bool = typer.Option(True, "--color/--no-color", help="Vertex colours projected from the image."),
    min_part_ratio: float = typer.Option(0.0, help="Drop parts smaller than this x the largest."),
    faces: int | None = typer.Option(None, help="Simplify to about this many faces."),
    scale: float = typer.Option(1.0, help="Scale the mesh (object units: unit sphere)."),
    precision: str = typer.Option("fp32", help="SDF network precision: fp32 or int8."),
    spin: bool = typer.Option(True, "--spin/--no-spin", help="Idle onnxruntime threads busy-wait (--no-spin: sleep)."),
    model_dir: Path | None = typer.Option(
        None, "--model", help="Model folder, at the same path on every node (default: the shipped model)."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print each row of the results table to stdout."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress or summary on stderr."),
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks."),
):
    """Reconstruct many images on Ray workers: disn batch photos/ -o meshes/ [--ray-address auto]"""
    import dataclasses

    from disn_cli.pipeline import Options
    from disn_cli.runtime import DEFAULT_MODEL_DIR, available_precisions, read_manifest

    fmt = format.lower().lstrip(".")
    if fmt not in ("obj", "ply", "glb", "stl", "off"):
        raise UsageError(f"--format {fmt}: unknown; choose from glb, obj, off, ply, stl")
    for flag, value, lowest in (
        ("--cpus-per-actor", cpus_per_actor, 1),
        ("--in-flight", in_flight, 1),
        ("--max-attempts", max_attempts, 1),
        ("--actors", actors, 1),
        ("--num-cpus", num_cpus, 1),
    ):
        if value is not None and value < lowest:
            raise UsageError(f"{flag} {value}: must be at least {lowest}")
    if ray_address is not None and num_cpus is not None:
        raise UsageError("--num-cpus sizes a local Ray; a cluster at --ray-address has its own")
    options = Options(
        resolution=resolution,
        base_resolution=base_resolution,
        batch_points=batch_points,
        level=level,
        dense=dense,
        octree_bound=octree_bound,
        foreground_ratio=None if keep_framing else foreground_ratio,
        color=color,
        min_component_ratio=min_part_ratio,
        faces=faces,
        scale=scale,
    )
    options.validate()
    model_path = Path(os.path.abspath(model_dir)) if model_dir is not None else DEFAULT_MODEL_DIR
    manifest = read_manifest(model_path)  # checked here once, before any worker starts
    if precision not in available_precisions(manifest):
        raise UsageError(f"--precision {precision}: {model_path} has no {precision} point part")
    out_local = _local_path(output)
    if out_local is not None:
        if os.path.exists(out_local) and not os.path.isdir(out_local):
            raise OutputError(f"{output}: exists and is not a folder; disn batch writes into a folder")
        try:
            os.makedirs(out_local, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"{output}: cannot create the output folder ({exc.strerror or exc})") from None
    jobs = plan_jobs(inputs, output, fmt, column)
    lock = _lock_output(out_local) if out_local is not None else None
    order = [j.name for j in jobs]
    table = ResultsTable(output)
    table.open()
    progress = _Progress(len(jobs), quiet)
    counts = {"done": 0, "failed": 0, "skipped": 0}

    def take(job: BatchJob, row: dict, kept: dict | None = None) -> None:
        """A final row: counted, into the table (``kept``: the previous run's row of a skipped
        input, which stays there), printed with --json."""
        counts[row["status"]] += 1
        setattr(progress, row["status"], counts[row["status"]])
        table.record(kept or row)
        if row["status"] == "failed":
            progress.error(row["error"])
        for warning in row.get("warnings") or ():
            progress.warning(warning)
        if as_json:
            sys.stdout.write(json_line(row) + "\n")
            sys.stdout.flush()

    existing = _existing_outputs(jobs, output)
    todo = []
    for job in jobs:
        if job.target not in existing:
            todo.append(job)
        elif skip_existing:
            before = table.previous.get(job.name)
            keep = before is not None and before.get("status") == "done" and before.get("output") == job.output
            take(job, {"input": job.name, "output": job.output, "status": "skipped"}, before if keep else None)
        elif force:
            todo.append(job)
        else:
            message = _exists_message(job.output)
            take(job, _failed_row(job.name, job.output, message, OutputError.exit_code, manifest.get("model_version")))
    if out_local is not None:
        _remove_stale_temps(todo, out_local)

    signals = _Signals()
    signals.install()
    t_start = time.perf_counter()
    stats, start_s, exit_code, ray = {}, None, 0, None
    settings = {
        "model_dir": str(model_path),
        "threads": cpus_per_actor,
        "precision": precision,
        "spin": spin,
        "options": dataclasses.asdict(options),
        "fmt": fmt,
        "force": force,
        "skip_existing": skip_existing,
    }
    try:
        if todo:
            ray, start_s = _start_ray(ray_address, num_cpus)
            signals.install()  # ours again, whatever Ray installed
            signals.deferred = True
            progress.update(force=True)
            stats = _run_on_ray(
                ray,
                todo,
                settings,
                actors,
                cpus_per_actor,
                in_flight,
                max_attempts,
                take,
                progress,
                table,
                order,
                signals,
            )
    except _Stop as exc:
        exit_code = exc.code
    finally:
        progress.clear()
        try:
            table.finish(order)
        finally:
            if ray is not None:
                try:
                    ray.shutdown()
                except Exception:  # noqa: BLE001 - leaving anyway
                    pass
            if lock is not None:
                lock.close()
    seconds = time.perf_counter() - t_start
    if not quiet:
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
            what = "local Ray start" if ray_address is None else "Ray connect"
            parts.append(f"{what} {start_s:.1f} s")
            if stats.get("first_ready_s") is not None:
                parts.append(f"first worker ready {stats['first_ready_s']:.1f} s")
        if exit_code:
            parts.append(f"interrupted: {len(jobs) - sum(counts.values())} not finished")
        sys.stderr.write("; ".join(parts) + "\n")
        sys.stderr.flush()
    if exit_code:
        raise typer.Exit(exit_code)
    if counts["failed"]:
        raise typer.Exit(EXIT_SOME_FAILED)


def register(app: typer.Typer) -> None:
    """Add the ``batch`` command to the ``disn`` app."""
    app.command("batch")(batch)
