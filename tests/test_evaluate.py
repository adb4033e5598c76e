"""The evaluation: view and shape selection, the independent scorer on analytic cases, and the
suite end to end on a tiny generated set with the shipped model."""

from __future__ import annotations

import json
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import trimesh

from disn_cli import metrics
from models import evaluate, evaluate_suite, scoring
from models.evaluate_real import SHARED

ROOT = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------------------------------
# selection


def test_views_all_and_parse():
    assert evaluate.select_views(12, "all", 0, "chair/chair_00009") == list(range(12))
    assert evaluate.select_views(3, "5", 0, "chair/chair_00009") == [0, 1, 2]
    assert evaluate.parse_views("all") is None and evaluate.parse_views("2") == 2
    with pytest.raises(ValueError):
        evaluate.parse_views("0")
    assert "view seed 7" in evaluate.views_label("2", 7) and evaluate.views_label("all", 0) == "all views"


def test_views_seeded():
    a = evaluate.select_views(24, "2", 0, "chair/chair_00009")
    assert a == evaluate.select_views(24, "2", 0, "chair/chair_00009")  # same seed, same views
    assert len(a) == 2 and len(set(a)) == 2 and a == sorted(a)
    draws = {tuple(evaluate.select_views(24, "2", s, "chair/chair_00009")) for s in range(20)}
    assert len(draws) > 10  # the seed changes the draw
    per_shape = {tuple(evaluate.select_views(24, "2", 0, f"chair/chair_{i:05d}")) for i in range(20)}
    assert len(per_shape) > 10  # and so does the shape


def test_views_uniform():
    """Every view is drawn about equally often (not view 00, the near-front one, always)."""
    count, n, shapes = 12, 2, 6000
    hits = Counter()
    for i in range(shapes):
        hits.update(evaluate.select_views(count, str(n), 0, f"table/table_{i:05d}"))
    expected = shapes * n / count
    freq = np.array([hits[v] for v in range(count)])
    # binomial sd ~ sqrt(1000 * 11 / 12) ~ 30; 5 sd
    assert np.all(np.abs(freq - expected) < 5 * np.sqrt(expected)), freq


def test_select_shapes_spread_and_seeded():
    ids = [f"{c}/{c}_{i:05d}" for c in ("chair", "lamp", "car") for i in range(10)]
    a = evaluate.select_shapes(ids, 7, 0)
    assert a == evaluate.select_shapes(ids, 7, 0) and len(a) == 7 == len(set(a))
    assert Counter(s.split("/")[0] for s in a) == {"car": 3, "chair": 2, "lamp": 2}
    assert evaluate.select_shapes(ids, 0, 0) == ids
    assert evaluate.select_shapes(ids, 7, 1) != a


def test_fixed_selection_takes_an_earlier_runs_shapes(tmp_path):
    present = [f"chair/chair_{i:05d}" for i in range(10)]
    suite = tmp_path / "results.json"
    suite.write_text(json.dumps({"synthetic": {"shape_ids": {"test": ["chair/chair_00009", "chair/chair_00003"]}}}))
    assert evaluate.fixed_selection(suite, "test", present, tmp_path) == ["chair/chair_00009", "chair/chair_00003"]
    with pytest.raises(SystemExit, match="no shape ids for split 'heldout'"):
        evaluate.fixed_selection(suite, "heldout", present, tmp_path)
    with pytest.raises(SystemExit, match="1 of the test shapes are not in"):
        evaluate.fixed_selection(suite, "test", present[:5], tmp_path)
    with pytest.raises(SystemExit, match="cannot read"):
        evaluate.fixed_selection(tmp_path / "absent.json", "test", present, tmp_path)


# ---------------------------------------------------------------------------------------------
# camera errors


