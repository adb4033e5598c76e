"""The part collector every category builds into: coloured additions and cuts, booleaned into one
watertight, coloured, normalised mesh; and the random draws the builders share."""

from __future__ import annotations

from collections.abc import Sequence

import manifold3d as m3d
import numpy as np
import trimesh

from disn_cli.conventions import normalize_vertices
from models.shapes.materials import RGB, clip_rgb
from models.shapes.primitives import Manifold, transformed


class Assembly:
    """Ordered list of coloured additions and cuts, booleaned into one coloured mesh."""

    def __init__(self) -> None:
        self.ops: list[tuple[str, Manifold, RGB]] = []
        #: Keep only the largest connected solid: for generators whose random layouts can leave
        #: a part floating (cut free, or placed over a gap), so that the result is one body.
        self.largest_body_only = False

    def add(self, m: Manifold, rgb: RGB) -> None:
        self.ops.append(("add", m, clip_rgb(rgb)))

    def cut(self, m: Manifold, rgb: RGB) -> None:
        self.ops.append(("cut", m, clip_rgb(rgb)))

    def add_all(self, parts: Sequence[tuple[Manifold, RGB]], R: np.ndarray | None = None, t=(0, 0, 0)):
        for m, rgb in parts:
            self.add(transformed(m, R, t), rgb)

    def manifold(self) -> tuple[Manifold, dict[int, RGB]]:
        colour: dict[int, RGB] = {}
        current: Manifold | None = None
        pending: list[Manifold] = []
        for kind, m, rgb in self.ops:
            if m.is_empty():
                continue
            o = m.as_original()
            colour[o.original_id()] = rgb
            if kind == "add":
                pending.append(o)
            else:
                base = ([current] if current is not None else []) + pending
                current = Manifold.batch_boolean(base, m3d.OpType.Add) - o
                pending = []
        base = ([current] if current is not None else []) + pending
        man = Manifold.batch_boolean(base, m3d.OpType.Add)
        pieces = man.decompose()
        if len(pieces) > 1:  # drop zero-volume slivers that coplanar contacts can leave
            keep = [p for p in pieces if p.volume() > 1e-7]
            if self.largest_body_only and len(keep) > 1:
                keep = [max(keep, key=lambda piece: piece.volume())]
            if len(keep) < len(pieces):
                man = Manifold.batch_boolean(keep, m3d.OpType.Add)
        return man, colour

    def build(self) -> trimesh.Trimesh:
        man, colour = self.manifold()
        mg = man.to_mesh64()
        tri = np.asarray(mg.tri_verts, dtype=np.int64).reshape(-1, 3)
        verts = np.asarray(mg.vert_properties, dtype=np.float64)[:, :3]
        if len(tri) == 0:
            raise RuntimeError("shape construction produced an empty mesh")
        used, inverse = np.unique(tri, return_inverse=True)
        faces = inverse.reshape(-1, 3)
        verts = verts[used]
        cols = np.empty((len(faces), 4), dtype=np.uint8)
        cols[:] = (128, 128, 128, 255)
        run_index = np.asarray(mg.run_index, dtype=np.int64) // 3
        for k, oid in enumerate(np.asarray(mg.run_original_id, dtype=np.int64)):
            rgb = colour.get(int(oid), (128, 128, 128))
            cols[run_index[k] : run_index[k + 1], :3] = rgb
        verts = normalize_vertices(verts, faces)
        mesh = trimesh.Trimesh(verts, faces, process=False)
        mesh.visual.face_colors = cols
        return mesh


def uniform(rng, a: float, b: float) -> float:
    return float(rng.uniform(a, b))


def pick(rng, options: Sequence, p: Sequence[float] | None = None):
    if p is not None:
        p = np.asarray(p, dtype=np.float64)
        p = p / p.sum()
    return options[int(rng.choice(len(options), p=p))]


def sometimes(rng, assembly: Assembly, share: float, builders: Sequence, otherwise) -> str:
    """An extension tier's draw: with probability ``share`` one of ``builders`` (uniformly), else
    ``otherwise`` (the tier below); each is ``build(rng, assembly) -> variant``.  Keeps only the
    largest body, since a lower tier's builder on another random stream can leave a sliver."""
    assembly.largest_body_only = True
    if rng.random() < share:
        return pick(rng, builders)(rng, assembly)
    return otherwise(rng, assembly)
