"""A view of a data set without some freeform grammars in training: for ablations of the data.

    python scripts/drop_grammars.py data/v2 data/v2_noshell --grammars shell_cutouts

Writes OUT with a link to each of DATA's category folders, copies of its families.json,
symmetries.json and dataset.json, and a splits.json whose train and val lists leave out every
shape whose family (families.json: the freeform grammar's name, e.g. ``shell_cutouts``) is one
of ``--grammars``; test and heldout are DATA's, so scores stay comparable. Nothing is copied or
regenerated: the shapes are DATA's own folders.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

_COPIED = ("families.json", "symmetries.json", "dataset.json")


def drop(data: Path, out: Path, grammars: set[str]) -> dict[str, tuple[int, int]]:
    """Write the view; returns each split's (before, after) shape counts."""
    families = json.loads((data / "families.json").read_text())
    unknown = grammars - set(families.values())
    if unknown:
        raise SystemExit(f"no shape of {data} has the family {', '.join(sorted(unknown))}")
    splits = json.loads((data / "splits.json").read_text())
    dropped = {shape for shape, family in families.items() if family in grammars}
    kept = {
        name: [s for s in ids if s not in dropped] if name in ("train", "val") else ids for name, ids in splits.items()
    }
    out.mkdir(parents=True, exist_ok=True)
    for folder in sorted(p for p in data.iterdir() if p.is_dir()):
        link = out / folder.name
        if link.is_symlink():
            link.unlink()
        link.symlink_to(folder.resolve(), target_is_directory=True)
    for name in _COPIED:
        if (data / name).exists():
            shutil.copyfile(data / name, out / name)
    (out / "splits.json").write_text(json.dumps(kept))
    return {name: (len(splits[name]), len(kept[name])) for name in splits}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data", type=Path, help="a data set folder (python -m models.data generate)")
    parser.add_argument("out", type=Path, help="the view to write (links, not copies)")
    parser.add_argument("--grammars", nargs="+", required=True, help="freeform grammars to leave out")
    args = parser.parse_args(argv)
    if not (args.data / "splits.json").exists():
        raise SystemExit(f"{args.data} has no splits.json: not a data set folder")
    counts = drop(args.data, args.out, set(args.grammars))
    print(", ".join(f"{name} {before} -> {after}" for name, (before, after) in counts.items()))


if __name__ == "__main__":
    sys.exit(main())
