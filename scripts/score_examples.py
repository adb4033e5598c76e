"""Score a model on the bundled examples as a user checks a reconstruction.

    python scripts/score_examples.py --model disn_cli/weights [--resolution 128] [--examples chair.png ...]

Each example goes through ``disn reconstruct IMAGE -o MESH --resolution R --json`` (the CLI's
defaults otherwise: estimated camera, re-crop) and ``disn evaluate MESH examples/NAME_gt.ply``.
Prints a Markdown table: CD x1000, IoU %, F@5 % (of the reconstruction cube), the silhouette IoU
(the mesh projected through its own estimated camera against the input's foreground in the
137 px model image, as tests/test_shipped_model.py measures it) and the mesh's connected parts.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import trimesh
from skimage.draw import polygon

from disn_cli import camera, image
from disn_cli import conventions as cv
from disn_cli.cli_options import FOREGROUND_RATIO

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ("chair.png", "table.png", "airplane.png", "lamp.png", "sofa.jpg")


def _cli(*args: str) -> dict:
    proc = subprocess.run([sys.executable, "-m", "disn_cli", *args], cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or [f"exit {proc.returncode}"])[-1]
        raise SystemExit(f"disn {args[0]} failed: {last}")
    return json.loads(proc.stdout)


def silhouette_iou(
    mesh: trimesh.Trimesh, K: np.ndarray, RT: np.ndarray, image_path: Path, size_px: int = cv.IMAGE_SIZE_PX
) -> float:
    """IoU of the mesh's projection (K 3x3, RT 3x4, model-image pixels) with the input's
    foreground re-cropped to the CLI's default foreground ratio, both size_px x size_px."""
    uv = camera.project(np.asarray(mesh.vertices), K, RT) - 0.5  # pixel centres at .5
    covered = np.zeros((size_px, size_px), bool)
    for tri in uv[np.asarray(mesh.faces)]:
        rr, cc = polygon(tri[:, 1], tri[:, 0], shape=covered.shape)
        covered[rr, cc] = True
    loaded = image.load_image(image_path)
    _, model_mask, _ = image.prepare_model_input(loaded, image.foreground_mask(loaded), FOREGROUND_RATIO, size_px)
    foreground = model_mask > 0.5
    return float((covered & foreground).sum() / (covered | foreground).sum())


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python scripts/score_examples.py")
    parser.add_argument("--model", default=None, help="model folder (default: the shipped model)")
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--examples", nargs="+", default=list(EXAMPLES), help="file names in examples/")
    args = parser.parse_args(argv)
    model = ["--model", args.model] if args.model else []
    print("| example | CD x1000 | IoU % | F@5% | silhouette | parts |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.examples:
            path, stem = ROOT / "examples" / name, Path(name).stem
            out = Path(tmp) / f"{stem}.ply"
            record = _cli(
                "reconstruct", str(path), "-o", str(out), "--resolution", str(args.resolution), "--json", *model
            )
            mesh = trimesh.load(out, force="mesh")
            scores = _cli("evaluate", str(out), str(ROOT / "examples" / f"{stem}_gt.ply"))
            sil = silhouette_iou(mesh, np.array(record["camera"]["K"]), np.array(record["camera"]["RT"]), path)
            parts = len(mesh.split(only_watertight=False))
            print(
                f"| {stem} | {scores['cd_x1000']:.1f} | {scores['iou_pct']:.1f} | "
                f"{scores['fscore']['5']:.3f} | {sil:.2f} | {parts} |"
            )


if __name__ == "__main__":
    main()
