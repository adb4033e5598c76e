"""Contact sheet of a data set: one row per category folder, one view of its first shapes."""

from __future__ import annotations

from pathlib import Path

from PIL import Image, ImageDraw


def preview(root: Path, output: Path, per_category: int = 6, view: int = 0, columns: int | None = None) -> None:
    """Contact sheet: per category, view ``view`` of its first ``per_category`` shapes, in rows of
    ``columns`` tiles (default: all of a category in one row); the category name on its first row."""
    columns = columns or per_category
    rows = []
    for category_dir in sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")):
        tiles = []
        shapes = sorted(p for p in category_dir.iterdir() if not p.name.startswith("."))
        for shape_dir in shapes[:per_category]:
            f = shape_dir / "views" / f"{view:02d}.png"
            if f.exists():
                im = Image.open(f).convert("RGBA")
                bg = Image.new("RGBA", im.size, (255, 255, 255, 255))
                tiles.append(Image.alpha_composite(bg, im).convert("RGB"))
        for start in range(0, len(tiles), columns):
            rows.append((category_dir.name if start == 0 else "", tiles[start : start + columns]))
    if not rows:
        raise SystemExit(f"{root}: no rendered shapes found")
    tile = rows[0][1][0].size[0]
    label_w = 110
    sheet = Image.new("RGB", (label_w + tile * columns, tile * len(rows)), "white")
    draw = ImageDraw.Draw(sheet)
    for r, (name, tiles) in enumerate(rows):
        draw.text((5, r * tile + tile // 2), name, fill="black")
        for c, im in enumerate(tiles):
            sheet.paste(im, (label_w + c * tile, r * tile))
    sheet.save(output)