def test_symmetric_d2d_takes_the_nearest_turned_copy_of_the_true_camera():
    """A camera turned half-way round the object: plain d_2D is large; for a shape symmetric
    under that turn the symmetry-aware d_2D is 0, for one that is not it stays the plain one."""
    from types import SimpleNamespace

    from disn_cli import conventions as cv
    from models.symmetry import turn_about_up

    rng = np.random.default_rng(0)
    points = rng.uniform(-0.4, 0.4, (256, 3))
    K = np.asarray(cv.intrinsics(137), np.float64)
    RT_gt = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 2.5]])
    RT_turned = np.concatenate([RT_gt[:, :3] @ turn_about_up(180), RT_gt[:, 3:]], axis=1)
    framing = SimpleNamespace(scale=1.0, offset_px=(0.0, 0.0))
    plain = evaluate.d2d_original(points, K, RT_turned, framing, K, RT_gt)
    assert plain > 5.0
    assert evaluate.d2d_symmetric(points, K, RT_turned, framing, K, RT_gt, [0, 180]) == pytest.approx(0, abs=1e-9)
    assert evaluate.d2d_symmetric(points, K, RT_turned, framing, K, RT_gt, [0, 90, 180, 270]) == pytest.approx(
        0, abs=1e-9
    )
    assert evaluate.d2d_symmetric(points, K, RT_turned, framing, K, RT_gt, [0]) == pytest.approx(plain)
    assert evaluate.d2d_symmetric(points, K, RT_gt, framing, K, RT_gt, [0, 180]) == pytest.approx(0, abs=1e-9)


# ---------------------------------------------------------------------------------------------
# the independent scorer


def _l_shape() -> trimesh.Trimesh:
    """A mesh without yaw symmetry: a box with a post at one corner."""
    base = trimesh.creation.box(extents=(1.0, 0.2, 0.5))
    post = trimesh.creation.box(extents=(0.15, 0.8, 0.15))
    post.apply_translation((0.42, 0.5, 0.17))
    return trimesh.util.concatenate([base, post])


def test_score_self():
    m = _l_shape()
    s = scoring.score(m.vertices, m.faces, m.vertices, m.faces)
    assert s["iou_pct"] == pytest.approx(100.0)
    assert s["chamfer_x100"] == pytest.approx(0.0, abs=1e-9)
    assert s["f1_pct"] == 1.0 and s["f2_pct"] == 1.0
    assert s["yaw_turns"] == 0 and s["extent_ratio"] == pytest.approx([1, 1, 1])


def test_score_shift_and_scale_removed():
    m = _l_shape()
    moved = m.vertices * 1.37 + np.array([0.3, -0.2, 0.1])
    s = scoring.score(moved, m.faces, m.vertices, m.faces)
    assert s["iou_pct"] == pytest.approx(100.0)
    assert s["chamfer_x100"] == pytest.approx(0.0, abs=1e-9)
    assert s["f1_pct"] == 1.0 and s["f2_pct"] == 1.0
    assert s["extent_ratio"] == pytest.approx([1.37] * 3)  # the size bias is still reported
    # the paper's metrics (shared frame) do see the change
    paper = evaluate.paper_scores(moved, m.faces, m.vertices, m.faces, emd=False)
    assert paper["iou_pct"] < 60


@pytest.mark.parametrize("turns", [1, 2, 3])
def test_score_yaw_turn_found(turns):
    m = _l_shape()
    turned = m.vertices @ scoring.yaw_rotation(turns).T
    s = scoring.score(turned, m.faces, m.vertices, m.faces)
    assert s["yaw_turns"] == turns
    assert s["iou_pct"] == pytest.approx(100.0) and s["f1_pct"] == pytest.approx(1.0)
    assert s["extent_ratio"] == pytest.approx([1, 1, 1])
    fixed = scoring.score(turned, m.faces, m.vertices, m.faces, yaw=False)
    assert fixed["iou_pct"] < 90 and fixed["yaw_turns"] == 0


def test_score_different_shapes_and_points():
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    sphere = trimesh.creation.icosphere(subdivisions=4)
    s = scoring.score(sphere.vertices, sphere.faces, box.vertices, box.faces)
    # sphere of diameter 1 in the unit cube: volume ratio pi / 6
    assert s["iou_pct"] == pytest.approx(100 * np.pi / 6, abs=2.0)
    assert 0 < s["f2_pct"] < 1 and s["chamfer_x100"] > 1
    p = scoring.score_points(box.vertices, box.faces, box.sample(20000, seed=1) * 3.0)
    assert p["f2_pct"] > 0.99 and p["extent_ratio"] == pytest.approx([1 / 3] * 3, rel=1e-2)


