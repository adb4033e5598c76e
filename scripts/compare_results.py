"""Paired difference between two models scored on the same draw, and how far the draw resolves it.

    python scripts/compare_results.py BASE/results.json CANDIDATE/results.json [--camera est]

Both files are ``models.evaluate_suite`` results (a suite, a wider draw or a 12-view real-mesh run)
of the same shapes and views. For every split present in both (``synthetic``: ``test`` and
``heldout``; ``real``: ``all``) it pairs the rows by (shape, view) and prints, for the independent
scorer's volume IoU (%) and F@2 % (fraction), both means, the candidate's mean difference, the
standard error of that difference over the paired rows (sample standard deviation / sqrt(n)) and
the difference in standard errors. Views of one shape are not independent, so the standard error
is a lower bound on the draw's noise; a difference under about two of them is not resolved.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

# (part, split) pairs a suite result can hold, in report order.
PARTS_SPLITS = (("synthetic", "test"), ("synthetic", "heldout"), ("real", "all"))
METRICS = (("iou_pct", "IoU %"), ("f2_pct", "F@2 %"))


def load_rows(path: Path, camera: str) -> dict[tuple[str, str], dict[tuple[str, str], dict]]:
    """``{(part, split): {(shape, view): independent scores}}`` of one results file."""
    try:
        result = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise SystemExit(f"{path}: not a readable results.json ({error.__class__.__name__})") from None
    out = {}
    for part, split in PARTS_SPLITS:
        rows = (result.get(part) or {}).get("rows", {}).get(split) if isinstance(result, dict) else None
        if not rows:
            continue
        try:
            out[(part, split)] = {(r["shape"], r["view"]): r[camera]["indep"] for r in rows}
        except (KeyError, TypeError):
            raise SystemExit(f"{path}: {part} rows without {camera} independent scores") from None
    if not out:
        raise SystemExit(f"{path}: no suite rows (expected models.evaluate_suite's results.json)")
    return out


def paired(base: dict, candidate: dict, metric: str) -> tuple[int, float, float, float, float]:
    """(n, base mean, candidate mean, mean difference, its standard error) over shared keys."""
    keys = sorted(set(base) & set(candidate))
    diffs = [candidate[k][metric] - base[k][metric] for k in keys]
    n = len(diffs)
    mean_diff = sum(diffs) / n
    spread = math.sqrt(sum((d - mean_diff) ** 2 for d in diffs) / (n - 1)) if n > 1 else float("nan")
    return (
        n,
        sum(base[k][metric] for k in keys) / n,
        sum(candidate[k][metric] for k in keys) / n,
        mean_diff,
        spread / math.sqrt(n),
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("base", type=Path, help="the reference model's results.json")
    parser.add_argument("candidate", type=Path, help="the candidate's results.json on the same draw")
    parser.add_argument("--camera", choices=("est", "gt"), default="est", help="which camera's rows")
    args = parser.parse_args(argv)
    base, candidate = load_rows(args.base, args.camera), load_rows(args.candidate, args.camera)
    print(f"{args.candidate} against {args.base}, {args.camera} camera")
    print("| part | split | rows paired | metric | base | candidate | difference | paired SE | difference / SE |")
    print("|---|---|---|---|---|---|---|---|---|")
    shared = 0
    for key in PARTS_SPLITS:
        if key not in base or key not in candidate:
            continue
        unpaired = len(set(base[key]) ^ set(candidate[key]))
        if len(set(base[key]) & set(candidate[key])) < 2:
            continue
        shared += 1
        for metric, label in METRICS:
            n, b, c, d, se = paired(base[key], candidate[key], metric)
            # identical rows (the ground-truth camera's of two models with one SDF network) have no spread
            ratio = f"{d / se:+.2f}" if se > 0 else "-"
            print(f"| {key[0]} | {key[1]} | {n} | {label} | {b:.3f} | {c:.3f} | {d:+.3f} | {se:.3f} | {ratio} |")
        if unpaired:
            print(f"({key[0]}/{key[1]}: {unpaired} rows in only one file, left out)")
    if not shared:
        raise SystemExit("the two files share no split with two or more paired rows (not the same draw)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
