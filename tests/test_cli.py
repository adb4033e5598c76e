"""The ``disn`` command end to end, run as a user runs it (a subprocess), on analytic models
whose answer is known: an exact sphere of radius 0.6, a torus (0.55, 0.18) and a thin plate
(1.4 x 0.024 x 1.0), all seen by a fixed camera (export/analytic.CAMERA)."""

from __future__ import annotations

import io
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image

from disn_cli import __version__, camera, metrics
from disn_cli import conventions as cv
from export.analytic import CAMERA, SHAPES
from tests.conftest import DISC_RGB, REPO, SQUARE_RGB, all_files, disn_env, temp_files

RES = 64
CELL = 2 * cv.GRID_HALF_EXTENT / RES  # object units per grid cell at RES
SPHERE_R = SHAPES["sphere"]["radius"]
SPHERE_VOLUME = 4.0 / 3.0 * math.pi * SPHERE_R**3
TORUS_VOLUME = 2 * math.pi**2 * SHAPES["torus"]["major"] * SHAPES["torus"]["minor"] ** 2
PLATE_VOLUME = float(np.prod(2 * np.asarray(SHAPES["plate"]["half_size"])))


# ----------------------------------------------------------------------------------- helpers


def lines(data: bytes) -> list[str]:
    return data.decode("utf-8", "replace").splitlines()


def json_lines(data: bytes) -> list[dict]:
    return [json.loads(line) for line in lines(data) if line.strip()]


def assert_error(proc, code: int) -> str:
    """Exit ``code``, ONE line on stderr starting 'disn: error:', no traceback, no stdout."""
    err = proc.stderr.decode("utf-8", "replace")
    assert proc.returncode == code, (proc.returncode, err)
    assert "Traceback" not in err, err
    err_lines = err.strip().splitlines()
    assert len(err_lines) == 1, err
    assert err_lines[0].startswith("disn: error: "), err
    assert proc.stdout == b"", proc.stdout[:200]
    return err_lines[0]


def load_mesh(path_or_bytes, file_type: str | None = None, process: bool = True):
    if isinstance(path_or_bytes, bytes):
        return trimesh.load(io.BytesIO(path_or_bytes), file_type=file_type, force="mesh", process=process)
    return trimesh.load(path_or_bytes, force="mesh", process=process)


def snapshot(folder: Path) -> dict[str, tuple[int, bytes]]:
    return {f: ((folder / f).stat().st_mtime_ns, (folder / f).read_bytes()) for f in all_files(folder)}


# ----------------------------------------------------------------------------------- basics


def test_version_and_help(disn):
    for flag in ("--version", "-V"):
        proc = disn(flag)
        assert proc.returncode == 0
        assert proc.stdout.decode().strip() == f"disn {__version__}"
    for args in (
        ["--help"],
        ["-h"],
        ["reconstruct", "--help"],
        ["camera", "--help"],
        ["evaluate", "--help"],
        ["interpolate", "--help"],
        ["info", "--help"],
    ):
        proc = disn(*args)
        assert proc.returncode == 0, (args, proc.stderr)
        assert b"Usage" in proc.stdout, args
    assert b"reconstruct" in disn("--help").stdout


def test_reconstruct_and_batch_share_their_reconstruction_options():
    """disn reconstruct and disn batch declare the reconstruction options once
    (disn_cli/cli_options.py): the same flags, help texts and defaults, and those defaults are
    pipeline.Options's."""
    import dataclasses

    import typer.main

    from disn_cli import cli_options
    from disn_cli.app import app
    from disn_cli.pipeline import Options

    group = typer.main.get_command(app)
    params = {name: {p.name: p for p in group.commands[name].params} for name in ("reconstruct", "batch")}
    shared = [
        "resolution", "base_resolution", "batch_points", "level", "dense", "octree_bound", "foreground_ratio",
        "keep_framing", "color", "min_part_ratio", "faces", "scale", "precision", "spin", "debug",
    ]  # fmt: skip
    for name in shared:
        a, b = params["reconstruct"][name], params["batch"][name]
        assert (a.opts, a.secondary_opts, a.default, a.help) == (b.opts, b.secondary_opts, b.default, b.help), name
    defaults = {f.name: f.default for f in dataclasses.fields(Options)}
    cli = {k: params["reconstruct"][k].default for k in shared}
    cli["min_component_ratio"] = cli.pop("min_part_ratio")
    for name, value in cli.items():
        if name in defaults:
            assert value == defaults[name], name
    assert cli["foreground_ratio"] == cli_options.FOREGROUND_RATIO == defaults["foreground_ratio"]
    # the one mapping onto Options
    options = cli_options.reconstruction_options(**{k: params["batch"][k].default for k in shared[:12]})
    assert options == Options()
    framed = {**{k: params["batch"][k].default for k in shared[:12]}, "keep_framing": True}
    assert cli_options.reconstruction_options(**framed).foreground_ratio is None


def test_console_script_answers_version():
    script = shutil.which("disn") or shutil.which("disn", path=str(Path(sys.executable).parent))
    if script is None:
        pytest.skip("the disn console script is not installed (pip install -e .)")
    proc = subprocess.run([script, "--version"], capture_output=True, timeout=60, env=disn_env())
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.decode().strip() == f"disn {__version__}"


