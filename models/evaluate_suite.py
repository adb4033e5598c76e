"""The full yardstick of a model in one command: docs/EVALUATION.md describes the protocol.

    python -m models.evaluate_suite --model disn_cli/weights --data data/v2 --out docs/eval/NAME

Parts (``--parts``, default all; each writes ``OUT/<part>.json``, and the report is rebuilt from
every part file present, so parts may run in separate processes and ``--parts report`` merges):

  synthetic    the test (in-family) and heldout (held-out families) splits of DATA side by side,
               estimated and ground-truth camera, per category, per family, thin-category mean;
  calibration  the validation split at several iso levels (``--levels``, estimated camera): the
               median extent ratio per axis and the scores per level, for the size bias;
  real         the 14 third-party meshes of ../shared/data/meshes rendered by the project
               renderer (imported once into ``--real-data``), estimated and ground-truth camera;
  car          the 24 real 3D-R2N2 views of the car in ../shared/data/camera_convention.

Writes OUT/results.md and OUT/results.json (the parts' results, keyed by part).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from disn_cli.cli_options import MIN_PART_RATIO
from disn_cli.runtime import Model
from models import evaluate
from models.evaluate_real import CAR_DIR, SHARED, car_markdown, evaluate_car_views, import_real_meshes

PARTS = ("synthetic", "calibration", "real", "car")
DEFAULT_LEVELS = (0.0, -0.002, -0.005, -0.01)


def _eval_args(args, **overrides) -> argparse.Namespace:
    """An argument namespace of models.evaluate from the suite's arguments."""
    base = evaluate.build_parser().parse_args(["--data", str(args.data)])
    base.model = args.model
    base.views = args.views
    base.view_seed = args.view_seed
    base.shape_seed = args.shape_seed
    base.shape_ids = args.shape_ids
    base.resolution = args.resolution
    base.min_part_ratio = args.min_part_ratio
    base.threads = args.threads
    base.no_emd = args.no_emd
    base.out = None
    for k, v in overrides.items():
        setattr(base, k, v)
    return base


def _selection_label(meta: dict) -> str:
    if meta.get("shape_ids_from"):
        return f"the shapes of {meta['shape_ids_from']}"
    return f"seeded selection, shape seed {meta['shape_seed']}, from the shapes present when each split ran"


def object_categories() -> list[str]:
    """The procedural object categories (the category-free "freeform" shapes left out)."""
    from models.shapes import OBJECT_CATEGORIES

    return list(OBJECT_CATEGORIES)


def run_synthetic(args) -> dict:
    categories = args.categories or object_categories()
    ns = _eval_args(args, split=list(args.splits), shapes=args.shapes, categories=categories)
    return evaluate.run(ns)


def merge_synthetic(old: dict, new: dict) -> dict:
    """``new`` plus the splits of ``old`` that ``new`` did not evaluate (parts run separately,
    e.g. ``--splits heldout`` then ``--splits test``); each split keeps the meta of its run."""
    runs = {s: new["meta"] for s in new["rows"]}
    for split in old.get("rows", {}):
        if split in new["rows"]:
            continue
        for key in ("independent", "summary", "shape_ids", "rows"):
            new[key][split] = old[key][split]
        runs[split] = old.get("meta_by_split", {}).get(split, old["meta"])
    order = [s for s in ("test", "heldout", "val", "train", "all") if s in new["rows"]]
    order += [s for s in new["rows"] if s not in order]
    for key in ("independent", "summary", "shape_ids", "rows"):
        new[key] = {s: new[key][s] for s in order}
    new["meta_by_split"] = {s: runs[s] for s in order}
    new["meta"] = {**new["meta"], "splits": order, "shapes_per_split": {s: len(new["shape_ids"][s]) for s in order}}
    return new


def run_calibration(args) -> dict:
    per_level = {}
    for level in args.levels:
        ns = _eval_args(
            args,
            split=["val"],
            shapes=args.calibration_shapes,
            shape_ids=None,  # the synthetic part's selection is not the calibration's
            views=args.calibration_views,
            level=level,
            cameras=["est"],
            categories=args.categories or object_categories(),
        )
        per_level[str(level)] = evaluate.run(ns)
    table = {}
    for level, r in per_level.items():
        groups = r["independent"].get("val", {})
        if "mean" in groups:
            table[level] = {"val": groups["mean"]["est"], "val_thin": groups.get("thin mean", {}).get("est")}
    return {"levels": table, "runs": per_level}


