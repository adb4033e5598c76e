"""``disn batch``'s use of Ray: start a local Ray or join a cluster, then hand the jobs to
reconstruction actors (:class:`disn_cli.cluster_worker.BatchWorker`).

Backpressure: at most ``--in-flight`` jobs are assigned to an actor at a time, the rest wait in
the driver as a queue of indices, so memory stays flat however many inputs there are.  A failed
input is retried (on any actor) until the same error comes twice or ``--max-attempts`` are used
up.  An actor that dies (node lost, out of memory) is replaced, and the image it was running is
retried; after :data:`MAX_ACTOR_REPLACEMENTS` deaths the run stops.

Ray is imported by :func:`start_ray` only, never at module import.
"""

from __future__ import annotations

import os
import time
from typing import TYPE_CHECKING

from disn_cli.cluster_table import failed_row
from disn_cli.cluster_worker import BatchWorker
from disn_cli.errors import DisnError, UsageError

if TYPE_CHECKING:
    from disn_cli.cluster_plan import BatchJob
    from disn_cli.cluster_progress import Progress
    from disn_cli.cluster_table import ResultsTable

#: Actor deaths (node lost, out of memory) after which the run stops instead of replacing them.
MAX_ACTOR_REPLACEMENTS = 20
WORKER_DIED = "worker process died while reconstructing (node lost or out of memory)"


