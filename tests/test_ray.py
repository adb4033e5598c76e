"""``disn batch`` on a real Ray cluster: a head node (2 CPUs) and a second worker node (1 CPU),
both on this machine with node address 127.0.0.1 (Ray's servers still listen on all
interfaces: Ray 2.61 has no option against it), started with ``ray start`` on free ports in a
private temporary folder and stopped by their process ids (``ray stop`` would stop every Ray of
the machine).  The CLI runs as a subprocess, as a user runs it.  Skipped when Ray (the ``ray``
extra) is not installed."""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

pytest.importorskip("ray")

from tests.conftest import REPO, disn_env, run_disn_cmd  # noqa: E402

RESOLUTION = "64"
BROKEN = ("broken_truncated.png", "broken_text.png", "broken_empty.png")
GOOD_COUNT = 32
#: inputs compared byte for byte with ``disn reconstruct``: a PNG, a JPEG, one in a subfolder
COMPARED = ("img_00.png", "img_03.jpg", "sub/img_26.png")


def _free_ports(n: int) -> list[int]:
    socks = []
    try:
        for _ in range(n):
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.bind(("127.0.0.1", 0))
            socks.append(s)
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def _ray_bin() -> str:
    here = Path(sys.executable).with_name("ray")
    return str(here) if here.is_file() else (shutil.which("ray") or "ray")


