"""Interpolate one network's weights between two checkpoints of the same run's lineage.

    python scripts/interpolate_weights.py START.pt TUNED.pt --alpha 0.5 --out runs/soup/checkpoint.pt

Writes TUNED's checkpoint with ``(1 - alpha) * START + alpha * TUNED`` for every floating-point
tensor of the chosen network's state (``--net sdf`` or ``pose``; integer tensors such as BatchNorm
step counters are TUNED's), without optimiser state, and records both sources and alpha under
``"interpolation"``. Meaningful only when TUNED was trained from START (a continuation or a
fine-tune: weight-space interpolation, as in WiSE-FT, Wortsman et al., CVPR 2022), so the two
share a basin; the result is exported and scored like any checkpoint.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from models.train import load_checkpoint, save_checkpoint  # noqa: E402


def interpolate(start: dict, tuned: dict, alpha: float) -> dict:
    """State dict ``(1 - alpha) * start + alpha * tuned`` (floating tensors; others from tuned)."""
    if start.keys() != tuned.keys():
        unshared = sorted(set(start) ^ set(tuned))[:3]
        raise SystemExit(f"the two networks differ in their tensors (e.g. {', '.join(unshared)})")
    out = {}
    for name, t in tuned.items():
        s = start[name]
        if s.shape != t.shape:
            raise SystemExit(f"tensor {name} has shape {tuple(s.shape)} in START and {tuple(t.shape)} in TUNED")
        out[name] = torch.lerp(s, t, alpha) if t.is_floating_point() else t.clone()
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("start", type=Path, help="checkpoint the tuned network was trained from")
    ap.add_argument("tuned", type=Path, help="checkpoint after further training")
    ap.add_argument("--alpha", type=float, default=0.5, help="weight of TUNED, 0..1 (default 0.5)")
    ap.add_argument("--net", choices=("sdf", "pose"), default="sdf")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    if not 0.0 <= args.alpha <= 1.0:
        raise SystemExit(f"--alpha must be within 0..1, got {args.alpha}")
    key = f"{args.net}_state"
    start, tuned = load_checkpoint(args.start), load_checkpoint(args.tuned)
    for path, ckpt in ((args.start, start), (args.tuned, tuned)):
        if ckpt.get(key) is None:
            raise SystemExit(f"{path} holds no {args.net} network")
    out = dict(tuned)
    out[key] = interpolate(start[key], tuned[key], args.alpha)
    out["opt_sdf" if args.net == "sdf" else "opt_pose"] = None
    out["interpolation"] = {"start": str(args.start), "tuned": str(args.tuned), "alpha": args.alpha, "net": args.net}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    save_checkpoint(out, args.out)
    print(f"{args.out}: {args.net} network = {1 - args.alpha:g} x {args.start} + {args.alpha:g} x {args.tuned}")


if __name__ == "__main__":
    main()
