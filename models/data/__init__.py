"""The data set: procedural generation, import of meshes / ShapeNet, index and preview.

Modules (imports flow downwards, no cycle)::

    __main__    the command line (python -m models.data generate | index | import-meshes | import-shapenet | preview)
    generate    procedural data sets from models.shapes
    importers   external meshes and ShapeNet (+ 3D-R2N2 renderings)
    preview     contact sheets
    layout      shape folders (atomic), the split rule, the index (splits, families, symmetries, dataset .json)
    views       camera sampling, rendering and the view image files

The names below are the package's interface; docs/DATA.md describes the layout on disk.
"""

from models.data.generate import generate
from models.data.layout import (
    DATASET_VERSION,
    HELDOUT_FAMILIES,
    SHAPE_NUMBER_MOD,
    SPLIT_FRACTIONS,
    SPLIT_MODULUS,
    SPLITS,
    atomic_shape_dir,
    is_heldout_family,
    procedural_variant,
    reindex,
    shape_number,
    shape_rng,
    split_of,
    split_of_shape,
    split_of_stem,
    write_index,
    write_mesh_and_samples,
    write_shape,
)
from models.data.preview import preview
from models.data.views import (
    DEPTH_UNITS_PER_OBJECT,
    render_views,
    sample_views,
    view_camera,
    write_aux_images,
)

__all__ = [
    "DATASET_VERSION",
    "DEPTH_UNITS_PER_OBJECT",
    "HELDOUT_FAMILIES",
    "SHAPE_NUMBER_MOD",
    "SPLITS",
    "SPLIT_FRACTIONS",
    "SPLIT_MODULUS",
    "atomic_shape_dir",
    "generate",
    "is_heldout_family",
    "preview",
    "procedural_variant",
    "reindex",
    "render_views",
    "sample_views",
    "shape_number",
    "shape_rng",
    "split_of",
    "split_of_shape",
    "split_of_stem",
    "view_camera",
    "write_aux_images",
    "write_index",
    "write_mesh_and_samples",
    "write_shape",
]