def _processes_of(temp_dir: str) -> list[int]:
    """Pids of the processes of the cluster in ``temp_dir``: those naming it on their command
    line (gcs, raylets, monitors) and all their descendants (agents, workers)."""
    parents, cmdlines = {}, {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as fh:
                cmdlines[int(entry)] = fh.read().replace(b"\0", b" ").decode(errors="replace")
            with open(f"/proc/{entry}/stat") as fh:
                parents[int(entry)] = int(fh.read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
    chosen = {pid for pid, cmd in cmdlines.items() if temp_dir in cmd and pid != os.getpid()}
    grew = True
    while grew:
        grew = False
        for pid, ppid in parents.items():
            if ppid in chosen and pid not in chosen:
                chosen.add(pid)
                grew = True
    return sorted(chosen)


def _stop_cluster(temp_dir: str) -> None:
    """Stop only this cluster's processes (``ray stop`` would stop every Ray on the machine)."""
    for sig, wait in ((signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        pids = _processes_of(temp_dir)
        for pid in pids:
            try:
                os.kill(pid, sig)
            except OSError:
                pass
        deadline = time.monotonic() + wait
        while pids and time.monotonic() < deadline:
            time.sleep(0.2)
            pids = [p for p in pids if os.path.exists(f"/proc/{p}") and not _zombie(p)]
        if not pids:
            return


def _zombie(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


#: the model every row names: the shipped one's manifest
SHIPPED_MODEL_VERSION = json.loads((REPO / "disn_cli" / "weights" / "manifest.json").read_text())["model_version"]

#: address -> the cluster's temporary folder (to find its processes)
_TEMP_DIRS: dict[str, str] = {}


@pytest.fixture(scope="module")
def ray_cluster():
    """Address of a two-node local Ray cluster (head: 2 CPUs, worker node: 1 CPU), with token
    authentication as Ray starts clusters: one token, made here, shared by the nodes and, through
    RAY_AUTH_TOKEN_PATH, by every driver the tests start."""
    temp_dir = tempfile.mkdtemp(prefix="disn-ray-", dir="/tmp")  # short: Ray's socket paths
    monkey = pytest.MonkeyPatch()
    token = Path(temp_dir) / "auth_token"
    token.write_text(secrets.token_hex(32))
    monkey.setenv("RAY_AUTH_TOKEN_PATH", str(token))
    env = disn_env()
    env["RAY_USAGE_STATS_ENABLED"] = "0"
    port, dash, *agents = _free_ports(10)
    ray = _ray_bin()
    common = ["--node-ip-address", "127.0.0.1", "--disable-usage-stats", "--temp-dir", temp_dir]
    head = [
        ray, "start", "--head", "--port", str(port), "--num-cpus", "2", "--include-dashboard", "false",
        "--dashboard-port", str(dash), *common,
        "--dashboard-agent-listen-port", str(agents[0]), "--dashboard-agent-grpc-port", str(agents[1]),
        "--metrics-export-port", str(agents[2]), "--runtime-env-agent-port", str(agents[3]),
    ]  # fmt: skip
    worker = [
        ray, "start", "--address", f"127.0.0.1:{port}", "--num-cpus", "1", *common,
        "--dashboard-agent-listen-port", str(agents[4]), "--dashboard-agent-grpc-port", str(agents[5]),
        "--metrics-export-port", str(agents[6]), "--runtime-env-agent-port", str(agents[7]),
    ]  # fmt: skip
    try:
        for cmd in (head, worker):
            proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=180, cwd=temp_dir)
            assert proc.returncode == 0, f"{' '.join(cmd[:3])} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
        _TEMP_DIRS[f"127.0.0.1:{port}"] = temp_dir
        yield f"127.0.0.1:{port}"
    finally:
        _stop_cluster(temp_dir)
        monkey.undo()
        shutil.rmtree(temp_dir, ignore_errors=True)


@pytest.fixture(scope="module")
def photo_folder(tmp_path_factory) -> Path:
    """32 small images made from the bundled examples (resized, turned, shifted; PNG and JPEG,
    8 in a subfolder) and three broken files: a truncated PNG, a text file and an empty file,
    both named .png."""
    from PIL import Image

    root = tmp_path_factory.mktemp("photos")
    (root / "sub").mkdir()
    examples = sorted(REPO.glob("examples/*.png")) + sorted(REPO.glob("examples/*.jpg"))
    for i in range(GOOD_COUNT):
        src = Image.open(examples[i % len(examples)]).convert("RGBA")
        size = 96 + 8 * (i % 5)
        im = src.resize((size, size), Image.LANCZOS).rotate(3 * (i % 7) - 9, translate=(i % 3 - 1, i % 4 - 2))
        folder = root / "sub" if i >= 24 else root
        if i % 4 == 3:  # JPEG: on white
            flat = Image.new("RGB", im.size, (255, 255, 255))
            flat.paste(im, mask=im.getchannel("A"))
            flat.save(folder / f"img_{i:02d}.jpg", quality=92)
        else:
            im.save(folder / f"img_{i:02d}.png")
    data = (root / "img_00.png").read_bytes()
    (root / BROKEN[0]).write_bytes(data[: len(data) // 2])
    (root / BROKEN[1]).write_text("a text file, not a picture\n")
    (root / BROKEN[2]).write_bytes(b"")
    return root


def _inputs(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())


def _batch(*args, timeout: float = 600):
    return subprocess.run(
        [sys.executable, "-m", "disn_cli", "batch", *map(str, args)],
        capture_output=True,
        text=True,
        env=disn_env(),
        timeout=timeout,
        stdin=subprocess.DEVNULL,
    )


def _table(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]


@pytest.fixture(scope="module")
def full_run(ray_cluster, photo_folder, tmp_path_factory):
    """One batch run of the whole folder on the cluster: (output folder, completed process)."""
    out = tmp_path_factory.mktemp("batch") / "meshes"
    proc = _batch(photo_folder, "-o", out, "--resolution", RESOLUTION, "--ray-address", ray_cluster, "--json")
    return out, proc


def test_batch_on_two_node_cluster(full_run, photo_folder, tmp_path):
    out, proc = full_run
    assert proc.returncode == 1, proc.stderr  # some inputs failed: exit 1, as a folder run
    names = _inputs(photo_folder)
    assert len(names) == GOOD_COUNT + len(BROKEN) >= 30

    # one row per input, in the table, in the Parquet table and on stdout
    rows = _table(out)
    assert sorted(r["input"] for r in rows) == sorted(str(photo_folder / n) for n in names)
    stdout_rows = [json.loads(line) for line in proc.stdout.splitlines()]
    assert sorted(r["input"] for r in stdout_rows) == sorted(r["input"] for r in rows)
    import pyarrow.parquet as pq

    parquet = pq.read_table(out / "results.parquet").to_pylist()
    assert [(r["input"], r["status"]) for r in parquet] == [(r["input"], r["status"]) for r in rows]

    by_name = {Path(r["input"]).name: r for r in rows}
    for name in BROKEN:
        row = by_name[name]
        assert row["status"] == "failed" and row["exit_code"] == 3, row
        assert row["attempts"] == 2  # retried once; the same error twice is a failure
        assert not (out / name).with_suffix(".obj").exists()
    done = [r for r in rows if r["status"] == "done"]
    assert len(done) == GOOD_COUNT
    for r in done:
        assert Path(r["output"]).is_file() and Path(r["output"]).stat().st_size == r["bytes"] > 0
        assert r["vertices"] > 0 and r["faces"] > 0 and r["model_version"] == SHIPPED_MODEL_VERSION
        assert set(r["camera"]) >= {"K", "RT", "azimuth_deg", "elevation_deg"}
        assert {"load", "encoder", "octree", "write"} <= set(r["stage_seconds"])
        assert isinstance(r["warnings"], list)
    assert (out / "sub" / "img_26.obj").is_file()  # the folder tree is mirrored

    # one error line per failed input, and the summary: 3 workers over the two nodes
    errors = [line for line in proc.stderr.splitlines() if line.startswith("disn: error:")]
    assert len(errors) == len(BROKEN)
    for name in BROKEN:
        assert sum(name in line for line in errors) == 1
    assert f"{GOOD_COUNT} done, 0 skipped, {len(BROKEN)} failed" in proc.stderr
    assert "3 workers" in proc.stderr

    # the same bytes as the plain CLI's on the same inputs and options
    for rel in COMPARED:
        mine = tmp_path / (Path(rel).stem + ".obj")
        plain = run_disn_cmd("reconstruct", photo_folder / rel, "-o", mine, "--resolution", RESOLUTION)
        assert plain.returncode == 0, plain.stderr
        assert mine.read_bytes() == (out / rel).with_suffix(".obj").read_bytes(), rel


def _meshes(out: Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in out.rglob("*.obj")}


def test_batch_resumes_after_the_driver_is_killed(full_run, ray_cluster, photo_folder, tmp_path):
    reference = _meshes(full_run[0])
    out = tmp_path / "meshes"
    args = [photo_folder, "-o", out, "--resolution", RESOLUTION, "--ray-address", ray_cluster]
    driver = subprocess.Popen(
        [sys.executable, "-m", "disn_cli", "batch", *map(str, args)],
        env=disn_env(),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 300
        while len(list(out.rglob("*.obj"))) < 6:
            assert driver.poll() is None, "the run ended before it could be killed"
            assert time.monotonic() < deadline, "no outputs after 300 s"
            time.sleep(0.1)
    finally:
        driver.send_signal(signal.SIGKILL)
        driver.wait()
    # Ray stops the job's workers once its driver is gone; wait until no mesh appears any more
    before, stable_since = None, time.monotonic()
    while time.monotonic() - stable_since < 3.0:
        now = set(_meshes(out))
        if now != before:
            before, stable_since = now, time.monotonic()
        time.sleep(0.2)
    assert 6 <= len(before) < GOOD_COUNT, "kill it midway"
    assert all(reference[k] == v for k, v in _meshes(out).items())  # complete meshes only

    proc = _batch(*args, "--skip-existing", "--json")
    assert proc.returncode == 1, proc.stderr
    printed = [json.loads(line) for line in proc.stdout.splitlines()]
    assert len(printed) == len({r["input"] for r in printed}) == GOOD_COUNT + len(BROKEN)
    skipped = {r["output"] for r in printed if r["status"] == "skipped"}
    redone = {r["output"] for r in printed if r["status"] == "done"}
    assert {str(Path(o).relative_to(out)) for o in skipped} == before  # nothing redone
    assert len(redone) == GOOD_COUNT - len(before)

    # nothing lost, nothing duplicated: every mesh, the full run's bytes; one row per input
    assert _meshes(out) == reference
    rows = _table(out)
    assert len(rows) == len({r["input"] for r in rows}) == GOOD_COUNT + len(BROKEN)
    statuses = {Path(r["input"]).name: r["status"] for r in rows}
    assert all(statuses[name] == "failed" for name in BROKEN)
    assert all(s in ("done", "skipped") for n, s in statuses.items() if n not in BROKEN)
    assert sum(s == "done" for s in statuses.values()) >= len(redone)  # rows of the killed run kept
    assert not [p for p in out.rglob(".*.tmp")]  # no temporary file left behind


def test_batch_list_files_and_uris(full_run, ray_cluster, photo_folder, tmp_path):
    """List files (text with a relative entry, a file:// URI and a local:// URI; CSV; Parquet)
    and a folder given as a URI, written to a local:// URI: fsspec's local file system, which
    takes the object-store code path (reads, one put per mesh, listing for --skip-existing)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    lists = tmp_path / "lists"
    lists.mkdir()
    file_uri = (photo_folder / "img_02.png").as_uri()
    local_uri = f"local://{photo_folder / 'img_05.png'}"
    (lists / "a.txt").write_text(f"# photos\n../{photo_folder.name}/img_01.png\n\n{file_uri}\n{local_uri}\n")
    (lists / "b.csv").write_text(f"id,path\n7,{photo_folder / 'img_04.png'}\n")
    pq.write_table(pa.table({"n": [1], "image": [str(photo_folder / "sub" / "img_26.png")]}), lists / "c.parquet")
    shutil.copytree(photo_folder, tmp_path / photo_folder.name)  # a.txt's relative entry
    remote_in = tmp_path / "remote_in"
    remote_in.mkdir()
    for name in ("img_06.png", "img_07.jpg"):
        shutil.copy(photo_folder / name, remote_in / name)
    out = tmp_path / "out"
    args = [
        lists / "a.txt", lists / "b.csv", lists / "c.parquet", f"local://{remote_in}", "-o", f"local://{out}",
        "--resolution", RESOLUTION, "--ray-address", ray_cluster,
    ]  # fmt: skip
    proc = _batch(*args)
    assert proc.returncode == 0, proc.stderr
    reference = full_run[0]
    expected = ["img_01", "img_02", "img_05", "img_04", "sub/img_26", "img_06", "img_07"]
    for rel in expected:
        assert (out / f"{Path(rel).name}.obj").read_bytes() == (reference / f"{rel}.obj").read_bytes(), rel
    rows = _table(out)
    assert [Path(r["output"]).name for r in rows] == [f"{Path(rel).name}.obj" for rel in expected]
    assert [r["status"] for r in rows] == ["done"] * len(expected)
    assert rows[2]["input"] == local_uri and rows[5]["input"] == f"local://{remote_in / 'img_06.png'}"

    again = _batch(*args, "--skip-existing", "--json")  # found by listing the output URI
    assert again.returncode == 0, again.stderr
    assert [json.loads(line)["status"] for line in again.stdout.splitlines()] == ["skipped"] * len(expected)
    assert _table(out) == rows


def _busy_worker_pids(temp_dir: str) -> list[int]:
    """Pids of the cluster's reconstruction actors running an image (Ray titles the process
    ray::BatchWorker.run while it runs that method)."""
    found = []
    for pid in _processes_of(temp_dir):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as fh:
                if fh.read().startswith(b"ray::BatchWorker.run"):
                    found.append(pid)
        except OSError:
            pass
    return found


def test_batch_replaces_a_worker_that_dies(full_run, ray_cluster, photo_folder, tmp_path):
    """A worker killed mid-run (as by the out-of-memory killer): its images are retried on a
    new actor and the run completes with every mesh, the same bytes, and no error."""
    out = tmp_path / "meshes"
    args = [photo_folder / "sub", "-o", out, "--resolution", RESOLUTION, "--ray-address", ray_cluster]
    driver = subprocess.Popen(
        [sys.executable, "-m", "disn_cli", "batch", *map(str, args)],
        env=disn_env(),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    temp_dir = _TEMP_DIRS[ray_cluster]
    killed = None
    try:
        deadline = time.monotonic() + 300
        while killed is None:
            assert driver.poll() is None, "the run ended before a worker could be killed"
            assert time.monotonic() < deadline, "no worker ran"
            if list(out.rglob("*.obj")):
                pids = _busy_worker_pids(temp_dir)
                if pids:
                    killed = pids[0]
                    os.kill(killed, signal.SIGKILL)
            time.sleep(0.1)
        _, stderr = driver.communicate(timeout=600)
    finally:
        if driver.poll() is None:
            driver.kill()
            driver.wait()
    assert driver.returncode == 0, stderr
    assert "disn: error:" not in stderr
    rows = _table(out)
    assert [r["status"] for r in rows] == ["done"] * 8
    assert max(r["attempts"] for r in rows) == 2  # the image it was running, retried
    assert "1 worker replaced" in stderr
    reference = full_run[0] / "sub"
    assert _meshes(out) == {k: (reference / k).read_bytes() for k in _meshes(out)}
    assert len(_meshes(out)) == 8


def test_skip_existing_redoes_an_empty_earlier_mesh(ray_cluster, photo_folder, tmp_path):
    """As with reconstruct --skip-existing: an empty file where a mesh goes is not done."""
    listed = tmp_path / "two.txt"
    listed.write_text(f"{photo_folder / 'img_01.png'}\n{photo_folder / 'img_02.png'}\n")
    out = tmp_path / "m"
    out.mkdir()
    (out / "img_01.obj").write_bytes(b"")
    args = [listed, "-o", out, "--resolution", RESOLUTION, "--ray-address", ray_cluster, "--skip-existing", "--json"]
    proc = _batch(*args)
    assert proc.returncode == 0, proc.stderr
    statuses = {Path(r["output"]).name: r["status"] for r in map(json.loads, proc.stdout.splitlines())}
    assert statuses == {"img_01.obj": "done", "img_02.obj": "done"}
    assert (out / "img_01.obj").stat().st_size > 0
    again = _batch(*args)
    assert again.returncode == 0, again.stderr
    assert {r["status"] for r in map(json.loads, again.stdout.splitlines())} == {"skipped"}


def test_batch_usage_errors_start_no_cluster(tmp_path, photo_folder):
    proc = _batch(photo_folder, "-o", tmp_path / "o", "--resolution", "4")
    assert proc.returncode == 2 and "--resolution 4" in proc.stderr
    proc = _batch(photo_folder, "-o", tmp_path / "o", "--force", "--skip-existing")
    assert proc.returncode == 2 and "contradict" in proc.stderr
    proc = _batch(photo_folder, "-o", "-")
    assert proc.returncode == 2 and "never to stdout" in proc.stderr
    assert not (tmp_path / "o").exists() and not Path("-").exists()
    proc = _batch(tmp_path / "missing.txt", "-o", tmp_path / "o")
    assert proc.returncode == 3 and "list file not found" in proc.stderr
    (tmp_path / "file").write_text("x")
    proc = _batch(photo_folder, "-o", tmp_path / "file")
    assert proc.returncode == 4 and "not a folder" in proc.stderr


def test_plan_and_table_rules(tmp_path, photo_folder):
    from disn_cli.cluster_plan import plan_jobs
    from disn_cli.cluster_table import read_rows

    (tmp_path / "l.txt").write_text(f"{photo_folder / 'img_01.png'}\n{photo_folder / 'sub' / 'img_25.png'}\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "img_01.png").write_bytes((photo_folder / "img_01.png").read_bytes())
    jobs = plan_jobs([str(tmp_path / "l.txt"), str(tmp_path / "sub")], str(tmp_path / "o"), "ply")
    assert [Path(j.output).name for j in jobs] == ["img_01.ply", "img_25.ply", "img_01_1.ply"]
    text = '{"input": "a", "status": "failed"}\n{"input": "a", "status": "done"}\n{"input": "b", "sta'
    assert read_rows(text) == {"a": {"input": "a", "status": "done"}}