def _machine_cpus() -> int:
    """CPUs this process may run on (the affinity mask where there is one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def start_ray(address: str | None, num_cpus: int | None):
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


def _actor_count(ray, actors_wanted: int | None, cpus_per_actor: float, jobs: int) -> int:
    """``--actors``, or as many actors as the cluster's CPUs allow; never more than ``jobs``."""
    total_cpus = float(ray.cluster_resources().get("CPU", 0.0))
    largest = max((n.get("Resources", {}).get("CPU", 0.0) for n in ray.nodes() if n.get("Alive")), default=0.0)
    if 0 < largest < cpus_per_actor:
        raise UsageError(f"--cpus-per-actor {cpus_per_actor}: no node of the cluster has that many CPUs ({largest:g})")
    n_actors = actors_wanted or max(1, int(total_cpus // cpus_per_actor))
    return max(1, min(n_actors, jobs))


class Scheduler:
    """The actors of one run and the jobs assigned to them.

    ``take(job, row)`` receives each final row (done, skipped, or failed for good), with
    ``attempts`` set."""

    def __init__(
        self,
        ray,
        todo: list[BatchJob],
        settings: dict,
        cpus_per_actor: float,
        in_flight: int,
        max_attempts: int,
        take,
    ):
        from collections import deque

        self.ray = ray
        self.todo = todo
        self.settings = settings  # BatchWorker's arguments
        self.cpus_per_actor = cpus_per_actor
        self.in_flight = in_flight
        self.max_attempts = max_attempts
        self.take = take
        self.remote_cls = ray.remote(BatchWorker)
        self.t0 = time.perf_counter()
        self.actors: dict = {}  # actor id -> [handle, ready, tasks in flight]
        self.ready_refs: dict = {}  # ready ref -> actor id
        self.queue = deque(range(len(todo)))
        self.errors: dict[int, list[str]] = {}
        self.tasks: dict = {}  # task ref -> (job index, actor id)
        self.replacements = 0
        self.first_ready: float | None = None

    def start_actor(self) -> None:
        handle = self.remote_cls.options(num_cpus=self.cpus_per_actor, max_restarts=0, max_concurrency=1).remote(
            **self.settings
        )
        aid = handle._actor_id.hex()
        self.actors[aid] = [handle, False, 0]
        self.ready_refs[handle.ready.remote()] = aid

    def busy(self) -> bool:
        """Whether jobs are still queued or running."""
        return bool(self.queue or self.tasks)

    def step(self) -> None:
        """Assign queued jobs to ready actors (``in_flight`` each at most), then wait up to a
        second for one actor to be ready or one job to end, and handle it."""
        for aid, state in list(self.actors.items()):
            handle, ready, busy = state
            while ready and self.queue and busy < self.in_flight:
                index = self.queue.popleft()
                job = self.todo[index].as_dict()
                # an actor that died may have written the mesh (atomically) before its row came
                # back: its retry rewrites that mesh instead of refusing it as an existing one
                job["rewrite"] = self.errors.get(index, [""])[-1].endswith(WORKER_DIED)
                self.tasks[handle.run.remote(job)] = (index, aid)
                busy += 1
            state[2] = busy
        waiting = list(self.tasks) + list(self.ready_refs)
        done, _ = self.ray.wait(waiting, num_returns=1, timeout=1.0)
        for ref in done:
            if ref in self.ready_refs:
                self._actor_ready(ref)
            else:
                self._job_ended(ref)

    def _replace(self, aid: str) -> None:
        handle = self.actors.pop(aid)[0]
        try:
            self.ray.kill(handle, no_restart=True)
        except Exception:  # noqa: BLE001 - already gone
            pass
        self.replacements += 1
        if self.replacements > MAX_ACTOR_REPLACEMENTS:
            raise DisnError(f"workers died {self.replacements} times; stopping (see the Ray logs of the cluster)")
        self.start_actor()

    def _actor_ready(self, ref) -> None:
        """An actor answered ``ready``: it takes jobs from now on (or it could not load the
        model: the run stops with that error; or it died starting: it is replaced)."""
        from ray.exceptions import RayError

        aid = self.ready_refs.pop(ref)
        try:
            info = self.ray.get(ref)
        except RayError:
            if aid in self.actors:
                self._replace(aid)
            return
        if info["error"] is not None:
            message, code = info["error"]
            err = DisnError(message)
            err.exit_code = code
            raise err
        if aid in self.actors:
            self.actors[aid][1] = True
            if self.first_ready is None:
                self.first_ready = time.perf_counter() - self.t0

    def _job_ended(self, ref) -> None:
        """A job returned its row, or its actor died running it (replaced; the job retried)."""
        from ray.exceptions import GetTimeoutError, RayActorError, RayError

        index, aid = self.tasks.pop(ref)
        if aid in self.actors:
            self.actors[aid][2] -= 1
        job = self.todo[index]
        try:
            row = self.ray.get(ref, timeout=60)
        except (RayActorError, GetTimeoutError):
            row = failed_row(job.name, job.output, f"{job.name}: {WORKER_DIED}", 1, None)
            if aid in self.actors:
                self._replace(aid)
        except RayError as exc:
            message = f"{job.name}: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
            row = failed_row(job.name, job.output, message, 1, None)
        if row["status"] == "failed":
            self._failed_attempt(index, row)
        else:
            self._finish(index, row)

    def _finish(self, index: int, row: dict) -> None:
        if row["status"] != "skipped":
            row["attempts"] = len(self.errors.get(index, [])) + (0 if row["status"] == "failed" else 1)
        self.take(self.todo[index], row)

    def _failed_attempt(self, index: int, row: dict) -> None:
        """Retry, unless the same error came twice (or the attempts are used up)."""
        seen = self.errors.setdefault(index, [])
        seen.append(row["error"])
        if len(seen) >= self.max_attempts or (len(seen) >= 2 and seen[-1] == seen[-2]):
            self._finish(index, row)
        else:
            self.queue.appendleft(index)

    def close(self) -> dict:
        """Stop the actors; returns the statistics of the run (actors, replacements, time to the
        first ready actor, peak memory per actor)."""
        from ray.exceptions import RayError

        stats = {
            "actors": len(self.actors),
            "replaced": self.replacements,
            "first_ready_s": self.first_ready,
            "peak_rss_mib": None,
        }
        try:
            peaks = self.ray.get([a[0].peak_rss_mib.remote() for a in self.actors.values() if a[1]], timeout=30)
            stats["peak_rss_mib"] = max(peaks) if peaks else None
        except RayError:
            pass
        for handle, _, _ in self.actors.values():
            try:
                self.ray.kill(handle, no_restart=True)
            except Exception:  # noqa: BLE001
                pass
        return stats


def run_on_ray(
    ray,
    todo: list[BatchJob],
    settings: dict,
    actors_wanted: int | None,
    cpus_per_actor: float,
    in_flight: int,
    max_attempts: int,
    take,
    progress: Progress,
    table: ResultsTable,
    order: list[str],
    signals,
) -> dict:
    """Reconstruct ``todo`` on actors; ``take(job, row)`` receives each final row.  Between two
    waits: ``signals.check()`` (raises after SIGINT / SIGTERM), the progress line and the table's
    checkpoint.  Returns statistics (actors, peak memory per actor, time to the first ready actor)."""
    n_actors = _actor_count(ray, actors_wanted, cpus_per_actor, len(todo))
    scheduler = Scheduler(ray, todo, settings, cpus_per_actor, in_flight, max_attempts, take)
    for _ in range(n_actors):
        scheduler.start_actor()
    while scheduler.busy():
        scheduler.step()
        signals.check()
        progress.update()
        table.checkpoint(order)
    return scheduler.close()
