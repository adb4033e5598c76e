"""Hostile and first-time use of ``disn reconstruct`` and friends (docs/RELIABILITY.md, section
"Outputs, resources and checks before the work"): side files that must not clobber, workers that
must die with their parent, bounds taken from the machine, empty and file-like names, degenerate
cameras, documented exit codes instead of internal errors, temporary names, stale temporaries,
checks made before any reconstruction, one-line messages, implausible masks and meshes that stay
watertight in any loader.

Every case runs the CLI as a user does (a subprocess, ``python -m disn_cli``) on real files and
the analytic ONNX models of export/analytic.py.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image, ImageDraw

from tests.conftest import REPO, all_files, disn_env, temp_files
from tests.test_reliability import (
    RES,
    TIMEOUT,
    _copy_model,
    _manifest,
    _refresh_checksum,
    assert_one_error,
    assert_valid_mesh,
    disn,
    error_lines,
    object_image,
    png_file,
    text,
)

SHARED = REPO.parent / "shared" / "data"


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _img(folder: Path, name: str = "chair.png", size=(160, 128)) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / name
    object_image(size).save(p)
    return p


def _folder(folder: Path, n: int) -> Path:
    for i in range(n):
        _img(folder, f"im{i}.png")
    return folder


def _run(models, *args, **kw):
    return disn(*args, "--model", models["sphere"], "--resolution", kw.pop("res", RES), **kw)


def _children(pid: int) -> set[int]:
    kids = set()
    try:
        for task in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{task}/children") as f:
                kids |= {int(x) for x in f.read().split()}
    except OSError:
        pass
    return kids


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[-1][0] != "Z"
    except OSError:
        return False


# ------------------------------------------------------------------ 1. side files and the input


def test_side_files_never_clobber_and_never_replace_the_input(models, tmp_path):
    r = tmp_path / "r"
    photo = _img(r)
    before = photo.read_bytes()
    assert_one_error(_run(models, "reconstruct", photo, "-o", r / "c.obj", "--save-input", photo), 2, "chair.png")
    assert_one_error(_run(models, "reconstruct", photo, "-o", r / "c.obj", "--preview", photo, "--force"), 2)
    # two side files on one path: a usage error, nothing written
    twice = r / "both.png"
    msg = assert_one_error(
        _run(models, "reconstruct", photo, "-o", r / "c.obj", "--preview", twice, "--save-input", twice), 2
    )
    assert "give each output its own name" in msg
    assert photo.read_bytes() == before and all_files(r) == ["chair.png"]
    # an existing preview / saved input is kept without --force, and nothing else is written
    (r / "look.png").write_bytes(b"mine")
    msg = assert_one_error(_run(models, "reconstruct", photo, "-o", r / "c.obj", "--preview", r / "look.png"), 4)
    assert "already exists" in msg and (r / "look.png").read_bytes() == b"mine"
    assert all_files(r) == ["chair.png", "look.png"]
    # in a folder run: the input folder's own files are never outputs
    src = _folder(tmp_path / "src", 2)
    (src / "im0_input.png").write_bytes((src / "im0.png").read_bytes())
    assert_one_error(_run(models, "reconstruct", src, "-o", tmp_path / "out", "--save-input", src, "-q"), 2)
    # with --force both are replaced, atomically, by PNGs
    proc = _run(models, "reconstruct", photo, "-o", r / "c.obj", "--preview", r / "look.png", "--force")
    assert proc.returncode == 0, text(proc.stderr)
    with Image.open(r / "look.png") as im:
        assert im.format == "PNG"
    assert temp_files(r) == []


# ------------------------------------------------------------------ 2, 3. worker processes


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs /proc")
@pytest.mark.skipif(_cores() < 2, reason="--jobs is bounded by the cores: one core runs no pool")
def test_workers_die_with_a_killed_parent(models, tmp_path):
    src = _folder(tmp_path / "src", 8)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "disn_cli", "reconstruct", str(src), "-o", str(out), "--jobs", "2"]
    cmd += ["--model", str(models["torus"]), "--resolution", "160", "--dense", "-q"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=disn_env())
    try:
        deadline = time.monotonic() + TIMEOUT
        workers: set[int] = set()
        while len(workers) < 2 and time.monotonic() < deadline and proc.poll() is None:
            workers = _children(proc.pid)
            time.sleep(0.05)
        assert len(workers) >= 2, "the pool never started"
        time.sleep(1.0)  # let them load the model and start a job
        proc.kill()
        proc.wait(timeout=10)
        # the workers follow (PR_SET_PDEATHSIG / parent watch), and the pipes they held close
        out_data, err_data = proc.communicate(timeout=30)
        deadline = time.monotonic() + 20
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(_alive(w) for w in workers), "workers outlived their parent"
    finally:
        for w in _children(proc.pid):
            os.kill(w, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
    # a worker stopped mid-job removed its temporary file
    assert temp_files(out) == [] if out.exists() else True


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs /proc")
def test_jobs_are_bounded_by_the_inputs_and_the_cores(models, tmp_path):
    src = _folder(tmp_path / "src", 3)
    cmd = [sys.executable, "-m", "disn_cli", "reconstruct", str(src), "-o", str(tmp_path / "out"), "--jobs", "64"]
    cmd += ["--model", str(models["sphere"]), "--resolution", str(RES), "-q"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=disn_env())
    most = 0
    deadline = time.monotonic() + TIMEOUT
    while proc.poll() is None and time.monotonic() < deadline:
        most = max(most, len(_children(proc.pid)))
        time.sleep(0.02)
    if proc.poll() is None:
        proc.kill()
    _out, err = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 0, text(err)
    assert 0 < most <= min(3, _cores()), most
    assert sorted(all_files(tmp_path / "out")) == ["im0.obj", "im1.obj", "im2.obj"]
    help_text = text(disn("reconstruct", "--help").stdout)
    assert "one per core" in " ".join(help_text.split())


def test_clamped_jobs_are_said_once(models, tmp_path):
    """--jobs above the inputs or the cores: one note on stderr says to what and why (none with
    --quiet, none when --jobs fits)."""
    src = _folder(tmp_path / "src", 2)
    proc = _run(models, "reconstruct", src, "-o", tmp_path / "out", "--jobs", "64")
    err = text(proc.stderr)
    assert proc.returncode == 0, err
    notes = [ln for ln in err.splitlines() if "--jobs" in ln]
    workers = min(2, _cores())
    assert len(notes) == 1, err
    assert notes[0].startswith(f"disn: note: --jobs 64 clamped to {workers} worker process"), notes
    assert "2 inputs to reconstruct" in notes[0] and f"{_cores()} core" in notes[0], notes
    quiet = _run(models, "reconstruct", src, "-o", tmp_path / "out", "--jobs", "64", "--force", "-q")
    assert quiet.returncode == 0 and "--jobs" not in text(quiet.stderr), text(quiet.stderr)
    fits = _run(models, "reconstruct", src / "im0.png", "-o", tmp_path / "one.obj", "--jobs", "1")
    assert fits.returncode == 0 and "--jobs" not in text(fits.stderr), text(fits.stderr)
    single = _run(models, "reconstruct", src / "im0.png", "-o", tmp_path / "two.obj", "--jobs", "2")
    assert "--jobs 2 clamped to 1 worker process: " in text(single.stderr), text(single.stderr)


def test_a_failed_run_leaves_no_folder_it_created(models, tmp_path):
    """The checks before the work create the output folders; a run that writes nothing removes
    those it created and left empty, never a folder that was there before or has files."""
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not an image")
    assert_one_error(_run(models, "reconstruct", bad, "-o", tmp_path / "new" / "deeper" / "out.obj"), 3)
    assert not (tmp_path / "new").exists()
    proc = _run(models, "reconstruct", bad, "-o", tmp_path / "m" / "out.obj", "--preview", tmp_path / "p" / "p.png")
    assert_one_error(proc, 3)
    assert not (tmp_path / "m").exists() and not (tmp_path / "p").exists()
    kept = tmp_path / "kept"
    kept.mkdir()
    assert_one_error(_run(models, "reconstruct", bad, "-o", kept / "sub" / "out.obj"), 3)
    assert kept.is_dir() and list(kept.iterdir()) == []
    # a folder run whose every input fails: its new output folder goes too
    src = tmp_path / "src"
    src.mkdir()
    (src / "a.png").write_bytes(b"not an image")
    assert _run(models, "reconstruct", src, "-o", tmp_path / "outs", "-q").returncode == 1
    assert not (tmp_path / "outs").exists()
    # a run that writes keeps its folder
    good = _img(tmp_path / "good")
    assert _run(models, "reconstruct", good, "-o", tmp_path / "made" / "out.obj").returncode == 0
    assert_valid_mesh(tmp_path / "made" / "out.obj")


# ------------------------------------------------------------------ 4. stdin size


def test_stdin_is_read_with_the_file_limit(models, tmp_path):
    with open("/dev/zero", "rb") as zero:
        proc = subprocess.run(
            [sys.executable, "-m", "disn_cli", "reconstruct", "-", "-o", str(tmp_path / "a.obj")],
            stdin=zero,
            capture_output=True,
            env=disn_env(),
            timeout=TIMEOUT,
        )
    assert_one_error(proc, 3, "<stdin>")  # not an image: refused from its first bytes
    # an endless stream that starts like a PNG: refused once it passes the limit
    err_file = tmp_path.parent / f"{tmp_path.name}.err"
    with open(err_file, "wb") as err_out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "disn_cli", "reconstruct", "-", "-o", str(tmp_path / "a.obj")],
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            stderr=err_out,
            env=disn_env(),
        )
        block = b"\0" * (1 << 20)
        try:
            proc.stdin.write(b"\x89PNG\r\n\x1a\n" + block)
            deadline = time.monotonic() + TIMEOUT
            while proc.poll() is None and time.monotonic() < deadline:
                proc.stdin.write(block)
        except (BrokenPipeError, OSError):
            pass
        finally:
            try:
                proc.stdin.close()
            except OSError:
                pass
            try:
                proc.wait(timeout=TIMEOUT)
            finally:
                if proc.poll() is None:
                    proc.kill()
    err = err_file.read_bytes()
    assert proc.returncode == 3, text(err)
    assert "larger than the 512 MiB limit" in text(err) and len(text(err).strip().splitlines()) == 1
    assert all_files(tmp_path) == []


# ------------------------------------------------------------------ 5. threads


def test_threads_are_bounded_by_the_cores(models, tmp_path):
    photo = _img(tmp_path / "in")
    for value in (str(_cores() + 1), "200", "-1"):
        msg = assert_one_error(_run(models, "reconstruct", photo, "-o", tmp_path / "a.obj", "--threads", value), 2)
        assert "--threads" in msg and "cores" in msg
    assert_one_error(disn("camera", photo, "--model", models["sphere"], "--threads", "200"), 2)
    assert not (tmp_path / "a.obj").exists()
    assert "cores of this machine" in " ".join(text(disn("reconstruct", "--help").stdout).split())


# ------------------------------------------------------------------ 6, 7. empty and file-like names


def test_empty_paths_are_usage_errors(models, tmp_path):
    photo = _img(tmp_path / "in")
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    cases = [
        ("reconstruct", "", "-o", "result.obj"),
        ("reconstruct", photo, "-o", ""),
        ("reconstruct", photo, "-o", "a.obj", "--preview", ""),
        ("reconstruct", photo, "-o", "a.obj", "--save-input", ""),
        ("reconstruct", photo, "-o", "a.obj", "--mask", ""),
        ("reconstruct", photo, "-o", "a.obj", "--camera", ""),
        ("reconstruct", photo, "-o", "a.obj", "--model", ""),
        ("camera", ""),
    ]
    for args in cases:
        msg = assert_one_error(disn(*args, cwd=cwd), 2)
        assert "empty path" in msg, (args, msg)
    assert all_files(cwd) == [] and list(cwd.iterdir()) == []


def test_file_like_names_in_folder_runs_are_usage_errors(models, tmp_path):
    src = _folder(tmp_path / "photos", 2)
    msg = assert_one_error(_run(models, "reconstruct", src, "-o", tmp_path / "single.glb"), 2)
    assert "folder" in msg and "--format glb" in msg
    out = tmp_path / "out"
    assert "folder" in assert_one_error(
        _run(models, "reconstruct", src, "-o", out, "--preview", tmp_path / "look.png"), 2
    )
    (tmp_path / "taken.png").write_bytes(b"x")
    assert_one_error(_run(models, "reconstruct", src, "-o", out, "--preview", tmp_path / "taken.png"), 2)
    assert_one_error(_run(models, "reconstruct", src, "-o", out, "--save-input", tmp_path / "taken.png"), 2)
    if Path("/proc/self").is_dir():
        assert_one_error(_run(models, "reconstruct", src, "-o", out, "--preview", "/proc/nope"), 4)
    assert not (tmp_path / "single.glb").exists() and not (tmp_path / "look.png").exists()
    assert all_files(out) == [] if out.exists() else True


# ------------------------------------------------------------------ 8. cameras


def _camera_json(K, RT) -> str:
    return json.dumps({"K": K, "RT": RT})


GOOD_K = [[149.84375, 0, 68.5], [0, 149.84375, 68.5], [0, 0, 1]]
GOOD_RT = [[0.5, 0, 0, 0], [0, -0.5, 0, 0], [0, 0, -0.5, 1.4]]


@pytest.mark.parametrize(
    "kind,content,words",
    [
        ("zero RT", _camera_json(GOOD_K, [[0] * 4] * 3), "singular"),
        ("zero K", _camera_json([[0] * 3] * 3, GOOD_RT), "K is not an intrinsic matrix"),
        ("singular K", _camera_json([[1, 1, 0], [1, 1, 0], [0, 0, 1]], GOOD_RT), "K is not an intrinsic matrix"),
        (
            "huge K",
            _camera_json([[1e300, 0, 68.5], [0, 1e300, 68.5], [0, 0, 1]], GOOD_RT),
            "K is singular or ill-conditioned",
        ),
        (
            "negative focal",
            _camera_json([[-149.84375, 0, 68.5], [0, 149.84375, 68.5], [0, 0, 1]], GOOD_RT),
            "focal length",
        ),
        ("behind", _camera_json(GOOD_K, [[0.5, 0, 0, 0], [0, -0.5, 0, 0], [0, 0, -0.5, -1.4]]), "behind"),
        ("sheared", _camera_json(GOOD_K, [[0.5, 0.3, 0, 0], [0, -0.5, 0, 0], [0, 0, -0.5, 1.4]]), "rotation"),
        ("NaN", '{"K": [[NaN, 0, 68.5], [0, 1, 68.5], [0, 0, 1]], "RT": ' + json.dumps(GOOD_RT) + "}", "non-finite"),
        ("row behind infinity", "0 0 0 1e400", "non-finite"),
    ],
)
def test_degenerate_cameras_are_refused(models, tmp_path, kind, content, words):
    photo = _img(tmp_path / "in")
    cam = tmp_path / "cam.json"
    cam.write_text(content)
    msg = assert_one_error(_run(models, "reconstruct", photo, "-o", tmp_path / "a.obj", "--camera", cam, "--json"), 3)
    assert "cam.json" in msg and words in msg, msg
    assert not (tmp_path / "a.obj").exists()


def test_json_output_is_always_strict(models, tmp_path):
    photo = _img(tmp_path / "in")
    cam = tmp_path / "cam.json"
    cam.write_text(_camera_json(GOOD_K, GOOD_RT))
    proc = _run(models, "reconstruct", photo, "-o", tmp_path / "a.obj", "--camera", cam, "--json")
    assert proc.returncode == 0, text(proc.stderr)

    def refuse(token):
        raise AssertionError(f"non-strict JSON token {token}")

    for line in text(proc.stdout).splitlines():
        record = json.loads(line, parse_constant=refuse)
        assert record["status"] == "done" and record["camera"]["source"] == "file"
    # the writer of every record: a non-finite number, however deep, becomes null
    from disn_cli.batch import json_line

    odd = {"a": float("nan"), "b": [1.0, float("inf"), {"c": -float("inf")}], "d": (2.5, float("nan"))}
    assert json.loads(json_line(odd), parse_constant=refuse) == {
        "a": None,
        "b": [1.0, None, {"c": None}],
        "d": [2.5, None],
    }


# ------------------------------------------------------------------ 9. documented exit codes


def test_documented_codes_instead_of_internal_errors(models, tmp_path):
    photo = _img(tmp_path / "in")
    out = tmp_path / "a.obj"
    # stdin closed
    proc = subprocess.run(
        ["bash", "-c", f'"{sys.executable}" -m disn_cli reconstruct - -o {out} --format obj <&-'],
        capture_output=True,
        env=disn_env(),
        timeout=TIMEOUT,
    )
    assert "closed" in assert_one_error(proc, 3, "<stdin>")
    # an empty camera file, a 100k-deep JSON
    (tmp_path / "empty.json").write_bytes(b"")
    assert "empty" in assert_one_error(
        _run(models, "reconstruct", photo, "-o", out, "--camera", tmp_path / "empty.json"), 3
    )
    (tmp_path / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    assert_one_error(_run(models, "reconstruct", photo, "-o", out, "--camera", tmp_path / "deep.json"), 3, "deep.json")
    (tmp_path / "deepk.json").write_text('{"K": ' + "[" * 100_000 + "]" * 100_000 + "}")
    assert_one_error(_run(models, "reconstruct", photo, "-o", out, "--camera", tmp_path / "deepk.json"), 3)
    # a numpy setting numpy cannot parse
    proc = subprocess.run(
        [sys.executable, "-m", "disn_cli", "reconstruct", str(photo), "-o", str(out)],
        capture_output=True,
        env={**disn_env(), "NUMPY_MADVISE_HUGEPAGE": "abc"},
        timeout=TIMEOUT,
    )
    assert "NUMPY_MADVISE_HUGEPAGE" in assert_one_error(proc, 2)
    assert not out.exists()


def test_swapped_model_files_are_a_model_error(models, tmp_path):
    d = _copy_model(models["sphere"], tmp_path / "m")
    pose, image = (d / "pose.onnx").read_bytes(), (d / "sdf_image.onnx").read_bytes()
    (d / "pose.onnx").write_bytes(image)
    (d / "sdf_image.onnx").write_bytes(pose)
    _refresh_checksum(d, "pose.onnx")
    _refresh_checksum(d, "sdf_image.onnx")
    assert set(_manifest(d)["files"]) >= {"pose.onnx", "sdf_image.onnx"}
    photo = _img(tmp_path / "in")
    msg = assert_one_error(disn("reconstruct", photo, "-o", tmp_path / "a.obj", "--model", d), 5)
    assert "mixed up" in msg
    assert_one_error(disn("info", "--model", d), 5)


def test_evaluate_refuses_degenerate_meshes_and_point_counts(tmp_path):
    good = tmp_path / "good.obj"
    trimesh.creation.icosphere(subdivisions=2).export(good)
    nan = tmp_path / "nan.obj"
    nan.write_text("v nan 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n")
    flat = tmp_path / "flat.obj"
    flat.write_text("v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n")
    assert "non-finite" in assert_one_error(disn("evaluate", nan, good), 3, "nan.obj")
    assert "zero surface area" in assert_one_error(disn("evaluate", good, flat), 3, "flat.obj")
    for n in ("0", "-5"):
        assert "--points" in assert_one_error(disn("evaluate", good, good, "--points", n), 2)


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs /proc")
def test_sigint_during_start_up_is_130_without_a_traceback(models, tmp_path):
    photo = _img(tmp_path / "in")
    cmd = [sys.executable, "-m", "disn_cli", "reconstruct", str(photo), "-o", str(tmp_path / "a.obj")]
    # a dense 512^3 grid: seconds of work even on a fast machine, so that the run is still going
    # at the longest delay (a 256^3 run can finish before it on a fast machine)
    cmd += ["--model", str(models["torus"]), "--resolution", "512", "--dense", "--force", "-q"]
    # from the moment numpy (the first of disn's own imports) is mapped, through the imports of
    # onnxruntime, scipy and the model load
    for delay in (0.0, 0.01, 0.03, 0.06, 0.1, 0.15, 0.2, 0.3, 0.45, 0.6, 0.8, 1.0):
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=disn_env())
        deadline = time.monotonic() + TIMEOUT
        while proc.poll() is None and time.monotonic() < deadline:
            try:
                if "numpy" in Path(f"/proc/{proc.pid}/maps").read_text():
                    break
            except OSError:
                pass
            time.sleep(0.002)
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _out, err = proc.communicate(timeout=TIMEOUT)
        assert "Traceback" not in text(err), (delay, text(err))
        assert proc.returncode == 130, (delay, proc.returncode, text(err))
    assert temp_files(tmp_path) == []


def test_a_deeply_nested_folder_is_walked(models, tmp_path):
    src = tmp_path / "src"
    deep = str(src)
    os.mkdir(deep)
    for _ in range(1100):  # level by level: pathlib's recursive mkdir would run out of stack
        deep += "/d"
        os.mkdir(deep)
    object_image().save(deep + "/x.png")
    object_image().save(src / "top.png")
    try:
        proc = _run(models, "reconstruct", src, "-o", tmp_path / "out", "-q", timeout=TIMEOUT * 2)
    finally:  # rm, not shutil.rmtree, which recurses once per level (also pytest's clean-up)
        subprocess.run(["rm", "-rf", str(src / "d"), str(tmp_path / "out" / "d")], check=False)
    err = text(proc.stderr)
    assert "Traceback" not in err and "internal error" not in err, err[-500:]
    assert proc.returncode in (0, 1), err[-500:]
    assert (tmp_path / "out" / "top.obj").is_file()
    assert proc.returncode == 0 or "x.png" in err
    if proc.returncode == 1:  # a path over the system's limit: one documented line for that input
        assert len(error_lines(err)) == 1 and "too long" in err


# ------------------------------------------------------------------ 10, 11, 12. temporaries


def test_temporary_names_fit_when_the_final_name_fits(models, tmp_path):
    name = "n" * 240
    photo = _img(tmp_path / "in", f"{name}.png")
    proc = _run(
        models,
        "reconstruct",
        photo,
        "-o",
        tmp_path / "out" / f"{name}.obj",
        "--preview",
        tmp_path / "out" / f"{name}.pre.png",
    )
    assert proc.returncode == 0, text(proc.stderr)
    assert sorted(all_files(tmp_path / "out")) == [f"{name}.obj", f"{name}.pre.png"]
    # a folder run: the output name is the input's stem plus the extension
    proc = _run(models, "reconstruct", tmp_path / "in", "-o", tmp_path / "folder", "-f", "ply", "-q")
    assert proc.returncode == 0, text(proc.stderr)
    assert all_files(tmp_path / "folder") == [f"{name}.ply"]


def _file_size_limit(limit: int):
    import resource

    def preexec():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return preexec


def test_a_failed_mesh_leaves_no_side_files(models, tmp_path):
    photo = _img(tmp_path / "in")
    out = tmp_path / "out"
    out.mkdir()
    cmd = [sys.executable, "-m", "disn_cli", "reconstruct", str(photo), "-o", str(out / "c.obj")]
    cmd += ["--model", str(models["sphere"]), "--resolution", str(RES)]
    cmd += ["--preview", str(out / "p.png"), "--save-input", str(out / "i.png")]
    # the pictures (< 100 KB) fit under the limit, the OBJ (~300 KB) does not
    proc = subprocess.run(
        cmd, capture_output=True, env=disn_env(), timeout=TIMEOUT, preexec_fn=_file_size_limit(120_000)
    )
    assert "file too large" in assert_one_error(proc, 4, "c.obj")
    assert all_files(out) == []


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_stale_temporaries_are_removed_and_empty_outputs_redone(models, tmp_path):
    src = _folder(tmp_path / "src", 2)
    out = tmp_path / "out"
    out.mkdir()
    stale = out / f".im0.obj.{_dead_pid()}-0123abcd.tmp"
    stale.write_bytes(b"x" * 1000)
    foreign = out / ".im0.obj.notours.tmp"
    foreign.write_bytes(b"keep")
    (out / "im1.obj").write_bytes(b"")  # a 0-byte mesh: not done
    proc = _run(models, "reconstruct", src, "-o", out, "--skip-existing")
    err = text(proc.stderr)
    assert proc.returncode == 0, err
    assert not stale.exists() and foreign.read_bytes() == b"keep"
    assert f"removed {stale}" in err
    assert (out / "im1.obj").stat().st_size > 0
    assert_valid_mesh(out / "im1.obj")
    msg = assert_one_error(_run(models, "reconstruct", src, "-o", out, "--skip-existing", "--force"), 2)
    assert "--force" in msg and "--skip-existing" in msg


def test_stale_temporaries_of_the_older_naming_are_removed(models, tmp_path):
    """Writers before 0.8 named temporaries ``.<name>.<8 hex>.tmp`` (no pid): one beside a
    planned output, unmodified for OLD_TEMP_MIN_AGE_S, is stale; a fresh one (its writer may
    still run), one of another name, and anything not exactly that pattern stay."""
    from disn_cli.output import OLD_TEMP_MIN_AGE_S

    src = _folder(tmp_path / "src", 1)
    out = tmp_path / "out"
    out.mkdir()
    old = time.time() - OLD_TEMP_MIN_AGE_S - 60
    stale = out / ".im0.obj.0123abcd.tmp"
    kept = [
        out / ".im0.obj.89abcdef.tmp",  # fresh
        out / ".other.obj.0123abcd.tmp",  # not a planned output
        out / ".im0.obj.0123ABCD.tmp",  # upper-case hex: not the project's
        out / ".im0.obj.0123abc.tmp",  # 7 hex digits
        out / ".im0.obj.0123abcd.tmp.bak",
        out / "im0.obj.0123abcd.tmp",  # not hidden
    ]
    for p in (stale, *kept):
        p.write_bytes(b"x")
        if p != kept[0]:
            os.utime(p, (old, old))
    proc = _run(models, "reconstruct", src, "-o", out)
    err = text(proc.stderr)
    assert proc.returncode == 0, err
    assert not stale.exists() and f"removed {stale}" in err
    assert all(p.read_bytes() == b"x" for p in kept), [p.name for p in kept if not p.exists()]
    assert_valid_mesh(out / "im0.obj")


# ------------------------------------------------------------------ 13. checks before the work


def test_everything_checkable_is_checked_before_the_first_reconstruction(models, tmp_path):
    src = _folder(tmp_path / "src", 3)
    photo = src / "im0.png"
    for value in ("inf", "1e20", "nan"):
        assert "--scale" in assert_one_error(
            _run(models, "reconstruct", src, "-o", tmp_path / "o", "--scale", value), 2
        )
    msg = assert_one_error(_run(models, "reconstruct", photo, "-o", tmp_path / "a.obj", res=127), 2)
    assert "128" in msg and "--dense" in msg
    assert _run(models, "reconstruct", photo, "-o", tmp_path / "a.obj", "--dense", res=31).returncode == 0
    if Path("/proc/self").is_dir():  # a destination no one can write: one line, before any image
        proc = _run(models, "reconstruct", src, "-o", "/proc/disn-nope/")
        assert len(error_lines(text(proc.stderr))) == 1 and proc.returncode == 4, text(proc.stderr)
        proc = _run(models, "reconstruct", src, "-o", f"/proc/self/x{os.getpid()}/", "-q")
        assert len(error_lines(text(proc.stderr))) == 1 and proc.returncode == 4, text(proc.stderr)
    # --faces without its optional package (hidden from this process): refused before the work
    code = "import sys; sys.modules['fast_simplification'] = None; "
    code += "from disn_cli.__main__ import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.run(
        [sys.executable, "-c", code, "reconstruct", str(src), "-o", str(tmp_path / "f"), "--faces", "100"]
        + ["--model", str(models["sphere"]), "--resolution", str(RES)],
        capture_output=True,
        env=disn_env(),
        timeout=TIMEOUT,
    )
    assert "fast-simplification" in assert_one_error(proc, 2)
    assert not (tmp_path / "f").exists()
    assert not (tmp_path / "o").exists() or all_files(tmp_path / "o") == []


# ------------------------------------------------------------------ 14. messages


def test_messages_say_what_is_wrong(models, tmp_path):
    ihdr_only = png_file(8001, 8000, 8, 2, b"x" * 20)
    (tmp_path / "big.png").write_bytes(ihdr_only)
    msg = assert_one_error(_run(models, "reconstruct", tmp_path / "big.png", "-o", tmp_path / "a.obj"), 3)
    assert "(64.01 MP), larger than the 64 MP limit" in msg
    photo = _img(tmp_path / "in")
    if Path("/dev/full").exists():
        msg = assert_one_error(_run(models, "reconstruct", photo, "-o", "/dev/full"), 2)
        assert "no extension is not" not in msg and "file extension" in msg
        msg = assert_one_error(_run(models, "reconstruct", photo, "-o", "/dev/full", "-f", "obj"), 4)
        assert "not a regular file" in msg
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for flag in ("--camera", "--mask"):
        assert "regular file" in assert_one_error(
            _run(models, "reconstruct", photo, "-o", tmp_path / "a.obj", flag, fifo), 3
        )
        assert "folder" in assert_one_error(
            _run(models, "reconstruct", photo, "-o", tmp_path / "a.obj", flag, tmp_path), 3
        )
    # camera JSON with a byte-order mark, in UTF-8 and UTF-16
    for i, (codec, bom) in enumerate((("utf-8", b"\xef\xbb\xbf"), ("utf-16-le", b"\xff\xfe"))):
        cam = tmp_path / f"cam{i}.json"
        cam.write_bytes(bom + _camera_json(GOOD_K, GOOD_RT).encode(codec))
        proc = _run(models, "reconstruct", photo, "-o", tmp_path / f"c{i}.obj", "--camera", cam)
        assert proc.returncode == 0, text(proc.stderr)
    # interpolate takes the format spellings reconstruct takes, and keeps stdout for data
    proc = _run(models, "interpolate", photo, photo, "-o", tmp_path / "interp", "--steps", "2", "--format", ".PLY")
    assert proc.returncode == 0, text(proc.stderr)
    assert proc.stdout == b"" and sorted(all_files(tmp_path / "interp")) == ["interp_00.ply", "interp_01.ply"]
    # `disn` alone: the help, and no empty error line
    proc = disn()
    assert "disn: error" not in text(proc.stderr) and "Usage" in text(proc.stdout) + text(proc.stderr)
    assert proc.returncode == 2, proc.returncode


def test_unsupported_formats_in_a_folder_are_named(models, tmp_path):
    heic = b"\x00\x00\x00\x18ftypheic\x00\x00\x00\x00mif1heic" + b"\0" * 64
    only = tmp_path / "only"
    only.mkdir()
    (only / "a.heic").write_bytes(heic)
    (only / "b.psd").write_bytes(b"8BPS" + b"\0" * 64)
    msg = assert_one_error(_run(models, "reconstruct", only, "-o", tmp_path / "o1", "-q"), 3)
    assert "no supported image files" in msg and "HEIC" in msg and "Photoshop PSD" in msg
    mixed = _folder(tmp_path / "mixed", 1)
    (mixed / "c.heic").write_bytes(heic)
    (mixed / "notes.txt").write_text("not an image\n")
    proc = _run(models, "reconstruct", mixed, "-o", tmp_path / "o2")
    err = text(proc.stderr)
    assert proc.returncode == 0, err
    notes = [ln for ln in err.splitlines() if ln.startswith("disn: note:")]
    assert len(notes) == 1 and "c.heic" in notes[0] and "HEIC" in notes[0], err
    assert "notes.txt" not in err


def test_folder_failures_are_printed_once_and_never_wrapped(models, tmp_path):
    src = _folder(tmp_path / "src", 1)
    long_name = "a-rather-long-file-name-that-would-wrap-at-eighty-columns-" * 2
    (src / f"{long_name}.png").write_text("not an image")
    (src / "bad.png").write_bytes(b"")
    env = {k: v for k, v in disn_env().items() if k != "COLUMNS"}
    proc = subprocess.run(
        [sys.executable, "-m", "disn_cli", "reconstruct", str(src), "-o", str(tmp_path / "out")]
        + ["--model", str(models["sphere"]), "--resolution", str(RES)],
        capture_output=True,
        env=env,
        timeout=TIMEOUT,
    )
    err = text(proc.stderr)
    assert proc.returncode == 1, err
    assert err.count(long_name) == 1 and err.count("bad.png") == 1, err
    lines = error_lines(err)
    assert len(lines) == 2 and any(long_name in ln and "not an image" in ln for ln in lines), err


@pytest.mark.skipif(_cores() < 2, reason="--jobs is bounded by the cores: one core runs no pool")
def test_progress_is_shown_for_several_jobs(models, tmp_path):
    import pty

    src = _folder(tmp_path / "src", 3)
    master, slave = pty.openpty()
    chunks: list[bytes] = []

    def drain():
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain)
    reader.start()
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "disn_cli", "reconstruct", str(src), "-o", str(tmp_path / "out"), "--jobs", "2"]
            + ["--model", str(models["sphere"]), "--resolution", str(RES)],
            stdout=subprocess.PIPE,
            stderr=slave,
            stdin=subprocess.DEVNULL,
            env={k: v for k, v in disn_env().items() if k != "NO_COLOR"},
            timeout=TIMEOUT,
        )
    finally:
        os.close(slave)
        reader.join(timeout=10)
        os.close(master)
    shown = b"".join(chunks).decode("utf-8", "replace")
    assert proc.returncode == 0, shown
    assert "images" in shown and "/3" in shown, shown


# ------------------------------------------------------------------ 15. masks and small inputs


def _white_bulb(path: Path) -> Path:
    """A white object on white, only its outline and one side's shading darker than the
    background threshold: what a plain-background estimate catches of a white bulb."""
    im = Image.new("RGB", (300, 300), "white")
    d = ImageDraw.Draw(im)
    d.rectangle((60, 50, 240, 260), fill=(236, 236, 236))  # the bulb: 0.07 from white, under 0.1
    d.line((60, 50, 240, 50), fill=(120, 120, 120), width=4)  # its rim
    d.line((60, 50, 60, 260), fill=(120, 120, 120), width=3)
    d.line((240, 50, 240, 260), fill=(120, 120, 120), width=3)
    im.save(path)
    return path


def test_an_implausible_mask_fails_with_a_hint(models, tmp_path):
    bulb = _white_bulb(tmp_path / "bulb.png")
    msg = assert_one_error(_run(models, "reconstruct", bulb, "-o", tmp_path / "b.obj"), 3, "bulb.png")
    assert "--mask" in msg
    assert not (tmp_path / "b.obj").exists()
    # with a mask it goes through
    mask = Image.new("L", (300, 300), 0)
    ImageDraw.Draw(mask).rectangle((60, 50, 240, 260), fill=255)
    mask.save(tmp_path / "m.png")
    assert _run(models, "reconstruct", bulb, "-o", tmp_path / "b.obj", "--mask", tmp_path / "m.png").returncode == 0
    real = SHARED / "photos" / "abo_aws-samples" / "B074M5HPBD" / "dcace9b5.jpg"
    if real.is_file():  # the catalogue photo of a white bulb on white
        assert "--mask" in assert_one_error(_run(models, "reconstruct", real, "-o", tmp_path / "r.obj"), 3)


def test_doubtful_inputs_warn_on_stderr_and_in_json(models, tmp_path):
    small = tmp_path / "small.png"
    object_image((16, 16)).save(small)
    proc = _run(models, "reconstruct", small, "-o", tmp_path / "s.obj", "--json")
    assert proc.returncode == 0, text(proc.stderr)
    record = json.loads(text(proc.stdout))
    assert any("16x16 px" in w and "137 px" in w for w in record["warnings"]), record["warnings"]
    assert [ln for ln in text(proc.stderr).splitlines() if ln.startswith("disn: warning:") and "16x16" in ln]
    # the same run with -q: the record keeps the warning, stderr stays empty
    proc = _run(models, "reconstruct", small, "-o", tmp_path / "s2.obj", "--json", "-q")
    assert proc.returncode == 0 and proc.stderr == b"" and json.loads(text(proc.stdout))["warnings"]
    big = _img(tmp_path / "in", size=(200, 160))
    record = json.loads(text(_run(models, "reconstruct", big, "-o", tmp_path / "b.obj", "--json").stdout))
    assert record["warnings"] == []


# ------------------------------------------------------------------ 16. merging loaders


def test_outputs_stay_watertight_when_a_loader_merges_vertices(models, tmp_path):
    photo = _img(tmp_path / "in")
    for fmt in ("obj", "ply", "stl", "off", "glb"):
        out = tmp_path / f"m.{fmt}"
        proc = disn("reconstruct", photo, "-o", out, "--model", models["plate"], "--resolution", RES)
        assert proc.returncode == 0, text(proc.stderr)
        raw = trimesh.load(out, force="mesh", process=False)
        merged = trimesh.load(out, force="mesh")  # process=True: equal positions merged
        assert merged.is_watertight and merged.is_winding_consistent, fmt
        if fmt != "stl":  # STL has no shared vertices to begin with
            assert len(merged.vertices) == len(raw.vertices), fmt


# ------------------------------------------------------------------ preview label


def test_the_preview_names_the_camera_it_used(models, tmp_path):
    photo = _img(tmp_path / "in")
    cam = tmp_path / "cam.json"
    cam.write_text(_camera_json(GOOD_K, GOOD_RT))
    a, b = tmp_path / "est.png", tmp_path / "given.png"
    assert _run(models, "reconstruct", photo, "-o", tmp_path / "a.obj", "--preview", a).returncode == 0
    assert _run(models, "reconstruct", photo, "-o", tmp_path / "b.obj", "--preview", b, "--camera", cam).returncode == 0
    with Image.open(a) as ia, Image.open(b) as ib:
        sa, sb = np.asarray(ia.convert("L")), np.asarray(ib.convert("L"))
    panel = sa.shape[1] // 4
    label = slice(0, 18)
    assert np.array_equal(sa[label, :panel], sb[label, :panel])  # "input" in both
    assert not np.array_equal(sa[label, panel : 2 * panel], sb[label, panel : 2 * panel])  # estimated / given
    from disn_cli.preview import CAMERA_LABELS

    assert CAMERA_LABELS["file"] == "given camera" and CAMERA_LABELS["estimated"] == "estimated camera"
