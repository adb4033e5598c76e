"""A retried ``disn batch`` job after its actor died: the dead actor may have written the mesh
(temp + rename) before its row came back, so the retry rewrites it instead of refusing it as an
existing output.  The worker and the scheduler run here without Ray (a stand-in for ``ray`` that
runs each task in the process), with the shipped model and a real image."""

from __future__ import annotations

import shutil
from collections import deque

from disn_cli.cluster_plan import BatchJob
from disn_cli.cluster_scheduler import WORKER_DIED, Scheduler
from disn_cli.cluster_worker import BatchWorker
from tests.conftest import REPO

WORKER = dict(model_dir=None, threads=1, precision="fp32", spin=False, fmt="obj", force=False, skip_existing=False)


def _job(tmp_path) -> BatchJob:
    image = tmp_path / "chair.png"
    shutil.copy(REPO / "examples" / "chair.png", image)
    target = tmp_path / "out" / "chair.obj"
    return BatchJob("chair.png", str(image), str(target), str(target), True, True, "chair")


def test_a_retry_after_a_worker_died_rewrites_its_mesh(tmp_path):
    worker = BatchWorker(options={"resolution": 32}, **WORKER)
    job = _job(tmp_path)
    first = worker.run(job.as_dict())
    assert first["status"] == "done"
    written = (tmp_path / "out" / "chair.obj").read_bytes()
    refused = worker.run(job.as_dict())  # an ordinary job never overwrites
    assert refused["status"] == "failed" and "already exists" in refused["error"]
    retried = worker.run({**job.as_dict(), "rewrite": True})
    assert retried["status"] == "done"
    assert (tmp_path / "out" / "chair.obj").read_bytes() == written


def test_skip_existing_redoes_an_empty_file_and_skips_a_mesh(tmp_path):
    worker = BatchWorker(options={"resolution": 32}, **{**WORKER, "skip_existing": True})
    job = _job(tmp_path)
    target = tmp_path / "out" / "chair.obj"
    target.parent.mkdir()
    target.write_bytes(b"")  # what a full disk or another tool may leave
    redone = worker.run(job.as_dict())
    assert redone["status"] == "done" and target.stat().st_size > 0
    assert worker.run(job.as_dict())["status"] == "skipped"


class _Task:
    def __init__(self, call):
        self.call = call


class _Method:
    def __init__(self, fn):
        self.fn = fn

    def remote(self, *args, **kwargs):
        return _Task(lambda: self.fn(*args, **kwargs))


class _Handle:
    def __init__(self, log):
        self.run = _Method(lambda job: log.append(job) or {"status": "done", "input": job["name"]})
        self.ready = _Method(lambda: {"error": None})


def test_the_scheduler_marks_only_the_retry_of_a_dead_actor(tmp_path):
    """After a WORKER_DIED failure the job goes out again with rewrite set; after any other
    failure (e.g. a mesh that exists) it goes out without."""
    log: list[dict] = []
    scheduler = Scheduler.__new__(Scheduler)
    scheduler.actors = {"a": [_Handle(log), True, 0]}
    scheduler.todo = [_job(tmp_path), _job(tmp_path)]
    scheduler.errors = {0: [f"chair.png: {WORKER_DIED}"], 1: ["out/chair.obj: already exists"]}
    scheduler.in_flight = 2
    scheduler.tasks = {}
    scheduler.queue = deque([0, 1])
    scheduler.ray = type("Ray", (), {"wait": staticmethod(lambda refs, num_returns, timeout: ([], refs))})
    scheduler.ready_refs = {}
    scheduler.step()
    for task in list(scheduler.tasks):
        task.call()
    assert [job["rewrite"] for job in log] == [True, False]
