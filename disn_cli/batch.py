"""The runner behind ``disn reconstruct``: inputs -> jobs (single file, folder or stdout), every
check that can be made before the first reconstruction, the worker pool of ``--jobs N``,
signals, progress and the summary.  The command in app.py parses flags and calls :func:`run`.

Exit codes: see :mod:`disn_cli.errors` and app.py.
"""

from __future__ import annotations

import errno
import json
import math
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from disn_cli.errors import DisnError, InputError, OutputError, UsageError

EXIT_SOME_FAILED = 1
EXIT_SIGINT = 130
EXIT_SIGTERM = 143


class Interrupted(Exception):
    def __init__(self, code: int):
        self.code = code


# --- messages ----------------------------------------------------------------------------------


def one_line(message: str) -> str:
    """The message with control characters escaped (a file name may hold a newline)."""
    if not any(ord(c) < 32 or ord(c) == 127 for c in message):
        return message
    return "".join(c.encode("unicode_escape").decode("ascii") if ord(c) < 32 or ord(c) == 127 else c for c in message)


def error_line(message: str) -> None:
    sys.stderr.write(f"disn: error: {one_line(message)}\n")
    sys.stderr.flush()


def warning_line(message: str) -> None:
    sys.stderr.write(f"disn: warning: {one_line(message)}\n")
    sys.stderr.flush()


def note_line(message: str) -> None:
    sys.stderr.write(f"disn: note: {one_line(message)}\n")
    sys.stderr.flush()


def stderr_console(quiet: bool):
    """rich console on stderr; lines are never wrapped (each message stays one line)."""
    from rich.console import Console

    return Console(stderr=True, quiet=quiet, highlight=False, soft_wrap=True)


def json_line(record: dict) -> str:
    """Strict JSON (no NaN / Infinity tokens: non-finite numbers become null)."""
    return json.dumps(_finite(record), allow_nan=False)


