"""``disn batch``'s reconstruction worker, a Ray actor: one :class:`disn_cli.runtime.Model` (the
ONNX sessions, loaded once per actor), one job at a time.  It reads its input itself and writes
its mesh itself (local or shared paths: temp + rename through
:func:`disn_cli.mesh.write_mesh_atomic`; object stores: one put of the complete object), then
returns the row of the results table; no image or mesh passes through the driver.  The meshes
are the bytes ``disn reconstruct`` writes for the same input and options (the same
:func:`disn_cli.pipeline.reconstruct` and exporters).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from disn_cli.cluster_storage import filesystem, put
from disn_cli.cluster_table import exists_message, failed_row
from disn_cli.errors import DisnError, InputError, ModelError, OutputError
from disn_cli.output import is_complete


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
        fs, path = filesystem(job["target"])
        return fs.exists(path)

    def _read(self, job: dict):
        if job["local_in"]:
            return Path(job["source"])
        fs, path = filesystem(job["source"])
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
            overwrite = self.force or job.get("rewrite", False)
            return mesh_mod.write_mesh_atomic(result.mesh, target, self.fmt, force=overwrite)
        data = mesh_mod.mesh_bytes(result.mesh, self.fmt)
        fs, path = filesystem(job["target"])
        try:
            put(fs, path, data)
        except (OSError, ValueError) as exc:
            raise OutputError(f"{job['output']}: cannot write the mesh ({type(exc).__name__}: {exc})") from None
        return len(data)

    def run(self, job: dict) -> dict:
        """Reconstruct one job and write its mesh; returns its row (never raises for one input).
        ``job["rewrite"]`` (the retry of a job whose actor died): an existing mesh is this run's
        own, written before the death, and is rewritten rather than refused."""
        from disn_cli import pipeline

        t0 = time.perf_counter()
        try:
            if self.error is not None:
                raise ModelError(self.error[0])
            if self._exists(job) and not job.get("rewrite"):
                incomplete = job["local_out"] and not is_complete(job["target"])
                if self.skip_existing and not incomplete:
                    return {"input": job["name"], "output": job["output"], "status": "skipped"}
                if self.skip_existing:  # an empty or unreadable earlier file: redone, as reconstruct does
                    job = {**job, "rewrite": True}
                elif not self.force:
                    raise OutputError(exists_message(job["output"]))
            result = pipeline.reconstruct(self.model, self._read(job), job["name"], self.options)
            t = time.perf_counter()
            written = self._write(job, result)
            result.seconds["write"] = time.perf_counter() - t
        except DisnError as exc:
            if isinstance(exc, OutputError) and self.skip_existing and self._exists_quietly(job):
                # another writer finished it meanwhile (a driver killed just before)
                return {"input": job["name"], "output": job["output"], "status": "skipped"}
            return failed_row(job["name"], job["output"], str(exc), exc.exit_code, self.model_version)
        except Exception as exc:  # noqa: BLE001 - one bad input never kills the run
            message = f"{job['name']}: internal error: {type(exc).__name__}: {exc}"
            return failed_row(job["name"], job["output"], message, 1, self.model_version)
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
