"""Procedural ShapeNet-like shapes: 13 parametric families mirroring ShapeNet Core (3D-R2N2 set).

``make_shape(category, seed)`` builds one object from primitives (boxes, cylinders, cones,
spheres, tori, extrusions, revolutions, lofts and swept tubes), unions them with manifold3d, and
returns a single watertight, coloured ``trimesh.Trimesh`` in the aligned frame of
:mod:`disn_cli.conventions`: +Y up, the object's front towards +X, normalised into the unit sphere
(max vertex radius exactly 1, area-weighted surface centroid at the origin).

Every part carries a material colour; parts are made "originals" in manifold3d before the
boolean so that each output triangle knows the part it came from (``MeshGL.run_original_id``),
which gives exact per-face colours through unions and cuts.  Cut faces (grooves, recesses, holes)
take the colour of their cutter.

Shapes are built in nominal units where the object spans about 2 (radius about 1), so the
nominal sizes below are close to the normalised ones: thin parts are >= ~0.018 thick nominally,
so they stay >= ~0.01 thick after normalisation and survive a 256^3 grid over [-1.05, 1.05]^3.

Everything is reproducible from (category, seed): the random stream is
``numpy.random.default_rng(SeedSequence([crc32(category), seed mod 2**64]))``.

Modules: ``primitives`` (solids), ``materials`` (colours), ``builder`` (the coloured part
collector :class:`~models.shapes.builder.Assembly`), ``parts`` (part builders shared by several
categories), one module per category with ``build(rng, assembly) -> variant``, and ``registry``
(``CATEGORIES``, ``OBJECT_CATEGORIES``, ``CATEGORY_FREE``, ``SYNSET_IDS``, ``GENERATORS``,
``make_shape``).
"""

from models.shapes.registry import (
    CATEGORIES,
    CATEGORY_FREE,
    GENERATORS,
    OBJECT_CATEGORIES,
    SYNSET_IDS,
    make_shape,
    shape_rng,
)

__all__ = ["CATEGORIES", "CATEGORY_FREE", "GENERATORS", "OBJECT_CATEGORIES", "SYNSET_IDS", "make_shape", "shape_rng"]