def _finite(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


# --- machine bounds ----------------------------------------------------------------------------


def cpu_cores() -> int:
    """Cores this process may run on (the affinity mask where there is one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def check_threads(threads: int) -> int:
    """``--threads``: 0 (all cores) up to the cores of this machine; more only oversubscribes."""
    cores = cpu_cores()
    if not 0 <= threads <= cores:
        raise UsageError(f"--threads {threads}: must be between 0 (all cores) and {cores}, the cores of this machine")
    return threads


def worker_count(jobs: int, inputs: int) -> int:
    """Worker processes for ``--jobs``: at most one per input and one per core."""
    return max(1, min(jobs, inputs, cpu_cores()))


def model_threads(threads: int, jobs: int) -> int:
    """Intra-op threads per worker process so that jobs x threads fits the cores."""
    total = threads or cpu_cores()
    return max(1, total // jobs)


# --- inputs and jobs ---------------------------------------------------------------------------


@dataclass
class Job:
    """One input and where its files go."""

    source: object  # Path or bytes (stdin)
    name: str  # shown in messages
    output: Path | None  # None: stdout
    relative: str  # output stem
    preview: Path | None = None
    save_input: Path | None = None
    replace: bool = False  # an empty or unreadable earlier output under --skip-existing


_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".webp", ".bmp", ".tif", ".tiff", ".gif")


def _walk(folder: Path):
    """(folder, sorted file names) for every folder under ``folder``, depth first, iterative
    (any depth) and without following symlinked folders (a loop cannot hang the walk)."""
    stack = [folder]
    while stack:
        current = stack.pop()
        try:
            with os.scandir(current) as it:
                entries = list(it)
        except OSError:
            continue
        files, dirs = [], []
        for e in entries:
            try:
                (dirs if e.is_dir(follow_symlinks=False) else files).append(e.name)
            except OSError:
                files.append(e.name)
        yield current, sorted(files)
        stack.extend(current / d for d in sorted(dirs, reverse=True))


def expand_inputs(inputs: list[str], quiet: bool = False) -> tuple[list[tuple[object, str, str]], bool]:
    """Inputs -> [(source, display name, relative output stem)], saw_folder.

    Folders are walked recursively; their images are recognised by content.  Files of a known
    but unsupported image format (HEIC, PSD, SVG, ...) are named in a note and skipped.
    Relative stems mirror the folder tree and never contain '..' or an absolute part.
    """
    from disn_cli.image import _EXPECTED, is_image_file, read_stream, unsupported_kind

    items = []
    saw_folder = False
    for raw in inputs:
        if raw == "":
            raise UsageError("INPUT '': an empty path; give an image file, a folder or - for stdin")
        if raw == "-":
            stream = sys.stdin.buffer if sys.stdin is not None else None
            items.append((read_stream(stream), "<stdin>", "stdin"))
            continue
        path = Path(raw)
        if path.is_dir():
            saw_folder = True
            found, skipped = [], []
            for root, files in _walk(path):
                for f in files:
                    p = root / f
                    # by content; an entry named like an image that is not one (text, a FIFO, a
                    # dangling or looping symlink, a file deleted since) is kept so that its
                    # failure is reported instead of silently skipped
                    if is_image_file(p) or (p.suffix.lower() in _IMAGE_SUFFIXES and not p.is_dir()):
                        found.append(p)
                    else:
                        kind = unsupported_kind(p)
                        if kind is not None:
                            skipped.append((p, kind))
            if not quiet:
                for p, kind in skipped:
                    note_line(f"skipped {p}: {kind} images are not supported ({_EXPECTED})")
            if not found:
                if skipped:
                    kinds = ", ".join(sorted({k for _p, k in skipped}))
                    raise InputError(
                        f"{path}: folder holds no supported image files ({len(skipped)} skipped: {kinds}; "
                        f"{_EXPECTED}); convert them, e.g. to PNG"
                    )
                raise InputError(f"{path}: folder holds no image files")
            for p in found:
                rel = p.relative_to(path).with_suffix("")
                items.append((p, str(p), rel.as_posix()))
        else:
            items.append((path, str(path), Path(path.name).stem or "mesh"))
    return items, saw_folder


def _probe_folder(folder: Path, flag: str, named: Path | None = None, created: list[str] | None = None) -> None:
    """Create ``folder`` (and parents) and check that files can be created in it, before any
    work: a destination that refuses files (read-only, /proc, permissions) fails at once.  The
    folders it creates are added to ``created``."""
    from disn_cli import output

    try:
        made = output.make_folders(folder)
        if created is not None:
            created.extend(made)
    except FileExistsError:
        raise OutputError(f"{named or folder}: {folder} exists and is not a folder ({flag})") from None
    except OSError as exc:
        raise OutputError(f"{named or folder}: cannot create the folder {folder} ({exc.strerror or exc})") from None
    probe = folder / output.temp_name("probe", output.name_max(str(folder)))
    try:
        _probe(folder, probe)
    except OSError as exc:
        raise OutputError(f"{named or folder}: {output.failure_reason(probe, exc)}") from None


def _probe(folder: Path, probe: Path) -> None:
    """Create a file in ``folder`` and remove it.  O_TMPFILE (Linux) makes an unnamed one, so an
    interrupt cannot leave it behind; elsewhere a named probe, removed whatever happens."""
    if hasattr(os, "O_TMPFILE"):
        try:
            os.close(os.open(folder, os.O_TMPFILE | os.O_WRONLY, 0o600))
            return
        except OSError as exc:
            if exc.errno not in (errno.EOPNOTSUPP, errno.EISDIR, errno.EINVAL):
                raise
    try:
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
    finally:
        try:
            os.unlink(probe)
        except OSError:
            pass


def _side_base(value: Path | None, flag: str, folder_mode: bool, created: list[str] | None = None) -> Path | None:
    """``--preview`` / ``--save-input``: a PNG file in single-file runs, a folder in folder
    runs (an existing file or a name ending in an image extension is refused there)."""
    if value is None:
        return None
    if folder_mode:
        if value.exists() and not value.is_dir():
            raise UsageError(f"{flag} {value}: a folder run writes one picture per input; give a folder, not a file")
        if not value.exists() and value.suffix.lower() in _IMAGE_SUFFIXES:
            raise UsageError(
                f"{flag} {value}: looks like a file, but a folder run writes one picture per input; "
                f"give a folder (e.g. {value.with_suffix('')}/)"
            )
        _probe_folder(value, flag, created=created)
        return value
    if value.is_dir():
        raise UsageError(f"{flag} {value}: is a folder; give a PNG file name")
    _probe_folder(value.parent, flag, value, created)
    return value


@dataclass
class Plan:
    jobs: list[Job]
    fmt: str
    folder_mode: bool
    failed: list[tuple[Job, OutputError]] = field(default_factory=list)  # refused before any work
    skipped: list[Job] = field(default_factory=list)


def plan_jobs(
    inputs: list[str],
    output: str,
    fmt: str | None,
    preview: Path | None = None,
    save_input: Path | None = None,
    force: bool = False,
    skip_existing: bool = False,
    quiet: bool = False,
    created: list[str] | None = None,
) -> Plan:
    """Decide single-file / folder / stdout mode and every output path; check them all.  The
    folders that the checks create are added to ``created``."""
    from disn_cli.mesh import EXPORTERS, format_from_path

    if output == "":
        raise UsageError("-o '': an empty path; give a mesh file, a folder or - for stdout")
    if fmt is not None:
        fmt = fmt.lower().lstrip(".")
        if fmt not in EXPORTERS:
            raise UsageError(f"--format {fmt}: unknown; choose from {', '.join(sorted(EXPORTERS))}")
    items, saw_folder = expand_inputs(inputs, quiet)
    if output == "-":
        if fmt is None:
            raise UsageError("-o -: writing to stdout needs --format (obj, ply, glb, stl, off)")
        if len(items) != 1:
            raise UsageError("-o -: stdout takes exactly one input")
        jobs = [Job(items[0][0], items[0][1], None, items[0][2])]
        folder_mode = False
    else:
        out = Path(output)
        folder_mode = saw_folder or len(items) > 1 or out.is_dir() or output.endswith(("/", os.sep))
        if not folder_mode:
            file_fmt = fmt if fmt is not None and not out.suffix else format_from_path(out)
            if fmt is not None and fmt != file_fmt:
                raise UsageError(f"--format {fmt} contradicts the extension of {out}")
            fmt = file_fmt
            jobs = [Job(items[0][0], items[0][1], out, items[0][2])]
            _probe_folder(out.parent, "-o", out, created)
        else:
            if out.exists() and not out.is_dir():
                raise OutputError(f"{out}: exists and is not a folder; several inputs need an output folder")
            if not out.exists() and out.suffix.lower().lstrip(".") in EXPORTERS:
                raise UsageError(
                    f"-o {out}: names a mesh file, but the inputs are a folder or several files; give an output "
                    f"folder (e.g. -o {out.with_suffix('')}/ --format {out.suffix.lower().lstrip('.')})"
                )
            fmt = fmt or "obj"
            _probe_folder(out, "-o", created=created)
            jobs = _folder_jobs(items, out, fmt)
    preview_base = _side_base(preview, "--preview", folder_mode, created)
    input_base = _side_base(save_input, "--save-input", folder_mode, created)
    for job in jobs:
        if folder_mode:
            job.preview = preview_base / f"{job.relative}_preview.png" if preview_base else None
            job.save_input = input_base / f"{job.relative}_input.png" if input_base else None
        else:
            job.preview, job.save_input = preview_base, input_base
    _check_overlaps(jobs, [src for src, _n, _r in items if isinstance(src, Path)])
    return _sort_existing(jobs, fmt, folder_mode, force, skip_existing)


def _folder_jobs(items: list[tuple[object, str, str]], out: Path, fmt: str) -> list[Job]:
    """One job per input of a folder run, mirrored under ``out``, each with its own name."""
    jobs, seen = [], set()
    root = out.resolve()
    for source, name, rel in items:
        target = out / f"{rel}.{fmt}"
        # names come from relative paths inside the input folders or from base names, so they
        # stay inside the output folder; check anyway (defence in depth).  Only the folder is
        # resolved: an existing output that is a symlink is replaced itself, never written
        # through (the writer renames over the link).
        folder = target.parent.resolve()
        if folder != root and root not in folder.parents:
            raise OutputError(f"{name}: output name would escape {out}")
        stem, n = rel, 0
        while target in seen:  # same stem twice (a.png + a.jpg, or x.png from two folders)
            n += 1
            stem = f"{rel}_{n}"
            target = out / f"{stem}.{fmt}"
        seen.add(target)
        jobs.append(Job(source, name, target, stem))
    return jobs


def _check_overlaps(jobs: list[Job], input_paths: list[Path]) -> None:
    """Never write over an input, never two outputs of a run on one file, never over a device."""
    from disn_cli import output as out_mod

    inputs_real = {os.path.realpath(p) for p in input_paths}
    inputs_ino = set()
    for p in input_paths:
        try:
            st = os.stat(p)
            inputs_ino.add((st.st_dev, st.st_ino))
        except OSError:
            pass
    written: dict[str, str] = {}
    for job in jobs:
        for path, flag in ((job.output, "-o"), (job.preview, "--preview"), (job.save_input, "--save-input")):
            if path is None:
                continue
            key = os.path.realpath(path)
            try:
                st = os.stat(path)
                same = (st.st_dev, st.st_ino) in inputs_ino
            except OSError:
                same = False
            if same or key in inputs_real:
                raise UsageError(f"{flag} {path}: is an input image; choose another name")
            if key in written:
                raise UsageError(f"{flag} {path}: also the {written[key]} output; give each output its own name")
            written[key] = flag
            out_mod.check_replaceable(path)


def _sort_existing(jobs: list[Job], fmt: str, folder_mode: bool, force: bool, skip_existing: bool) -> Plan:
    """Jobs to run, to skip (done earlier) and refused (their output exists, no --force)."""
    from disn_cli import output as out_mod

    plan = Plan([], fmt, folder_mode)
    for job in jobs:
        if job.output is not None and job.output.exists():
            if skip_existing and out_mod.is_complete(job.output):
                plan.skipped.append(job)
                continue
            if skip_existing:  # empty or unreadable: not done, redone
                job.replace = True
            elif not force:
                plan.failed.append(
                    (job, OutputError(f"{job.output}: already exists; pass --force to overwrite (or --skip-existing)"))
                )
                continue
        side = [p for p in (job.preview, job.save_input) if p is not None and os.path.lexists(p)]
        if side and not (force or job.replace):
            plan.failed.append((job, OutputError(f"{side[0]}: already exists; pass --force to overwrite")))
            continue
        plan.jobs.append(job)
    return plan


# --- one job (in-process or in a worker process) -----------------------------------------------

_WORKER: dict = {}


def process(job: Job, fmt: str, force: bool, model=None, options=None, progress_cb=None) -> dict:
    """Reconstruct one job and publish its files (mesh first, then its preview and input PNGs,
    all or none); returns the JSON record (raises DisnError)."""
    from disn_cli import mesh as mesh_mod
    from disn_cli import output, pipeline

    model = model or _WORKER["model"]
    options = options or _WORKER["options"]
    force = force or job.replace
    t0 = time.perf_counter()
    if job.output is not None and job.output.exists() and not force:
        raise OutputError(f"{job.output}: already exists; pass --force to overwrite (or --skip-existing)")
    result = pipeline.reconstruct(model, job.source, job.name, options, progress_cb)
    t = time.perf_counter()
    if job.output is not None:
        try:
            output.make_folders(job.output.parent)
        except FileExistsError:
            raise OutputError(f"{job.output}: {job.output.parent} is not a folder") from None
        except OSError as exc:
            raise output.output_error(job.output, exc, "mesh") from None
    for side in (job.preview, job.save_input):
        if side is not None:
            try:
                output.make_folders(side.parent)
            except OSError as exc:
                raise output.output_error(side, exc, "picture") from None
    written = 0
    with output.Commit() as commit:
        if job.output is not None:
            written = mesh_mod.stage_mesh(commit, result.mesh, job.output, fmt, force=force)
        if job.preview is not None:
            from disn_cli.preview import preview_bytes

            t_preview = time.perf_counter()
            commit.add(job.preview, preview_bytes(result), "preview", force)
            result.seconds["preview"] = time.perf_counter() - t_preview
        if job.save_input is not None:
            from disn_cli.image import png_from_array

            commit.add(job.save_input, png_from_array(result.prepared.model_rgb), "image", force)
        if job.output is None:
            data = mesh_mod.mesh_bytes(result.mesh, fmt)
            try:
                sys.stdout.buffer.write(data)
                sys.stdout.buffer.flush()
            except BrokenPipeError:
                raise
            except OSError as exc:  # e.g. > /dev/full: a clear error, and no second one at exit
                _discard_stdout()
                raise OutputError(f"<stdout>: cannot write the mesh ({exc.strerror or exc})") from None
            written = len(data)
        commit.publish()
    result.seconds["write"] = time.perf_counter() - t
    return {
        "input": job.name,
        "output": str(job.output) if job.output else "-",
        "status": "done",
        "seconds": round(time.perf_counter() - t0, 4),
        "stage_seconds": {k: round(v, 4) for k, v in result.seconds.items()},
        "evaluations": result.evaluations,
        "dense_evaluations": result.dense_evaluations,
        "precision": model.precision,
        "vertices": result.mesh.n_vertices,
        "faces": result.mesh.n_faces,
        "bytes": written,
        "camera": result.camera_json(),
        "warnings": result.warnings,
    }


def _discard_stdout() -> None:
    """Point fd 1 at /dev/null so that the interpreter's final flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass


def _worker_sigterm(signum, frame):
    if _WORKER.get("busy"):
        raise Interrupted(EXIT_SIGTERM)  # unwinds the job: its temporary files are removed
    os._exit(EXIT_SIGTERM)  # idle: nothing to clean up


def _die_with_parent(parent_pid: int) -> None:
    """Stop this worker (SIGTERM: a busy one removes its temporary files) when the parent dies,
    even by SIGKILL: PR_SET_PDEATHSIG on Linux, and a watcher of the parent pid elsewhere."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        PR_SET_PDEATHSIG = 1
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent_pid:  # the parent died before the request took effect
        os._exit(EXIT_SIGTERM)

    def watch():
        while os.getppid() == parent_pid:
            time.sleep(0.5)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, name="disn-parent-watch", daemon=True).start()


def _worker_init(parent_pid, model_dir, threads, provider, precision, spin, options_dict):
    from disn_cli.pipeline import Options

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles interrupts
    signal.signal(signal.SIGTERM, _worker_sigterm)  # how the parent stops a run
    _die_with_parent(parent_pid)
    _WORKER["model"] = load_model(model_dir, threads, provider, precision, spin)
    _WORKER["options"] = Options(**options_dict)


def _process_in_worker(job, fmt, force):
    try:
        _WORKER["busy"] = True
        return process(job, fmt, force)
    except DisnError as exc:
        return _failed_record(job, str(exc), exc.exit_code)
    except Interrupted:  # stopped by the parent: leave instead of taking the next job
        os._exit(EXIT_SIGTERM)
    finally:
        _WORKER["busy"] = False


def _failed_record(job: Job, message: str, code: int) -> dict:
    return {
        "input": job.name,
        "output": str(job.output) if job.output else "-",
        "status": "failed",
        "error": message,
        "exit_code": code,
    }


def _stop_workers(pool) -> None:
    """SIGTERM the pool's worker processes (each removes its temporary files and exits)."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        try:
            proc.terminate()
        except (OSError, AttributeError, ValueError):
            pass


def load_model(model_dir: Path | None, threads: int, provider: str, precision: str = "fp32", spin: bool = True):
    from disn_cli.runtime import Model

    return Model(model_dir, threads=threads, provider=provider, precision=precision, spinning=spin)


# --- the run -----------------------------------------------------------------------------------


def _install_signal_handlers():
    from disn_cli import signals

    handler = signals.handler(lambda signum: Interrupted(EXIT_SIGTERM if signum == signal.SIGTERM else EXIT_SIGINT))
    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGINT, handler)


