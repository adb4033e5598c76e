"""One ``disn batch`` run, from the driver's side: the output folder (created, locked, what
exists there, temporary files that killed writers left), the jobs to run or skip, SIGINT /
SIGTERM, the rows as they arrive (counted, into the table, on stdout with ``--json``), Ray
(started only when there is work), and the summary.

A rerun with ``--skip-existing`` skips the inputs whose mesh exists (a mesh is only ever
complete) and keeps their rows.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from typing import TYPE_CHECKING

from disn_cli.cluster_plan import plan_jobs
from disn_cli.cluster_progress import Progress, summary_line
from disn_cli.cluster_scheduler import run_on_ray, start_ray
from disn_cli.cluster_storage import filesystem, local_path
from disn_cli.cluster_table import RESULTS_JSONL, RESULTS_PARQUET, ResultsTable, exists_message, failed_row, json_line
from disn_cli.errors import OutputError
from disn_cli.output import is_complete

if TYPE_CHECKING:
    from disn_cli.cluster_plan import BatchJob

EXIT_SOME_FAILED = 1
EXIT_SIGINT = 130
EXIT_SIGTERM = 143

LOCK_NAME = ".disn-batch.lock"


class Stop(Exception):
    def __init__(self, code: int):
        self.code = code


class Signals:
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
        raise Stop(code)

    def install(self) -> None:
        signal.signal(signal.SIGTERM, self.handler)
        signal.signal(signal.SIGINT, self.handler)

    def check(self) -> None:
        if self.code is not None:
            raise Stop(self.code)


def lock_output(folder: str):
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


def remove_stale_temps(jobs: list[BatchJob], folder: str) -> int:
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


def existing_outputs(jobs: list[BatchJob], output: str) -> set[str]:
    """Targets of ``jobs`` that exist (object stores: one listing of the output prefix)."""
    local = [j for j in jobs if j.local_out]
    found = {j.target for j in local if os.path.lexists(j.target)}
    if len(local) < len(jobs):
        fs, root = filesystem(output)
        try:
            listed = set(fs.find(root)) if fs.exists(root) else set()
        except OSError as exc:
            raise OutputError(f"{output}: cannot list ({exc})") from None
        found |= {j.target for j in jobs if not j.local_out and filesystem(j.target)[1] in listed}
    return found


def _prepare_output_folder(output: str, folder: str) -> None:
    """Create the local output folder; OutputError when ``output`` is a file or cannot be made."""
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise OutputError(f"{output}: exists and is not a folder; disn batch writes into a folder")
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{output}: cannot create the output folder ({exc.strerror or exc})") from None


class RowCollector:
    """The final rows of a run: counted, into the table, errors and warnings on stderr, each
    row on stdout with ``--json``."""

    def __init__(self, progress: Progress, table: ResultsTable, as_json: bool):
        self.progress = progress
        self.table = table
        self.as_json = as_json
        self.counts = {"done": 0, "failed": 0, "skipped": 0}

    def take(self, job: BatchJob, row: dict, kept: dict | None = None) -> None:
        """A final row: counted, into the table (``kept``: the previous run's row of a skipped
        input, which stays there), printed with --json."""
        counts = self.counts
        counts[row["status"]] += 1
        setattr(self.progress, row["status"], counts[row["status"]])
        self.table.record(kept or row)
        if row["status"] == "failed":
            self.progress.error(row["error"])
        for warning in row.get("warnings") or ():
            self.progress.warning(warning)
        if self.as_json:
            sys.stdout.write(json_line(row) + "\n")
            sys.stdout.flush()


def _jobs_to_run(
    jobs: list[BatchJob],
    output: str,
    rows: RowCollector,
    skip_existing: bool,
    force: bool,
    model_version: str | None,
) -> list[BatchJob]:
    """The jobs whose mesh does not exist yet (with ``--force``: all).  An existing mesh is a
    skipped row with ``--skip-existing`` (keeping the previous run's row where it is the same
    output, done), otherwise a failed one."""
    existing = existing_outputs(jobs, output)
    todo = []
    for job in jobs:
        if job.target not in existing:
            todo.append(job)
        elif skip_existing and job.local_out and not is_complete(job.target):
            todo.append(job)  # an empty or unreadable earlier file: not done, redone (as reconstruct does)
        elif skip_existing:
            before = rows.table.previous.get(job.name)
            keep = before is not None and before.get("status") == "done" and before.get("output") == job.output
            rows.take(job, {"input": job.name, "output": job.output, "status": "skipped"}, before if keep else None)
        elif force:
            todo.append(job)
        else:
            message = exists_message(job.output)
            rows.take(job, failed_row(job.name, job.output, message, OutputError.exit_code, model_version))
    return todo


def run_batch(
    *,
    inputs: list[str],
    output: str,
    fmt: str,
    column: str | None,
    worker_settings: dict,
    model_version: str | None,
    ray_address: str | None,
    num_cpus: int | None,
    actors: int | None,
    cpus_per_actor: int,
    in_flight: int,
    max_attempts: int,
    force: bool,
    skip_existing: bool,
    as_json: bool,
    quiet: bool,
) -> int:
    """Run the batch (options already checked); returns the exit code: 0, 1 when some input
    failed, 130 / 143 after SIGINT / SIGTERM.  ``worker_settings``: the arguments of
    :class:`disn_cli.cluster_worker.BatchWorker`."""
    out_local = local_path(output)
    if out_local is not None:
        _prepare_output_folder(output, out_local)
    jobs = plan_jobs(inputs, output, fmt, column)
    lock = lock_output(out_local) if out_local is not None else None
    order = [j.name for j in jobs]
    table = ResultsTable(output)
    table.open()
    progress = Progress(len(jobs), quiet)
    rows = RowCollector(progress, table, as_json)
    todo = _jobs_to_run(jobs, output, rows, skip_existing, force, model_version)
    if out_local is not None:
        remove_stale_temps(todo, out_local)

    signals = Signals()
    signals.install()
    t_start = time.perf_counter()
    stats, start_s, exit_code, ray = {}, None, 0, None
    try:
        if todo:
            ray, start_s = start_ray(ray_address, num_cpus)
            signals.install()  # ours again, whatever Ray installed
            signals.deferred = True
            progress.update(force=True)
            stats = run_on_ray(
                ray,
                todo,
                worker_settings,
                actors,
                cpus_per_actor,
                in_flight,
                max_attempts,
                rows.take,
                progress,
                table,
                order,
                signals,
            )
    except Stop as exc:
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
    counts = rows.counts
    if not quiet:
        unfinished = len(jobs) - sum(counts.values()) if exit_code else None
        sys.stderr.write(summary_line(counts, seconds, stats, start_s, ray_address is not None, unfinished) + "\n")
        sys.stderr.flush()
    if exit_code:
        return exit_code
    return EXIT_SOME_FAILED if counts["failed"] else 0
