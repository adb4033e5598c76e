"""scripts/drop_grammars.py: a data set view without some freeform grammars in train and val."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "drop_grammars.py"


def _data_set(root: Path) -> Path:
    """A data set index of two categories (the shape folders empty: the script only links them)."""
    families = {
        "chair/chair_00000": "four_leg",
        "freeform/freeform_00000": "shell_cutouts",
        "freeform/freeform_00001": "frame_panels",
        "freeform/freeform_00002": "shell_cutouts",
        "freeform/freeform_00003": "shell_cutouts",
    }
    splits = {
        "train": ["chair/chair_00000", "freeform/freeform_00000", "freeform/freeform_00001"],
        "val": ["freeform/freeform_00002"],
        "test": ["freeform/freeform_00003"],
        "heldout": [],
    }
    for shape in families:
        (root / shape).mkdir(parents=True)
    (root / "families.json").write_text(json.dumps(families))
    (root / "splits.json").write_text(json.dumps(splits))
    (root / "dataset.json").write_text("{}")
    return root


def _run(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True, timeout=60)


def test_drops_the_grammar_from_train_and_val_only(tmp_path):
    data, out = _data_set(tmp_path / "data"), tmp_path / "view"
    proc = _run(data, out, "--grammars", "shell_cutouts")
    assert proc.returncode == 0, proc.stderr
    splits = json.loads((out / "splits.json").read_text())
    assert splits["train"] == ["chair/chair_00000", "freeform/freeform_00001"]
    assert splits["val"] == []
    assert splits["test"] == ["freeform/freeform_00003"]  # scores stay comparable
    assert (out / "freeform").is_symlink() and (out / "freeform" / "freeform_00000").is_dir()
    assert json.loads((out / "families.json").read_text()) == json.loads((data / "families.json").read_text())
    assert "train 3 -> 2" in proc.stdout
    assert _run(data, out, "--grammars", "shell_cutouts").returncode == 0  # rewriting the view works


def test_unknown_grammar_is_a_one_line_error(tmp_path):
    data = _data_set(tmp_path / "data")
    proc = _run(data, tmp_path / "view", "--grammars", "shell_cutout")
    assert proc.returncode != 0 and "Traceback" not in proc.stderr
    assert proc.stderr.strip() == f"no shape of {data} has the family shell_cutout"
    assert not (tmp_path / "view").exists()
