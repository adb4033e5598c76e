"""The one place that defines frames, units, normalisation, SDF sign and the camera model.

numpy only; imported by the CLI (``disn_cli``) and by the training side (``models``, ``export``);
depends on nothing else in the project.  Every other module refers to these names instead of
restating a number.

Object frame ("aligned frame", as ShapeNet Core v1 and 3D-R2N2)
    Right-handed, +Y up.  Within a category the object faces +X: azimuth 0 in the 3D-R2N2
    camera model looks at the object from +X.  Units are those of the normalised mesh below.

Normalisation (the paper's rule)
    centre = area-weighted mean of the surface (the exact mean of uniformly sampled surface
    points, computed from triangle centroids and areas, so it needs no sampling);
    scale  = 1 / max distance of a vertex to that centre.
    A normalised mesh lies inside the unit sphere and touches it.

Signed distance
    Euclidean distance to the surface in normalised units (unit-sphere radius = 1), negative
    inside, positive outside.  The SDF network regresses ``SDF_SCALE * sdf`` (DISN's code: x10).

Camera frame and projection
    Camera coordinates are x right, y down, z forward (OpenCV).  ``RT`` (3, 4) maps object-frame
    points to camera coordinates, ``K`` (3, 3) maps them to pixels with u to the right and v down,
    pixel centres at integer + 0.5 (so the image centre of a W px image is W / 2).
"""

from __future__ import annotations

import numpy as np

#: Bumped when any definition here changes meaning; stored in every exported model.
CONVENTIONS_VERSION = "1"

#: Up axis of the object frame.
UP_AXIS = np.array([0.0, 1.0, 0.0])

#: Side of a square training image in pixels (3D-R2N2 renderings).
IMAGE_SIZE_PX = 137
#: The paper's own "more variation" rendering size.
IMAGE_SIZE_HARD_PX = 224

#: 3D-R2N2 / Blender: 35 mm lens on a 32 mm sensor -> focal length = 35/32 x width in px.
FOCAL_OVER_WIDTH = 35.0 / 32.0
#: Camera distance from the origin for distance ratio 1 (3D-R2N2's renderer).
CAMERA_DISTANCE_UNIT = 1.75

#: SDF training target and network output are this many times the metric SDF (DISN code).
SDF_SCALE = 10.0
#: Samples closer to the surface than this (metric units) get loss weight SDF_NEAR_WEIGHT.
SDF_NEAR_DELTA = 0.01
SDF_NEAR_WEIGHT = 4.0
SDF_FAR_WEIGHT = 1.0

#: The renderer (and so the camera) sees the normalised object scaled by this factor: ShapeNet v1
#: models, which 3D-R2N2 rendered, have a bounding-box diagonal of 1, i.e. a radius of about 0.5.
#: The view frame ("world") is ``VIEW_SCALE * p + shift`` for an object-frame point p.
VIEW_SCALE = 0.5

#: Half side of the reconstruction cube [-R, R]^3 in object units (the unit sphere plus margin).
#: Objects are always reconstructed in their own frame, whatever the shift of the view.
GRID_HALF_EXTENT = 1.05

#: Background colour the models are trained on (RGB, 0..1): white, like product photos and
#: 3D-R2N2 renderings composited on white.
BACKGROUND_RGB = (1.0, 1.0, 1.0)

#: View regimes of the paper's render set (degrees, ratios and shift in object units).
VIEW_REGIMES = {
    "easy": {"elevation_deg": (20.0, 30.0), "distance_ratio": (0.65, 1.0), "shift": 0.0},
    "hard": {"elevation_deg": (0.0, 45.0), "distance_ratio": (0.6, 1.0), "shift": 0.2},
}


def focal_px(image_size_px: int) -> float:
    """Focal length in pixels of the fixed intrinsics for a square image of that side."""
    return FOCAL_OVER_WIDTH * image_size_px


def intrinsics(image_size_px: int = IMAGE_SIZE_PX) -> np.ndarray:
    """(3, 3) float64 K of the fixed camera: focal 35/32 x width, principal point at the centre."""
    f = focal_px(image_size_px)
    c = image_size_px / 2.0
    return np.array([[f, 0.0, c], [0.0, f, c], [0.0, 0.0, 1.0]])


def normalization(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and scale that normalise a mesh into the unit sphere.

    vertices: (V, 3) float, any frame already rotated into the aligned frame; faces: (F, 3) int.
    Returns (centre (3,), scale) such that ``(vertices - centre) * scale`` is normalised.
    """
    v = np.asarray(vertices, dtype=np.float64)
    tri = v[np.asarray(faces)]
    areas = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    total = areas.sum()
    if not np.isfinite(total) or total <= 0:
        raise ValueError("mesh has no surface area")
    centre = (tri.mean(axis=1) * areas[:, None]).sum(axis=0) / total
    radius = np.linalg.norm(v[np.unique(faces)] - centre, axis=1).max()
    return centre, 1.0 / radius


def normalize_vertices(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(V, 3) vertices mapped into the unit sphere by :func:`normalization`."""
    centre, scale = normalization(vertices, faces)
    return (np.asarray(vertices, dtype=np.float64) - centre) * scale


def grid_axis(resolution: int) -> np.ndarray:
    """(resolution,) float64 coordinates of grid nodes along each axis of the reconstruction cube.

    THE grid-to-object mapping: node i sits at ``-R + 2R i / (resolution - 1)`` with
    R = GRID_HALF_EXTENT, the same on x, y and z; a grid array is indexed [ix, iy, iz].
    """
    return np.linspace(-GRID_HALF_EXTENT, GRID_HALF_EXTENT, resolution)


def grid_spacing(resolution: int) -> float:
    """Distance between neighbouring grid nodes in object units."""
    return 2.0 * GRID_HALF_EXTENT / (resolution - 1)


def grid_to_object(index: np.ndarray, resolution: int) -> np.ndarray:
    """(N, 3) integer or fractional grid indices [ix, iy, iz] -> (N, 3) object-frame points."""
    return -GRID_HALF_EXTENT + np.asarray(index, dtype=np.float64) * grid_spacing(resolution)