def _progress_cb(progress, task):
    if progress is None:
        return None

    def cb(level_index, levels, done, total):
        progress.update(task, description=f"level {level_index + 1}/{levels}", completed=done, total=total)

    return cb


def _new_progress(console):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(
        TextColumn("{task.fields[name]}"),
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        transient=True,
    )


@dataclass
class RunSettings:
    inputs: list[str]
    output: str
    fmt: str | None
    force: bool
    skip_existing: bool
    preview: Path | None
    save_input: Path | None
    as_json: bool
    quiet: bool
    debug: bool
    jobs: int
    threads: int
    provider: str
    precision: str
    spin: bool
    model_dir: Path | None


class _Runner:
    """The state of one run: records, failures, the exit code, and how each is reported."""

    def __init__(self, settings: RunSettings, options, plan: Plan):
        self.s, self.options, self.plan = settings, options, plan
        self.console = stderr_console(settings.quiet)
        self.show_progress = self.console.is_terminal and not settings.quiet
        self.records: list[dict] = []
        self.failed: list[tuple[Job, str]] = []
        self.exit_code = 0

    def emit(self, rec: dict) -> None:
        if self.s.as_json:
            sys.stdout.write(json_line(rec) + "\n")
            sys.stdout.flush()

    def done(self, rec: dict) -> None:
        self.records.append(rec)
        if not self.s.quiet:
            for w in rec.get("warnings") or ():
                warning_line(w)
        self.emit(rec)

    def fail(self, job: Job, message: str, code: int) -> None:
        if not self.plan.folder_mode:
            self.exit_code = code
        self.failed.append((job, message))
        error_line(message)
        self.emit(_failed_record(job, message, code))

    def run_here(self, todo: list[Job], model) -> None:
        """One job after the other in this process, a progress bar per image."""
        from rich.markup import escape

        progress = _new_progress(self.console) if self.show_progress else None
        if progress:
            progress.start()
        try:
            for i, job in enumerate(todo):
                label = escape(f"[{i + 1}/{len(todo)}] {one_line(Path(job.name).name)}")
                task = progress.add_task("", name=label) if progress else None
                try:
                    self.done(
                        process(job, self.plan.fmt, self.s.force, model, self.options, _progress_cb(progress, task))
                    )
                except DisnError as exc:
                    if self.s.debug:
                        import traceback

                        traceback.print_exc()
                    self.fail(job, str(exc), exc.exit_code)
                finally:
                    if progress:
                        progress.remove_task(task)
        finally:
            if progress:
                progress.stop()

    def run_pool(self, todo: list[Job], workers: int) -> None:
        """The jobs on ``workers`` processes, reported as they finish, one progress bar."""
        from concurrent.futures import ProcessPoolExecutor, as_completed

        s = self.s
        pool = ProcessPoolExecutor(
            workers,
            initializer=_worker_init,
            initargs=(
                os.getpid(),
                s.model_dir,
                model_threads(s.threads, workers),
                s.provider,
                s.precision,
                s.spin,
                self.options.__dict__,
            ),
        )
        progress = _new_progress(self.console) if self.show_progress else None
        task = progress.add_task("", name="images", total=len(todo)) if progress else None
        if progress:
            progress.start()
        pending = {}
        try:
            pending = {pool.submit(_process_in_worker, job, self.plan.fmt, s.force): job for job in todo}
            for fut in as_completed(pending):
                job = pending.pop(fut)
                rec = fut.result()
                if rec["status"] == "failed":
                    self.fail(job, rec["error"], rec["exit_code"])
                else:
                    self.done(rec)
                if progress:
                    progress.update(task, advance=1)
        except Interrupted:
            # stop now: drop the queued jobs, stop the running ones (not wait for all)
            for fut in pending:
                fut.cancel()
            _stop_workers(pool)
            pool.shutdown(wait=True, cancel_futures=True)
            for fut in pending:  # finished meanwhile
                if fut.done() and not fut.cancelled() and fut.exception() is None:
                    rec = fut.result()
                    if rec["status"] != "failed":
                        self.records.append(rec)
                        self.emit(rec)
            raise
        finally:
            if progress:
                progress.stop()
            pool.shutdown(wait=True, cancel_futures=True)