@pytest.mark.parametrize("preset", [None, "1"], ids=["default", "user-set"])
def test_numpy_huge_page_advice_is_off_unless_the_user_sets_it(preset):
    """The CLI turns numpy's transparent-huge-page advice off before numpy loads (fresh memory
    was several times slower to touch with it here; docs/PERFORMANCE.md); a value the user set
    is kept."""
    env = disn_env()
    env.pop("NUMPY_MADVISE_HUGEPAGE", None)
    if preset is not None:
        env["NUMPY_MADVISE_HUGEPAGE"] = preset
    code = (
        "import sys; from disn_cli.__main__ import main; main(['--help']); "
        "import numpy._core.multiarray as m; print('advice', m._get_madvise_hugepage(), flush=True)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=60, env=env)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.decode().strip().splitlines()[-1] == ("advice True" if preset == "1" else "advice False")


def test_spin_flag_reaches_the_sessions(models):
    """--spin/--no-spin sets onnxruntime's intra-op spinning in the sessions it creates (the
    numbers do not change: test_same_input_twice_same_bytes)."""
    from disn_cli.app import _load_model
    from disn_cli.runtime import session_options

    assert session_options(spinning=False).get_session_config_entry("session.intra_op.allow_spinning") == "0"
    with pytest.raises(RuntimeError):  # not set: onnxruntime's default, spinning on
        session_options(spinning=True).get_session_config_entry("session.intra_op.allow_spinning")
    for spin in (True, False):
        model = _load_model(models["sphere"], 0, "cpu", "fp32", spin)
        assert model.spinning is spin


def test_unknown_command_and_no_args(disn):
    assert_error(disn("frobnicate"), 2)
    proc = disn()  # no_args_is_help
    assert proc.returncode in (0, 2)
    assert b"Usage" in proc.stdout + proc.stderr
    assert b"Traceback" not in proc.stderr


# ----------------------------------------------------------------------------- reconstruct


@pytest.mark.parametrize("ext", ["obj", "ply", "glb", "stl", "off"])
def test_reconstruct_sphere_every_format(disn, models, images, tmp_path, ext):
    out = tmp_path / f"sphere.{ext}"
    proc = disn("reconstruct", images["disc_png"], "-o", out, "--model", models["sphere"], "--resolution", RES)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == b""
    assert all_files(tmp_path) == [out.name]
    m = load_mesh(out)  # process=True merges the STL's per-face vertices
    assert len(m.faces) > 1000
    assert m.is_watertight
    r = np.linalg.norm(m.vertices, axis=1)
    assert abs(r - SPHERE_R).max() < CELL
    assert m.volume == pytest.approx(SPHERE_VOLUME, rel=0.02)
    if ext in ("obj", "ply", "glb"):
        raw = load_mesh(out, process=False)
        assert raw.visual.kind == "vertex"
        colors = np.asarray(raw.visual.vertex_colors)[:, :3].astype(int)
        # the camera sees the disc's colour on most of the sphere (no occlusion test)
        close = (np.abs(colors - np.array(DISC_RGB)) <= 25).all(axis=1)
        assert close.mean() > 0.5, np.unique(colors, axis=0)[:10]


def test_reconstruct_rgba_and_jpeg(disn, models, images, tmp_path):
    proc = disn(
        "reconstruct",
        images["rgba_png"],
        images["disc_jpg"],
        "-o",
        tmp_path / "out",
        "--format",
        "ply",
        "--model",
        models["sphere"],
        "--resolution",
        32,
        "--json",
        "-q",
    )
    assert proc.returncode == 0, proc.stderr
    assert all_files(tmp_path / "out") == ["disc.ply", "render.ply"]
    for name, rgb in (("render.ply", SQUARE_RGB), ("disc.ply", DISC_RGB)):
        m = load_mesh(tmp_path / "out" / name, process=False)
        colors = np.asarray(m.visual.vertex_colors)[:, :3].astype(int)
        assert (np.abs(colors - np.array(rgb)) <= 30).all(axis=1).mean() > 0.4, name


@pytest.mark.parametrize("bound", ["local", "lipschitz"])
@pytest.mark.parametrize("shape,res", [("sphere", 96), ("torus", 96), ("plate", 128)])
def test_octree_matches_dense(disn, models, images, tmp_path, shape, res, bound):
    recs = {}
    for mode in ("octree", "dense"):
        out = tmp_path / f"{mode}.ply"
        proc = disn(
            "reconstruct",
            images["disc_png"],
            "-o",
            out,
            "--model",
            models[shape],
            "--resolution",
            res,
            "--json",
            "--octree-bound",
            bound,
            *(["--dense"] if mode == "dense" else []),
        )
        assert proc.returncode == 0, proc.stderr
        (rec,) = json_lines(proc.stdout)
        recs[mode] = (rec, load_mesh(out))
    (ro, mo), (rd, md) = recs["octree"], recs["dense"]
    nodes = (res + 1) ** 3
    assert rd["evaluations"] == rd["dense_evaluations"] == ro["dense_evaluations"] == nodes
    assert ro["evaluations"] < 0.25 * nodes
    assert ro["vertices"] == rd["vertices"] and ro["faces"] == rd["faces"]
    assert mo.is_watertight and md.is_watertight
    assert mo.volume == pytest.approx(md.volume, rel=1e-5)
    expected = {"sphere": SPHERE_VOLUME, "torus": TORUS_VOLUME, "plate": PLATE_VOLUME}[shape]
    assert mo.volume == pytest.approx(expected, rel=0.05)
    cd = metrics.chamfer_distance(
        metrics.sample_surface(mo.vertices, mo.faces, 4000, 0), metrics.sample_surface(md.vertices, md.faces, 4000, 0)
    )
    assert cd < 1e-6
    if shape == "plate":  # thin (0.024, ~1.5 cells at 128): kept in one piece, full extent
        extent = mo.bounds[1] - mo.bounds[0]
        assert extent == pytest.approx([1.4, 0.024, 1.0], abs=2 * cv.grid_spacing(res + 1))
        assert len(mo.split(only_watertight=False)) == 1


def test_small_resolution_uses_a_smaller_base(disn, models, images, tmp_path):
    proc = disn(
        "reconstruct", images["disc_png"], "-o", tmp_path / "s.obj", "--model", models["sphere"], "--resolution", 16
    )
    assert proc.returncode == 0, proc.stderr
    assert load_mesh(tmp_path / "s.obj").is_watertight


# ------------------------------------------------------------------------- stdin and stdout


def test_stdin_to_stdout_ply(disn, models, images, tmp_path):
    data = images["disc_png"].read_bytes()
    proc = disn(
        "reconstruct", "-", "-o", "-", "--format", "ply", "--model", models["sphere"], "--resolution", RES, input=data
    )
    assert proc.returncode == 0, proc.stderr
    assert b"error" not in proc.stderr
    assert proc.stdout.startswith(b"ply\n")
    m = load_mesh(proc.stdout, file_type="ply")
    assert m.is_watertight
    assert abs(np.linalg.norm(m.vertices, axis=1) - SPHERE_R).max() < CELL
    # stdout holds the mesh and nothing else: the same bytes as the file
    out = tmp_path / "file.ply"
    assert (
        disn("reconstruct", images["disc_png"], "-o", out, "--model", models["sphere"], "--resolution", RES).returncode
        == 0
    )
    assert proc.stdout == out.read_bytes()


def test_stdout_needs_format(disn, models, images):
    msg = assert_error(disn("reconstruct", images["disc_png"], "-o", "-", "--model", models["sphere"]), 2)
    assert "--format" in msg
    assert_error(
        disn("reconstruct", images["disc_png"], "-o", "-", "--format", "ply", "--json", "--model", models["sphere"]), 2
    )
    assert_error(
        disn(
            "reconstruct",
            images["disc_png"],
            images["disc_jpg"],
            "-o",
            "-",
            "--format",
            "ply",
            "--model",
            models["sphere"],
        ),
        2,
    )


# ----------------------------------------------------------------------------------- --json


def test_json_one_line_per_input(disn, models, images, tmp_path):
    inputs = [images["disc_png"], images["triangle_png"], images["rgba_png"]]
    proc = disn(
        "reconstruct",
        *inputs,
        "-o",
        tmp_path / "out",
        "--model",
        models["sphere"],
        "--resolution",
        32,
        "--json",
        "--format",
        "obj",
    )
    assert proc.returncode == 0, proc.stderr
    out_lines = lines(proc.stdout)
    assert len(out_lines) == len(inputs)
    recs = [json.loads(line) for line in out_lines]
    for rec, src in zip(recs, inputs, strict=True):
        for key in ("input", "output", "seconds", "evaluations", "vertices", "faces", "camera"):
            assert key in rec, key
        assert rec["input"] == str(src)
        assert rec["status"] == "done"
        assert Path(rec["output"]) == tmp_path / "out" / f"{src.stem}.obj"
        m = load_mesh(rec["output"], process=False)
        assert (len(m.vertices), len(m.faces)) == (rec["vertices"], rec["faces"])
        assert rec["seconds"] > 0 and rec["evaluations"] > 0
        cam = rec["camera"]
        assert cam["source"] == "estimated"
        assert np.asarray(cam["K"]).shape == (3, 3) and np.asarray(cam["RT"]).shape == (3, 4)
        assert cam["azimuth_deg"] == pytest.approx(CAMERA["azimuth_deg"], abs=1e-3)


# ------------------------------------------------------------------------------ folder mode

GOOD = {"top.png": "disc_png", "a/one.jpg": "disc_jpg", "a/b/two.png": "rgba_png", "c/three.png": "triangle_png"}


def _make_tree(root: Path, images, with_bad: bool) -> Path:
    for rel, key in GOOD.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(images[key], root / rel)
    if with_bad:
        shutil.copy(images["text_png"], root / "c" / "broken.png")  # text named .png
        (root / "c" / "notes.txt").write_text("not an image, not named like one\n")
    return root


def test_folder_mode(disn, models, images, tmp_path):
    src = _make_tree(tmp_path / "in", images, with_bad=True)
    out = tmp_path / "out"
    expected = sorted(str(Path(rel).with_suffix(".ply").as_posix()) for rel in GOOD)
    args = ["reconstruct", src, "-o", out, "--format", "ply", "--model", models["sphere"], "--resolution", 32]

    proc = disn(*args, "--json")
    err = proc.stderr.decode()
    assert proc.returncode == 1, err
    assert "Traceback" not in err
    assert all_files(out) == expected  # the nesting is mirrored, the others written
    bad_lines = [ln for ln in err.splitlines() if ln.startswith("disn: error:")]
    assert len(bad_lines) == 1 and "broken.png" in bad_lines[0], err
    assert "notes.txt" not in err
    recs = {Path(r["input"]).name: r for r in json_lines(proc.stdout)}
    assert recs["broken.png"]["status"] == "failed" and recs["broken.png"]["exit_code"] == 3
    assert sum(r["status"] == "done" for r in recs.values()) == len(GOOD)
    for rel in expected:
        assert load_mesh(out / rel).is_watertight
    before = snapshot(out)

    # --skip-existing: nothing rewritten, the bad file still fails
    proc = disn(*args, "--skip-existing", "--json")
    assert proc.returncode == 1
    recs = json_lines(proc.stdout)
    assert sorted(r["status"] for r in recs) == ["failed"] + ["skipped"] * len(GOOD)
    assert snapshot(out) == before

    # neither --force nor --skip-existing: each existing output is reported and left untouched
    proc = disn(*args)
    err = proc.stderr.decode()
    assert proc.returncode == 1
    assert "Traceback" not in err
    for rel in expected:
        assert any(ln.startswith("disn: error:") and rel in ln and "already exists" in ln for ln in err.splitlines()), (
            rel,
            err,
        )
    assert snapshot(out) == before
    assert not temp_files(out)

    # --force rewrites them, with the same bytes (deterministic)
    proc = disn(*args, "--force", "-q")
    assert proc.returncode == 1
    after = snapshot(out)
    assert {k: v[1] for k, v in after.items()} == {k: v[1] for k, v in before.items()}
    assert not temp_files(out)


def test_jobs_2_same_bytes_as_jobs_1(disn, models, images, tmp_path):
    src = _make_tree(tmp_path / "in", images, with_bad=False)
    outs = {}
    for jobs in (1, 2):
        out = tmp_path / f"out{jobs}"
        proc = disn(
            "reconstruct",
            src,
            "-o",
            out,
            "--format",
            "ply",
            "--model",
            models["torus"],
            "--resolution",
            48,
            "--jobs",
            jobs,
            "--json",
            "-q",
        )
        assert proc.returncode == 0, proc.stderr
        assert len(json_lines(proc.stdout)) == len(GOOD)
        outs[jobs] = {f: (out / f).read_bytes() for f in all_files(out)}
    assert len(outs[1]) == len(GOOD)
    assert outs[1] == outs[2]


def test_jobs_2_writes_previews_and_inputs(disn, models, images, tmp_path):
    src = _make_tree(tmp_path / "in", images, with_bad=False)
    proc = disn(
        "reconstruct",
        src,
        "-o",
        tmp_path / "out",
        "--model",
        models["sphere"],
        "--resolution",
        32,
        "--jobs",
        2,
        "--preview",
        tmp_path / "prev",
        "--save-input",
        tmp_path / "inputs",
        "-q",
    )
    assert proc.returncode == 0, proc.stderr
    stems = sorted(str(Path(rel).with_suffix("").as_posix()) for rel in GOOD)
    assert all_files(tmp_path / "prev") == [f"{s}_preview.png" for s in stems]
    assert all_files(tmp_path / "inputs") == [f"{s}_input.png" for s in stems]
    with Image.open(tmp_path / "inputs" / "top_input.png") as im:
        assert im.size == (cv.IMAGE_SIZE_PX, cv.IMAGE_SIZE_PX)


def test_sigterm_stops_cleanly(models, images, tmp_path):
    """SIGTERM during a folder run: exit 143, finished meshes complete, no temporary file."""
    src = tmp_path / "in"
    src.mkdir()
    for i in range(6):
        shutil.copy(images["disc_png"], src / f"im{i}.png")
    out = tmp_path / "out"
    cmd = [
        sys.executable,
        "-m",
        "disn_cli",
        "reconstruct",
        str(src),
        "-o",
        str(out),
        "--format",
        "ply",
        "--model",
        str(models["sphere"]),
        "--resolution",
        "224",
        "--dense",
        "-q",
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, env=disn_env()
    )
    try:
        deadline = time.monotonic() + 90
        while not list(out.glob("*.ply")) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert proc.poll() is None, "finished before it could be interrupted"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 143, err.decode()
    assert b"Traceback" not in err
    done = all_files(out)
    assert not temp_files(out), done
    assert 1 <= len(done) < 6
    for f in done:  # complete files
        assert load_mesh(out / f).is_watertight


def test_surface_through_grid_nodes(disn, models, images, tmp_path):
    out = tmp_path / "s.ply"
    proc = disn("reconstruct", images["disc_png"], "-o", out, "--model", models["sphere"], "--resolution", 224)
    assert proc.returncode == 0, proc.stderr
    raw = load_mesh(out, process=False)
    assert raw.is_watertight
    assert len(np.unique(raw.vertices, axis=0)) == len(raw.vertices)
    assert load_mesh(out).is_watertight


def test_same_input_twice_same_bytes(disn, models, images, tmp_path):
    """Deterministic output, with onnxruntime's idle threads spinning (the default) or asleep."""
    data = []
    for i, extra in enumerate(([], [], ["--no-spin"])):
        out = tmp_path / f"run{i}.ply"
        proc = disn(
            "reconstruct", images["triangle_png"], "-o", out, "--model", models["torus"], "--resolution", RES, *extra
        )
        assert proc.returncode == 0, proc.stderr
        data.append(out.read_bytes())
    assert data[0] == data[1] == data[2]


# ----------------------------------------------------------------------------------- errors


def _corrupt_model(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    p = dst / "sdf_points.onnx"
    b = bytearray(p.read_bytes())
    b[len(b) // 2] ^= 0x01
    p.write_bytes(bytes(b))
    return dst


def _conventions_model(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    manifest = json.loads((dst / "manifest.json").read_text())
    manifest["conventions_version"] = "999"
    (dst / "manifest.json").write_text(json.dumps(manifest))
    return dst


ERROR_CASES = {
    # name: (code, lambda images, models, tmp -> args after 'reconstruct')
    "missing file": (3, lambda im, mo, t: [t / "nope.png", "-o", t / "out" / "a.obj"]),
    "not an image": (3, lambda im, mo, t: [im["text_png"], "-o", t / "out" / "a.obj"]),
    "truncated png": (3, lambda im, mo, t: [im["truncated_png"], "-o", t / "out" / "a.obj"]),
    "uniform image": (3, lambda im, mo, t: [im["blank_png"], "-o", t / "out" / "a.obj"]),
    "missing mask": (3, lambda im, mo, t: [im["disc_png"], "-o", t / "out" / "a.obj", "--mask", t / "nomask.png"]),
    "output under a file": (4, lambda im, mo, t: [im["disc_png"], "-o", t / "out" / "file.txt" / "a.obj"]),
    "resolution 3": (2, lambda im, mo, t: [im["disc_png"], "-o", t / "out" / "a.obj", "--resolution", 3]),
    "resolution abc": (2, lambda im, mo, t: [im["disc_png"], "-o", t / "out" / "a.obj", "--resolution", "abc"]),
    "unknown option": (2, lambda im, mo, t: [im["disc_png"], "-o", t / "out" / "a.obj", "--frobnicate"]),
    "jobs 0": (2, lambda im, mo, t: [im["disc_png"], "-o", t / "out" / "a.obj", "--jobs", 0]),
    "unknown extension": (2, lambda im, mo, t: [im["disc_png"], "-o", t / "out" / "a.xyz"]),
    "unknown format": (2, lambda im, mo, t: [im["disc_png"], "-o", t / "out", "--format", "xyz"]),
    "format contradicts extension": (
        2,
        lambda im, mo, t: [im["disc_png"], "-o", t / "out" / "a.obj", "--format", "ply"],
    ),
    "views without multi-view model": (
        2,
        lambda im, mo, t: [im["disc_png"], "-o", t / "out" / "a.obj", "--views", im["disc_jpg"]],
    ),
    "unknown precision": (2, lambda im, mo, t: [im["disc_png"], "-o", t / "out" / "a.obj", "--precision", "int4"]),
    "int8 from a model without an int8 part": (
        2,
        lambda im, mo, t: [im["disc_png"], "-o", t / "out" / "a.obj", "--precision", "int8"],
    ),
    "missing model dir": (5, lambda im, mo, t: [im["disc_png"], "-o", t / "out" / "a.obj", "--model", t / "no_model"]),
    "corrupt model file": (
        5,
        lambda im, mo, t: [
            im["disc_png"],
            "-o",
            t / "out" / "a.obj",
            "--model",
            _corrupt_model(mo["sphere"], t / "corrupt"),
        ],
    ),
    "incompatible conventions": (
        5,
        lambda im, mo, t: [
            im["disc_png"],
            "-o",
            t / "out" / "a.obj",
            "--model",
            _conventions_model(mo["sphere"], t / "conv"),
        ],
    ),
}


@pytest.mark.parametrize("case", list(ERROR_CASES))
def test_errors(disn, models, images, tmp_path, case):
    code, make_args = ERROR_CASES[case]
    out = tmp_path / "out"
    out.mkdir()
    (out / "file.txt").write_text("a file where a folder is expected\n")
    args = make_args(images, models, tmp_path)
    if "--model" not in args:
        args += ["--model", models["sphere"]]
    if "--resolution" not in args:
        args += ["--resolution", 32]
    msg = assert_error(disn("reconstruct", *args), code)
    assert len(msg) < 400
    # no partial output, no temporary file
    assert all_files(out) == ["file.txt"], all_files(out)


def test_error_messages_name_the_problem(disn, models, images, tmp_path):
    m = models["sphere"]
    assert "checksum" in assert_error(
        disn(
            "reconstruct", images["disc_png"], "-o", tmp_path / "a.obj", "--model", _corrupt_model(m, tmp_path / "bad")
        ),
        5,
    )
    assert "conventions" in assert_error(disn("info", "--model", _conventions_model(m, tmp_path / "conv")), 5)
    assert "--resolution" in assert_error(
        disn("reconstruct", images["disc_png"], "-o", tmp_path / "a.obj", "--resolution", "abc"), 2
    )
    assert "nope.png" in assert_error(
        disn("reconstruct", tmp_path / "nope.png", "-o", tmp_path / "a.obj", "--model", m), 3
    )


def test_existing_output_without_force(disn, models, images, tmp_path):
    out = tmp_path / "mesh.obj"
    out.write_bytes(b"precious\n")
    mtime = out.stat().st_mtime_ns
    msg = assert_error(
        disn("reconstruct", images["disc_png"], "-o", out, "--model", models["sphere"], "--resolution", 32), 4
    )
    assert "--force" in msg
    assert out.read_bytes() == b"precious\n" and out.stat().st_mtime_ns == mtime
    assert all_files(tmp_path) == ["mesh.obj"]
    proc = disn(
        "reconstruct", images["disc_png"], "-o", out, "--model", models["sphere"], "--resolution", 32, "--force"
    )
    assert proc.returncode == 0, proc.stderr
    assert load_mesh(out).is_watertight
    assert all_files(tmp_path) == ["mesh.obj"]


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root writes into read-only folders")
def test_unwritable_output_folder(disn, models, images, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        msg = assert_error(
            disn(
                "reconstruct", images["disc_png"], "-o", ro / "a.obj", "--model", models["sphere"], "--resolution", 32
            ),
            4,
        )
        assert "permission" in msg.lower()
        assert all_files(ro) == []
    finally:
        ro.chmod(0o755)


def test_debug_shows_traceback(disn, models, images, tmp_path):
    proc = disn("reconstruct", tmp_path / "nope.png", "-o", tmp_path / "a.obj", "--model", models["sphere"], "--debug")
    assert proc.returncode == 3
    assert b"Traceback" in proc.stderr
    assert b"disn: error:" in proc.stderr
    proc = disn(
        "reconstruct",
        images["disc_png"],
        "-o",
        tmp_path / "a.obj",
        "--model",
        models["sphere"],
        "--resolution",
        3,
        "--debug",
    )
    assert proc.returncode == 2
    assert b"Traceback" in proc.stderr
    assert not (tmp_path / "a.obj").exists()


# ----------------------------------------------------------------------- the other commands


def test_camera_command(disn, models, images):
    proc = disn("camera", images["disc_png"], "--model", models["sphere"])
    assert proc.returncode == 0, proc.stderr
    (data,) = json_lines(proc.stdout)
    for key in ("K", "RT", "azimuth_deg", "elevation_deg", "distance"):
        assert key in data, key
    assert np.allclose(data["K"], cv.intrinsics(cv.IMAGE_SIZE_PX))
    assert np.asarray(data["RT"]).shape == (3, 4)
    assert data["azimuth_deg"] == pytest.approx(CAMERA["azimuth_deg"], abs=1e-3)
    assert data["elevation_deg"] == pytest.approx(CAMERA["elevation_deg"], abs=1e-3)
    assert data["distance"] == pytest.approx(CAMERA["distance_ratio"] * cv.CAMERA_DISTANCE_UNIT, abs=1e-4)
    # from stdin too
    proc = disn("camera", "-", "--model", models["sphere"], input=images["disc_jpg"].read_bytes())
    assert proc.returncode == 0, proc.stderr
    assert json_lines(proc.stdout)[0]["azimuth_deg"] == pytest.approx(40.0, abs=1e-3)
    assert_error(disn("camera", images["blank_png"], "--model", models["sphere"]), 3)


def test_evaluate_command(disn, models, images, tmp_path):
    paths = {}
    for shape in ("sphere", "torus"):
        paths[shape] = tmp_path / f"{shape}.obj"
        assert (
            disn(
                "reconstruct", images["disc_png"], "-o", paths[shape], "--model", models[shape], "--resolution", 32
            ).returncode
            == 0
        )
    proc = disn("evaluate", paths["sphere"], paths["sphere"])
    assert proc.returncode == 0, proc.stderr
    same = json.loads(proc.stdout)
    assert same["cd_x1000"] == 0.0
    assert same["iou_pct"] == pytest.approx(100.0)
    proc = disn("evaluate", paths["sphere"], paths["torus"])
    assert proc.returncode == 0, proc.stderr
    other = json.loads(proc.stdout)
    assert other["cd_x1000"] > 1.0 and other["iou_pct"] < 60.0
    assert_error(disn("evaluate", paths["sphere"], tmp_path / "missing.obj"), 3)


def test_interpolate_command(disn, models, images, tmp_path):
    out = tmp_path / "interp"
    proc = disn(
        "interpolate",
        images["disc_png"],
        images["triangle_png"],
        "--steps",
        3,
        "-o",
        out,
        "--model",
        models["sphere"],
        "--resolution",
        32,
    )
    assert proc.returncode == 0, proc.stderr
    assert all_files(out) == ["interp_00.obj", "interp_01.obj", "interp_02.obj"]
    for f in all_files(out):
        assert load_mesh(out / f).is_watertight
    assert_error(
        disn(
            "interpolate",
            images["disc_png"],
            images["triangle_png"],
            "--steps",
            1,
            "-o",
            out,
            "--model",
            models["sphere"],
        ),
        2,
    )
    # existing outputs without --force; an output folder that is a file
    assert_error(
        disn(
            "interpolate",
            images["disc_png"],
            images["triangle_png"],
            "--steps",
            3,
            "-o",
            out,
            "--model",
            models["sphere"],
            "--resolution",
            32,
        ),
        4,
    )
    assert_error(
        disn(
            "interpolate",
            images["disc_png"],
            images["triangle_png"],
            "-o",
            out / "interp_00.obj",
            "--model",
            models["sphere"],
            "--resolution",
            32,
        ),
        4,
    )
    assert all_files(out) == ["interp_00.obj", "interp_01.obj", "interp_02.obj"]


def test_info_command(disn, models):
    proc = disn("info", "--model", models["torus"])
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["disn"] == __version__
    assert data["model_version"] == "analytic-torus"
    assert data["multiview"] is False
    assert data["conventions_version"] == cv.CONVENTIONS_VERSION
    assert "CPUExecutionProvider" in data["providers"]
    assert sorted(data["files"]) == ["pose.onnx", "sdf_image.onnx", "sdf_points.onnx"]
    assert data["precisions"] == ["fp32"]  # an analytic model has no int8 part
    assert_error(disn("info", "--model", models["torus"] / "nowhere"), 5)


def test_preview(disn, models, images, tmp_path):
    preview = tmp_path / "preview.png"
    proc = disn(
        "reconstruct",
        images["disc_png"],
        "-o",
        tmp_path / "mesh.ply",
        "--model",
        models["sphere"],
        "--resolution",
        32,
        "--preview",
        preview,
    )
    assert proc.returncode == 0, proc.stderr
    assert all_files(tmp_path) == ["mesh.ply", "preview.png"]
    with Image.open(preview) as im:
        assert im.format == "PNG"
        sheet = np.asarray(im.convert("RGB"))
    h, w = sheet.shape[:2]
    panel = w // 4
    assert w == 4 * panel and panel >= 64 and h >= panel
    for i in range(4):  # each panel shows something (not only white)
        part = sheet[h - panel :, i * panel : (i + 1) * panel]
        assert (part.min(axis=2) < 200).mean() > 0.05, i
    msg = assert_error(
        disn(
            "reconstruct",
            images["disc_png"],
            "-o",
            tmp_path / "m2.ply",
            "--model",
            models["sphere"],
            "--resolution",
            32,
            "--preview",
            tmp_path / "mesh.ply" / "p.png",  # under a file: no folder can be made there
        ),
        4,
    )
    assert "p.png" in msg
    assert all_files(tmp_path) == ["mesh.ply", "preview.png"]  # refused before any work: no m2.ply


def test_a_model_trained_on_reframed_views_reframes_with_a_known_camera(disn, models, images, tmp_path):
    """A model whose manifest records re-cropped training views (models.train --framing) gets the
    CLI's re-crop with --camera too, and K moves with the crop: the disc (half the image wide)
    is zoomed to the 0.8 foreground ratio, the focal length grows by that zoom, and the camera
    still projects the object's centre onto the centre of the re-cropped image."""
    model = Path(shutil.copytree(models["sphere"], tmp_path / "reframing"))
    manifest = json.loads((model / "manifest.json").read_text())
    manifest["input_framing"] = {"reframed": True, "foreground_ratio": 0.8}
    (model / "manifest.json").write_text(json.dumps(manifest))
    w, h = Image.open(images["disc_png"]).size
    K, RT = camera.from_r2n2(100.0, 20.0, 0.0, 0.9, image_size=max(w, h), object_scale=cv.VIEW_SCALE)
    K[0, 2], K[1, 2] = w / 2, h / 2
    cam_file = tmp_path / "cam.json"
    cam_file.write_text(json.dumps({"K": K.tolist(), "RT": RT.tolist()}))
    records = {}
    for name, model_dir in (("kept", models["sphere"]), ("reframed", model)):
        proc = disn(
            "reconstruct", images["disc_png"], "-o", tmp_path / f"{name}.obj", "--model", model_dir,
            "--resolution", 32, "--camera", cam_file, "--json",
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        (records[name],) = json_lines(proc.stdout)
    kept, reframed = (np.asarray(records[k]["camera"]["K"]) for k in ("kept", "reframed"))
    assert np.allclose(kept, cv.intrinsics(cv.IMAGE_SIZE_PX), atol=1e-6)
    # the disc spans about 100 of the 200 px: a crop of about 100 / 0.8 px instead of the whole 200
    assert reframed[0, 0] / kept[0, 0] == pytest.approx(200 / (103 / 0.8), rel=0.04)
    centre = reframed @ np.asarray(records["reframed"]["camera"]["RT"]) @ np.array([0.0, 0.0, 0.0, 1.0])
    assert centre[:2] / centre[2] == pytest.approx([cv.IMAGE_SIZE_PX / 2] * 2, abs=1.5)


def test_camera_file(disn, models, images, tmp_path):
    w, h = Image.open(images["disc_png"]).size
    K, RT = camera.from_r2n2(100.0, 20.0, 0.0, 0.9, image_size=max(w, h), object_scale=cv.VIEW_SCALE)
    K[0, 2], K[1, 2] = w / 2, h / 2  # for the original (non-square) image
    cam_file = tmp_path / "cam.json"
    cam_file.write_text(json.dumps({"K": K.tolist(), "RT": RT.tolist()}))
    proc = disn(
        "reconstruct",
        images["disc_png"],
        "-o",
        tmp_path / "m.obj",
        "--model",
        models["sphere"],
        "--resolution",
        32,
        "--camera",
        cam_file,
        "--json",
    )
    assert proc.returncode == 0, proc.stderr
    (rec,) = json_lines(proc.stdout)
    assert rec["camera"]["source"] == "file"
    assert np.allclose(rec["camera"]["RT"], RT, atol=1e-6)
    assert rec["camera"]["azimuth_deg"] == pytest.approx(100.0, abs=1e-3)
    # the model image is the padded, resized original: K maps onto the model intrinsics
    assert np.allclose(rec["camera"]["K"], cv.intrinsics(cv.IMAGE_SIZE_PX), atol=1e-6)
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert_error(
        disn(
            "reconstruct", images["disc_png"], "-o", tmp_path / "m2.obj", "--model", models["sphere"], "--camera", bad
        ),
        3,
    )
    assert not (tmp_path / "m2.obj").exists()


def test_unknown_octree_bound_is_a_usage_error(disn, models, images, tmp_path):
    proc = disn(
        "reconstruct",
        images["disc_png"],
        "-o",
        tmp_path / "m.ply",
        "--model",
        models["sphere"],
        "--octree-bound",
        "exact",
    )
    assert "--octree-bound" in assert_error(proc, 2)
    assert not (tmp_path / "m.ply").exists()


def test_base_resolution_floor_depends_on_the_bound(disn, models, images, tmp_path):
    """The local bound needs a base of at least 8 cells (a base of 4 lost a whole small sphere);
    the lipschitz bound, proved for any base, still takes 4."""
    args = (
        "reconstruct",
        images["disc_png"],
        "-o",
        tmp_path / "m.ply",
        "--model",
        models["sphere"],
        "--resolution",
        32,
        "--base-resolution",
        4,
    )
    assert "between 8 and --resolution" in assert_error(disn(*args), 2)
    assert not (tmp_path / "m.ply").exists()
    assert disn(*args, "--octree-bound", "lipschitz").returncode == 0


# ----------------------------------------------------------------------------------- no torch


def test_ply_from_an_alpha_image_skips_the_slow_imports(models, images, tmp_path):
    """Start-up budget: trimesh (~0.4 s to import) is for GLB only, scipy.ndimage (~0.16 s) for
    masks estimated without alpha, scipy.sparse (~0.1 s) for --min-part-ratio; a PLY from an
    RGBA image needs none of them."""
    out = tmp_path / "m.ply"
    code = textwrap.dedent(f"""
        import sys
        import disn_cli.app
        rc = disn_cli.app.run(['reconstruct', {str(images["rgba_png"])!r}, '-o', {str(out)!r},
                               '--model', {str(models["sphere"])!r}, '--resolution', '32', '-q'])
        assert rc == 0, rc
        print(sorted(m for m in ('trimesh', 'scipy.ndimage', 'scipy.sparse') if m in sys.modules))
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=120, env=disn_env(), cwd=REPO)
    assert proc.returncode == 0, proc.stderr.decode()
    assert proc.stdout.decode().split() == ["[]"]
    assert trimesh.load(out, process=False).is_watertight


def test_runtime_never_imports_torch(models, images, tmp_path):
    out = tmp_path / "in_process.ply"
    code = textwrap.dedent(f"""
        import sys
        import disn_cli.app, disn_cli.pipeline, disn_cli.runtime, disn_cli.mesh
        import disn_cli.octree, disn_cli.image, disn_cli.metrics, disn_cli.preview
        assert 'torch' not in sys.modules, 'torch imported'
        assert 'onnx' not in sys.modules, 'onnx imported'
        rc = disn_cli.app.run(['reconstruct', {str(images["disc_png"])!r}, '-o', {str(out)!r},
                               '--model', {str(models["sphere"])!r}, '--resolution', '32',
                               '--preview', {str(tmp_path / "p.png")!r}, '-q'])
        assert rc == 0, rc
        assert 'torch' not in sys.modules, 'torch imported by a reconstruction'
        assert 'onnx' not in sys.modules, 'onnx imported by a reconstruction'
        training_side = [m for m in sys.modules if m.split('.')[0] in ('models', 'export')]
        assert not training_side, f'the training side imported: {{training_side}}'
        print('ok')
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=120, env=disn_env(), cwd=REPO)
    assert proc.returncode == 0, proc.stderr.decode()
    assert proc.stdout.decode().strip() == "ok"
    assert load_mesh(out).is_watertight