def run_real(args) -> dict:
    import_real_meshes(args.shared / "meshes", args.real_data, views=args.real_views)
    ns = _eval_args(args, data=args.real_data, split=["all"], shapes=0, shape_ids=None, by_shape=True, yaw_align=True)
    return evaluate.run(ns)


def run_car(args) -> dict:
    model = Model(args.model, threads=args.threads, spinning=False)  # other processes share the cores
    return evaluate_car_views(
        model, args.shared / CAR_DIR, args.resolution, limit=args.car_views, min_part_ratio=args.min_part_ratio
    )


def _ext(values) -> str:
    return " / ".join(f"{x:.3f}" for x in values) if values else "-"


def report(out: Path, meta: dict) -> str:
    """results.md and results.json from the part files in ``out``."""
    parts = {p: json.loads((out / f"{p}.json").read_text()) for p in PARTS if (out / f"{p}.json").exists()}
    lines = [f"# Evaluation suite: model {meta.get('model_version')} ({meta.get('model')})", ""]
    lines += [
        "Protocol: docs/EVALUATION.md. Independent scorer: each mesh normalised by its own bounding box, best of "
        "four yaw turns, IoU at 64^3 by winding number, Chamfer x100 (mean distance), F-score at 1 / 2 % of "
        "the diagonal; a view without surface scores 0.",
        "",
    ]
    if "synthetic" in parts:
        s = parts["synthetic"]
        m = s["meta"]
        lines += [
            f"## Procedural data ({m['data']}; {m['view_selection']}; {m['resolution']}^3; framing {m['framing']}; "
            f"min part ratio {m.get('min_part_ratio', 0.0):g}; "
            f"paper's EMD {'on' if m.get('paper_emd', True) else 'off'})",
            "",
            *[f"`{c}`" for k, c in meta.get("commands", {}).items() if k.startswith("synthetic")],
            "",
            f"Shapes per split: {m['shapes_per_split']} ({_selection_label(m)}; index: {m['index']}; ids in "
            "results.json).",
            "",
        ]
        text = evaluate.markdown_independent(
            s["independent"], "Independent scorer, in-family (test) vs held-out families"
        )
        lines += [text]
        for split, summary in s["summary"].items():
            lines.append(evaluate.markdown(summary, f"Paper's metrics, {split} split (shared object frame)"))
    if "calibration" in parts:
        c = parts["calibration"]
        first = next(iter(c["runs"].values()))["meta"]
        lines += [
            "## Iso-level calibration on the validation split (estimated camera)",
            "",
            f"`{meta.get('commands', {}).get('calibration', '')}`",
            "",
            f"{first['shapes_per_split']['val']} validation shapes, {first['view_selection']}, "
            f"{first['resolution']}^3.",
            "",
            "| level | extent ratio x / y / z (median) | IoU % | F@2% | Chamfer x100 | paper IoU % | thin: extent "
            "x / y / z | thin IoU % |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for level, e in c["levels"].items():
            v, t = e["val"], e["val_thin"] or {"extent_median": None, "iou_pct": float("nan")}
            lines.append(
                f"| {level} | {_ext(v['extent_median'])} | {v['iou_pct']:.1f} | {v['f2']:.3f} | "
                f"{v['chamfer_x100']:.2f} | {v['paper_iou_pct']:.1f} | {_ext(t['extent_median'])} | "
                f"{t['iou_pct']:.1f} |"
            )
        lines.append("")
    if "real" in parts:
        r = parts["real"]
        lines += [
            "## Real meshes (14, project renderer)",
            "",
            f"`{meta.get('commands', {}).get('real', '')}`",
            "",
            f"{r['meta']['view_selection']}; the paper's metrics with the ground truth in its best quarter "
            "turn (`--yaw-align`); camera d_2D is not meaningful (no canonical front).",
            "",
            evaluate.markdown_independent(r["independent"], "Independent scorer, per mesh"),
            evaluate.markdown(r["summary"]["all"], "Paper's metrics, per mesh (ground truth in its best quarter turn)"),
        ]
    if "car" in parts:
        lines += [
            "## Real 3D-R2N2 views of one ShapeNet car (24)",
            "",
            f"`{meta.get('commands', {}).get('car', '')}`",
            "",
            car_markdown(parts["car"], "Car views: camera and reconstruction against model.xyz"),
        ]
    text = "\n".join(lines) + "\n"
    (out / "results.md").write_text(text)
    (out / "results.json").write_text(json.dumps({"meta": meta, **parts}, indent=1))
    return text


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m models.evaluate_suite", description=__doc__.split("\n")[0])
    parser.add_argument("--model", type=Path, default=None, help="exported model folder (default: the shipped one)")
    parser.add_argument("--data", type=Path, default=Path("data/v2"), help="procedural data set")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--parts", nargs="+", default=list(PARTS), choices=[*PARTS, "report"])
    parser.add_argument("--splits", nargs="+", default=["test", "heldout"])
    parser.add_argument(
        "--categories", nargs="+", default=None, help="procedural categories (default: all but freeform)"
    )
    parser.add_argument("--shapes", type=int, default=40, help="shapes per split (seeded, spread over categories)")
    parser.add_argument("--views", default="2", help="'all' or N views per shape (seeded uniform draw)")
    parser.add_argument("--view-seed", type=int, default=0)
    parser.add_argument("--shape-seed", type=int, default=0)
    parser.add_argument(
        "--shape-ids", type=Path, default=None, help="the synthetic shapes of an earlier results.json (no --shapes)"
    )
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--levels", type=float, nargs="+", default=list(DEFAULT_LEVELS))
    parser.add_argument(
        "--min-part-ratio",
        type=float,
        default=MIN_PART_RATIO,
        help="the CLI's --min-part-ratio for every mesh (and default)",
    )
    parser.add_argument("--calibration-shapes", type=int, default=26)
    parser.add_argument("--calibration-views", default="1")
    parser.add_argument("--shared", type=Path, default=SHARED, help="the third-party data folder")
    parser.add_argument("--real-data", type=Path, default=Path("data/real_meshes"), help="where the real meshes go")
    parser.add_argument(
        "--real-views",
        type=int,
        default=3,
        help="views rendered per real mesh (one --real-data folder per count; --views draws from them)",
    )
    parser.add_argument("--car-views", type=int, default=0, help="only the first N car views (0: all 24)")
    parser.add_argument("--threads", type=int, default=0)
    parser.add_argument("--no-emd", action="store_true", help="skip the paper's exact EMD (the slowest metric)")
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    runners = {"synthetic": run_synthetic, "calibration": run_calibration, "real": run_real, "car": run_car}
    command = "python -m models.evaluate_suite " + " ".join(sys.argv[1:] if argv is None else argv)
    meta_path = args.out / "meta.json"
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {"commands": {}}
    model = Model(args.model)
    meta.update(
        model=str(args.model or "disn_cli/weights"),
        model_version=model.manifest.get("model_version"),
        training_steps=model.manifest.get("training_steps"),
    )
    for part in args.parts:
        if part == "report":
            continue
        if part in ("real", "car") and not args.shared.is_dir():
            print(f"{args.shared}: absent, part {part} skipped", file=sys.stderr)
            continue
        t = time.perf_counter()
        result = runners[part](args)
        if part == "synthetic" and (args.out / "synthetic.json").exists():
            result = merge_synthetic(json.loads((args.out / "synthetic.json").read_text()), result)
        (args.out / f"{part}.json").write_text(json.dumps(result, indent=1))
        if meta_path.exists():  # another process may have run other parts meanwhile
            meta = {**json.loads(meta_path.read_text()), **{k: v for k, v in meta.items() if k.startswith("model")}}
        key = part if part != "synthetic" else "synthetic " + " ".join(args.splits)
        meta.setdefault("commands", {})[key] = command
        meta.setdefault("seconds", {})[part] = round(time.perf_counter() - t, 1)
        meta_path.write_text(json.dumps(meta, indent=1))
    print(report(args.out, meta))
    return 0


if __name__ == "__main__":
    sys.exit(main())