def run(settings: RunSettings, options) -> int:
    """Plan, check, reconstruct every job; returns the exit code.  A folder that the checks
    created and that the run left empty (nothing written: failed, refused, interrupted) is
    removed again."""
    from disn_cli import output

    created: list[str] = []
    try:
        return _run(settings, options, created)
    finally:
        output.remove_empty_folders(created)


def _jobs_note(jobs: int, workers: int, inputs: int) -> str | None:
    """The note when ``--jobs`` asks for more workers than :func:`worker_count` gives."""
    if workers >= jobs or inputs == 0:
        return None
    cores = cpu_cores()
    why = []
    if inputs < jobs:
        why.append(f"{inputs} input{'s' if inputs != 1 else ''} to reconstruct")
    if cores < jobs:
        why.append(f"{cores} core{'s' if cores != 1 else ''} here")
    return (
        f"--jobs {jobs} clamped to {workers} worker process{'es' if workers != 1 else ''}: "
        f"at most one per input and one per core ({', '.join(why)})"
    )


def _run(settings: RunSettings, options, created: list[str]) -> int:
    from disn_cli import output

    s = settings
    plan = plan_jobs(s.inputs, s.output, s.fmt, s.preview, s.save_input, s.force, s.skip_existing, s.quiet, created)
    if plan.folder_mode and (options.mask_path is not None or options.camera_path is not None) and len(plan.jobs) > 1:
        raise UsageError("--mask and --camera apply to one image; run them per image")
    stale = output.remove_stale_temps(
        p for job in plan.jobs for p in (job.output, job.preview, job.save_input) if p is not None
    )
    if not s.quiet:
        for p in stale:
            note_line(f"removed {p}, a temporary file left by an interrupted run")
    workers = worker_count(s.jobs, len(plan.jobs))
    note = _jobs_note(s.jobs, workers, len(plan.jobs))
    if note is not None and not s.quiet:
        note_line(note)
    model = load_model(
        s.model_dir, s.threads if workers == 1 else model_threads(s.threads, workers), s.provider, s.precision, s.spin
    )
    runner = _Runner(s, options, plan)
    _install_signal_handlers()
    t_start = time.perf_counter()
    for job in plan.skipped:
        runner.emit({"input": job.name, "output": str(job.output), "status": "skipped"})
    for job, exc in plan.failed:
        runner.fail(job, str(exc), exc.exit_code)
    todo = plan.jobs
    try:
        if workers > 1:
            runner.run_pool(todo, workers)
        else:
            runner.run_here(todo, model)
    except Interrupted as stop:
        runner.exit_code = stop.code
        in_todo = {id(job) for job in todo}
        left = len(todo) - len(runner.records) - sum(id(job) in in_todo for job, _m in runner.failed)
        runner.console.print(f"[yellow]interrupted[/]: {len(runner.records)} done, {left} not started or stopped")
    if plan.folder_mode and not s.quiet:
        _summary(runner.console, runner.records, plan.skipped, runner.failed, time.perf_counter() - t_start)
    if runner.exit_code:
        return runner.exit_code
    return EXIT_SOME_FAILED if runner.failed else 0


def _summary(console, records, skipped, failed, seconds):
    """The counts of a folder run (each failure was already reported once, as it happened)."""
    from rich.table import Table

    table = Table(title="disn reconstruct", show_header=True)
    for col in ("done", "skipped", "failed", "seconds", "s/image"):
        table.add_column(col, justify="right")
    per = seconds / len(records) if records else 0.0
    table.add_row(str(len(records)), str(len(skipped)), str(len(failed)), f"{seconds:.1f}", f"{per:.2f}")
    console.print(table)
