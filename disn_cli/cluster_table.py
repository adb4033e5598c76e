"""``disn batch``'s results table: ``results.jsonl`` (one JSON object a line) and
``results.parquet`` beside the meshes, one row per input with the fields of
``reconstruct --json`` plus ``model_version`` and ``attempts``.

Locally the rows are appended as they arrive, so a killed driver loses none that finished; on
object stores the whole table is rewritten now and then.  At the end of every run the table is
rewritten deduplicated, in input order, keeping the rows of inputs that were not part of it.
"""

from __future__ import annotations

import json
import math
import os
import time

from disn_cli.batch import json_line
from disn_cli.cluster_storage import filesystem, join_uri, local_path, put
from disn_cli.errors import OutputError

RESULTS_JSONL = "results.jsonl"
RESULTS_PARQUET = "results.parquet"
#: Seconds between full rewrites of the table on object stores (locally rows are appended).
REMOTE_TABLE_INTERVAL_S = 30.0


def exists_message(output: str) -> str:
    return f"{output}: already exists; pass --force to overwrite (or --skip-existing)"


def failed_row(name: str, output: str, error: str, exit_code: int, model_version: str | None) -> dict:
    return {
        "input": name,
        "output": output,
        "status": "failed",
        "error": error,
        "exit_code": exit_code,
        "model_version": model_version,
    }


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
        self.local = local_path(output)
        self.rows: dict[str, dict] = {}
        self.previous: dict[str, dict] = {}
        self._journal = None
        self._dirty_since: float | None = None

    def _path(self, name: str) -> str:
        return os.path.join(self.local, name) if self.local is not None else join_uri(self.output, name)

    def _read_text(self, name: str) -> str | None:
        try:
            if self.local is not None:
                with open(self._path(name), encoding="utf-8", errors="replace") as fh:
                    return fh.read()
            fs, path = filesystem(self._path(name))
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
                fs, p = filesystem(path)
                put(fs, p, data)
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
