"""scripts/compare_results.py: the paired difference of two models on one draw, with its standard error."""

import json
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "compare_results.py"


def _results(path: Path, heldout_iou: list[float], shapes: list[str]) -> Path:
    """A results.json of evaluate_suite's layout: heldout rows with the given IoU (F@2 = IoU / 100)."""
    rows = [
        {"shape": s, "view": "views/01.png", "est": {"indep": {"iou_pct": v, "f2_pct": v / 100}}}
        for s, v in zip(shapes, heldout_iou, strict=True)
    ]
    path.write_text(json.dumps({"synthetic": {"rows": {"heldout": rows}}}))
    return path


def _run(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True, timeout=60)


def test_paired_difference_and_its_standard_error(tmp_path):
    shapes = ["chair/chair_00001", "table/table_00002", "lamp/lamp_00003", "sofa/sofa_00004"]
    base = _results(tmp_path / "base.json", [10.0, 20.0, 30.0, 40.0], shapes)
    # differences +1, +3, -1, +1: mean +1, sample sd sqrt(8/3), SE sqrt(8/3)/2
    candidate = _results(tmp_path / "cand.json", [11.0, 23.0, 29.0, 41.0], shapes)
    done = _run(base, candidate)
    assert done.returncode == 0, done.stderr
    iou_row = next(line for line in done.stdout.splitlines() if "| heldout |" in line and "IoU" in line)
    cells = [c.strip() for c in iou_row.strip("|").split("|")]
    assert cells[2] == "4"
    assert float(cells[4]) == 25.0 and float(cells[5]) == 26.0
    assert float(cells[6]) == 1.0
    assert math.isclose(float(cells[7]), math.sqrt(8 / 3) / 2, abs_tol=1e-3)


def test_rows_pair_by_shape_not_by_order(tmp_path):
    shapes = ["a/a_0", "b/b_0", "c/c_0"]
    base = _results(tmp_path / "base.json", [10.0, 20.0, 30.0], shapes)
    candidate = _results(tmp_path / "cand.json", [30.0, 20.0, 10.0], shapes[::-1])  # same scores, reversed rows
    done = _run(base, candidate)
    assert done.returncode == 0, done.stderr
    iou_row = next(line for line in done.stdout.splitlines() if "IoU" in line and "heldout" in line)
    assert "+0.000" in iou_row
    assert iou_row.endswith("| 0.000 | - |")  # no spread, so no ratio to it


def test_different_draws_and_bad_files_are_refused_in_one_line(tmp_path):
    base = _results(tmp_path / "base.json", [10.0, 20.0], ["a/a_0", "b/b_0"])
    other = _results(tmp_path / "other.json", [10.0, 20.0], ["c/c_0", "d/d_0"])
    not_json = tmp_path / "notes.md"
    not_json.write_text("# not a result\n")
    for args in ((base, other), (base, not_json), (base, tmp_path / "missing.json")):
        done = _run(*args)
        assert done.returncode != 0
        assert "Traceback" not in done.stderr
        assert len(done.stderr.strip().splitlines()) == 1, done.stderr
