"""The category registry: names, ShapeNet synsets, builders and :func:`make_shape`.

A new category is one module with ``build(rng, assembly) -> variant`` plus one line in
``GENERATORS`` (and its synset in ``SYNSET_IDS``).
"""

from __future__ import annotations

import zlib
from collections.abc import Callable

import numpy as np
import trimesh

from models.shapes import (
    airplane,
    bench,
    cabinet,
    car,
    chair,
    display,
    freeform,
    lamp,
    loudspeaker,
    rifle,
    sofa,
    table,
    telephone,
    watercraft,
)
from models.shapes.builder import Assembly

CATEGORIES: tuple[str, ...] = (
    "airplane",
    "bench",
    "cabinet",
    "car",
    "chair",
    "display",
    "freeform",
    "lamp",
    "loudspeaker",
    "rifle",
    "sofa",
    "table",
    "telephone",
    "watercraft",
)

#: Categories without a canonical frame (their front, hence the yaw of a camera, is arbitrary):
#: the camera network is not trained on them; the SDF network, given the true camera, is.
CATEGORY_FREE: tuple[str, ...] = ("freeform",)
#: The object categories: ShapeNet's 13 (3D-R2N2 set).
OBJECT_CATEGORIES: tuple[str, ...] = tuple(c for c in CATEGORIES if c not in CATEGORY_FREE)


#: ShapeNet Core synset (WordNet offset) of each category, as in 3D-R2N2's 13-class split; "freeform"
#: is no ShapeNet category and its id is its name (not 8 digits, so no ShapeNet folder matches it).
SYNSET_IDS: dict[str, str] = {
    "airplane": "02691156",
    "bench": "02828884",
    "cabinet": "02933112",
    "car": "02958343",
    "chair": "03001627",
    "display": "03211117",
    "freeform": "freeform",
    "lamp": "03636649",
    "loudspeaker": "03691459",
    "rifle": "04090263",
    "sofa": "04256520",
    "table": "04379243",
    "telephone": "04401088",
    "watercraft": "04530566",
}


def shape_rng(category: str, seed: int) -> np.random.Generator:
    entropy = [zlib.crc32(category.encode("utf-8")), int(seed) % (1 << 64)]
    return np.random.default_rng(np.random.SeedSequence(entropy))


def make_shape(category: str, seed: int, extended: bool | None = None) -> trimesh.Trimesh:
    """One random watertight, coloured, normalised object of `category`, fixed by `seed`.

    The mesh is in the aligned frame (+Y up, front towards +X), normalised with
    :func:`disn_cli.conventions.normalize_vertices`, with uint8 RGBA ``visual.face_colors``;
    ``metadata`` holds category, synset id, seed and the family variant that was drawn.
    ``extended``: draw from the category's extended generator (new sub-types), if it has one;
    None: for seeds >= ``FIRST_EXTENDED_SEED``.
    """
    gen: Callable[[np.random.Generator, Assembly], str] | None = GENERATORS.get(category)
    if gen is None:
        raise ValueError(f"unknown category {category!r}; expected one of {CATEGORIES}")
    if seed >= FIRST_EXTENDED_SEED if extended is None else extended:
        gen = EXTENDED_GENERATORS.get(category, gen)
    assembly = Assembly()
    variant = gen(shape_rng(category, seed), assembly)
    mesh = assembly.build()
    mesh.metadata.update(
        {
            "category": category,
            "synset_id": SYNSET_IDS[category],
            "seed": int(seed),
            "variant": variant,
        }
    )
    return mesh


GENERATORS: dict[str, Callable[[np.random.Generator, Assembly], str]] = {
    "airplane": airplane.build,
    "bench": bench.build,
    "cabinet": cabinet.build,
    "car": car.build,
    "chair": chair.build,
    "display": display.build,
    "freeform": freeform.build,
    "lamp": lamp.build,
    "loudspeaker": loudspeaker.build,
    "rifle": rifle.build,
    "sofa": sofa.build,
    "table": table.build,
    "telephone": telephone.build,
    "watercraft": watercraft.build,
}

#: Seeds from which a category's extended generator is used: the shapes of lower seeds never
#: change (data sets of seeds 0-199 stay valid).
FIRST_EXTENDED_SEED = 200

#: Generators that add sub-types to a category (drawn now and then, else the category's own
#: generator), for seeds >= FIRST_EXTENDED_SEED.
EXTENDED_GENERATORS: dict[str, Callable[[np.random.Generator, Assembly], str]] = {
    "bench": bench.build_extended,
    "chair": chair.build_extended,
    "lamp": lamp.build_extended,
    "table": table.build_extended,
}