def test_recall_by_thickness_finds_a_missing_thin_plate():
    """A 2 %-thick plate under a cube: the plate's faces fall in the thinnest bin (with their
    share of the area); a prediction without the plate recalls the bulk but not the plate."""
    plate = trimesh.creation.box(extents=(1.0, 0.02, 1.0))
    cube = trimesh.creation.box(extents=(0.3, 0.3, 0.3))
    cube.apply_translation((0.0, 0.5, 0.0))
    gt = trimesh.util.concatenate([plate, cube])
    points, face_ids = metrics.sample_surface_with_faces(gt.vertices, gt.faces, 2000, 0)
    thickness = scoring.local_thickness(gt.vertices, gt.faces, points, face_ids)
    on_plate_faces = np.abs(np.abs(points[:, 1]) - 0.01) < 1e-9
    assert np.allclose(thickness[on_plate_faces], 0.02, atol=1e-5)
    assert np.allclose(thickness[points[:, 1] > 0.3], 0.3, atol=1e-5)
    self_score = scoring.score(gt.vertices, gt.faces, gt.vertices, gt.faces)["thickness_recall"]
    assert self_score["<3%"]["recall"] == 1.0 and self_score[">=15%"]["recall"] == 1.0
    assert self_score["<3%"]["share"] == pytest.approx(2.0 / 2.62, abs=0.03) and self_score["3-6%"]["recall"] is None
    # the same bounding box, the plate gone but for its four corners
    corners = [trimesh.creation.box(extents=(0.05, 0.02, 0.05)) for _ in range(4)]
    for c, (x, z) in zip(corners, [(-0.475, -0.475), (-0.475, 0.475), (0.475, -0.475), (0.475, 0.475)]):
        c.apply_translation((x, 0.0, z))
    pred = trimesh.util.concatenate([cube, *corners])
    missing = scoring.score(pred.vertices, pred.faces, gt.vertices, gt.faces)["thickness_recall"]
    assert missing["<3%"]["recall"] < 0.1 and missing[">=15%"]["recall"] > 0.5


def test_occupancy_winding_number_soup():
    """Winding number: inside of a closed mesh either way round, and of a soup with a small hole."""
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    q = np.array([[0.0, 0.0, 0.0], [0.7, 0.0, 0.0]])
    assert scoring.occupancy(box.vertices, box.faces, q).tolist() == [True, False]
    assert scoring.occupancy(box.vertices, box.faces[:, ::-1], q).tolist() == [True, False]
    assert scoring.occupancy(box.vertices, box.faces[1:], q).tolist() == [True, False]


# ---------------------------------------------------------------------------------------------
# the suite end to end


