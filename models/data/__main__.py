"""The data set's command line: generate, index, import-meshes, import-shapenet, preview.

Commands::

    python -m models.data generate --out DIR --per-category N --views V --size 137 --regime easy --seed S
    python -m models.data index DIR          (re)write splits.json / families.json / symmetries.json / dataset.json
    python -m models.data import-meshes MESH_DIR --out DIR --category chair --views V
    python -m models.data import-shapenet SHAPENET_DIR --renderings R2N2_DIR --out DIR
    python -m models.data preview DIR -o sheet.png
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from disn_cli import conventions as cv
from models.data import importers
from models.data.generate import generate
from models.data.layout import reindex
from models.data.preview import preview


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m models.data", description="The data set: generation, index, import, preview."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    g = sub.add_parser("generate", help="generate or resume a procedural data set")
    g.add_argument("--out", type=Path, required=True)
    g.add_argument("--per-category", type=int, default=20)
    g.add_argument("--views", type=int, default=24)
    g.add_argument("--size", type=int, default=cv.IMAGE_SIZE_PX, help="image side in px")
    g.add_argument("--regime", choices=sorted(cv.VIEW_REGIMES), default="easy")
    g.add_argument("--seed", type=int, default=0, help="first shape seed")
    g.add_argument("--categories", nargs="*", default=None)
    g.add_argument("--jobs", type=int, default=2)
    g.add_argument(
        "--worker-threads",
        type=int,
        default=None,
        help="native-library threads per worker (default: cores / jobs, at least 1; 0: each library's default)",
    )
    g.add_argument("--scheme", choices=["bands", "gaussian"], default="bands")
    g.add_argument("--no-aux", action="store_true", help="skip depth/normal/albedo images")
    x = sub.add_parser("index", help="rewrite a data set folder's index (splits, families, symmetries, dataset)")
    x.add_argument("root", type=Path)
    p = sub.add_parser("preview", help="contact sheet PNG of a data set")
    p.add_argument("root", type=Path)
    p.add_argument("-o", "--output", type=Path, required=True)
    p.add_argument("--per-category", type=int, default=6)
    p.add_argument("--view", type=int, default=0, help="which view of each shape")
    p.add_argument("--columns", type=int, default=None, help="tiles per row (default: --per-category)")
    importers.add_commands(sub)
    args = parser.parse_args(argv)
    if args.command == "generate":
        meta = generate(
            args.out,
            args.per_category,
            args.views,
            args.size,
            args.regime,
            args.seed,
            args.categories,
            args.jobs,
            args.scheme,
            not args.no_aux,
            args.worker_threads,
        )
        print(json.dumps(meta["counts"]), f"in {meta['generation_seconds_last_run']} s")
    elif args.command == "index":
        try:
            meta = reindex(args.root)
        except FileNotFoundError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        print(json.dumps(meta["counts"]))
    elif args.command == "preview":
        preview(args.root, args.output, args.per_category, args.view, args.columns)
        print(args.output)
    else:
        return importers.run_command(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