@pytest.fixture(scope="module")
def tiny_set(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny") / "set"
    command = [sys.executable, "-m", "models.data", "generate", "--out", str(out), "--per-category", "1"]
    command += ["--views", "2", "--size", "137", "--regime", "easy", "--seed", "9", "--categories", "chair"]
    command += ["--no-aux", "--jobs", "1"]
    subprocess.run(command, check=True, cwd=ROOT, capture_output=True)
    return out


def test_suite_end_to_end(tiny_set, tmp_path):
    out = tmp_path / "suite"
    parts = ["synthetic", "calibration"] + (["car"] if SHARED.is_dir() else [])
    argv = ["--data", str(tiny_set), "--out", str(out), "--resolution", "32", "--parts", *parts]
    argv += ["--shapes", "4", "--levels", "0", "-0.005", "--car-views", "1", "--no-emd"]
    assert evaluate_suite.main(argv) == 0
    result = json.loads((out / "results.json").read_text())
    synthetic = result["synthetic"]
    rows = [r for split in synthetic["rows"].values() for r in split]
    assert len(rows) == 2  # one chair, both of its views ("2": a draw of 2 from 2)
    assert synthetic["meta"]["view_selection"].startswith("2 views per shape")
    for r in rows:
        for label in ("est", "gt"):
            s = r[label]
            assert s is None or 0 <= s["indep"]["iou_pct"] <= 100
        assert r["family"].startswith("chair:") and r["d2d_px"] >= 0
        # generate records the shapes' turn symmetries, so every synthetic view has the symmetry-aware figure
        assert 0 <= r["d2d_sym_px"] <= r["d2d_px"] + 1e-9
    split = "heldout" if synthetic["shape_ids"]["heldout"] else "test"
    assert "thin mean" in synthetic["independent"][split]
    assert list(result["calibration"]["levels"]) == ["0.0", "-0.005"] or not result["calibration"]["levels"]
    text = (out / "results.md").read_text()
    assert "in-family (test) vs held-out families" in text
    assert "symmetry-aware d_2D px" in text
    # the same views' camera errors recomputed from the camera network alone match the suite's
    script = ROOT / "scripts" / "draw_camera_errors.py"
    argv = [
        "--results",
        str(out / "results.json"),
        "--model",
        str(ROOT / "disn_cli" / "weights"),
        "--data",
        str(tiny_set),
    ]
    printed = subprocess.run([sys.executable, str(script), *argv], check=True, capture_output=True, text=True).stdout
    assert "first model's d_2D within 0.000 px of the file's" in printed
    mean_row = next(line for line in printed.splitlines() if line.startswith("| mean | 2 |"))
    plain, aware = (float(x) for x in mean_row.split("|")[3].split("/"))
    assert aware <= plain + 1e-9 and plain == pytest.approx(np.mean([r["d2d_px"] for r in rows]), abs=0.01)
    if "car" in parts:
        car = result["car"]["summary"]
        assert car["n"] == 1 and car["mask_fraction_gt_min"] > 0.99
        assert "Car views" in text


def test_evaluate_cli_views_all(tiny_set, tmp_path):
    out = tmp_path / "ev"
    argv = ["--data", str(tiny_set), "--split", "test", "--split", "heldout", "--views", "all", "--resolution", "32"]
    argv += ["--cameras", "gt", "--out", str(out), "--no-emd"]
    assert evaluate.main(argv) == 0
    result = json.loads((out / "results.json").read_text())
    assert result["meta"]["view_selection"] == "all views"
    assert sum(len(v) for v in result["rows"].values()) == 2
    assert all(r["est"] == "skipped" for v in result["rows"].values() for r in v)
    assert evaluate.main(["--data", str(tiny_set), "--views", "none", "--out", str(out)]) == 2


def test_evaluate_min_part_ratio_keeps_one_part(tiny_set, tmp_path):
    """--min-part-ratio 1 is the CLI's post-processing keeping only the largest part: every
    scored mesh has one part, and the option is recorded with the results."""
    out = tmp_path / "ev"
    argv = ["--data", str(tiny_set), "--split", "all", "--views", "all", "--resolution", "48"]
    argv += ["--cameras", "gt", "--out", str(out), "--no-emd", "--min-part-ratio", "1"]
    assert evaluate.main(argv) == 0
    result = json.loads((out / "results.json").read_text())
    assert result["meta"]["min_part_ratio"] == 1.0
    scored = [r["gt"] for v in result["rows"].values() for r in v if isinstance(r["gt"], dict)]
    assert scored and all(s["parts"] == 1 for s in scored)
    assert result["independent"]["all"]["mean"]["gt"]["parts_median"] == 1.0
    assert evaluate.main(argv[:-2] + ["--min-part-ratio", "1.5", "--out", str(tmp_path / "bad")]) != 0


def test_real_meshes_folder_of_another_view_count_is_refused(tmp_path):
    """An import resumes on the shapes present, so a --real-data folder rendered with 3 views
    must not be scored as a 12-view draw: the check names both counts."""
    from models.evaluate_real import check_view_count

    for name, count in (("cube_1", 3), ("sofa_2", 3)):
        shape = tmp_path / "real" / name
        shape.mkdir(parents=True)
        (shape / "views.json").write_text(json.dumps({"views": [{} for _ in range(count)]}))
    check_view_count(tmp_path, 3)
    with pytest.raises(ValueError, match=r"rendered with \[3\] views, not 12"):
        check_view_count(tmp_path, 12)
    with pytest.raises(ValueError, match=r"\[\] views"):
        check_view_count(tmp_path / "empty", 3)
    assert evaluate_suite.build_parser().parse_args(["--out", "x"]).real_views == 3
