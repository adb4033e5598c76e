"""Turn symmetries of a shape: the turns about the vertical axis that map its surface onto itself.

A shape that a turn maps onto itself (a four-legged table by 180 degrees, a round lamp by any
angle) looks the same from both cameras, so no image can tell them apart: a camera network
trained to regress one of them learns their average instead, a camera turned half-way.  The
camera loss and the symmetry-aware d_2D (``models.networks.symmetric_min``) take the best
of the turns this module finds.

The candidates are the turns by multiples of ``TURN_STEP_DEG`` about +Y (``cv.UP_AXIS``)
through the object frame's origin, the area-weighted centroid of the surface
(``cv.normalization``), which any such symmetry keeps on its axis.  A turn passes when the
99th percentile of the turned surface samples' distance to the untouched ones exceeds that of
their distance to their nearest other sample (the sampling's own spacing) by at most
``SYMMETRY_TOLERANCE`` of the bounding-box diagonal; a shape's symmetries are the largest cyclic
group (C2, C3, C4, C6, C8, C12, C24) all of whose turns pass.  On the val split of ``data/v2``
the excess is at most 0.003 for the exact symmetries (tables, telephones: -0.0005-0.0028) and
0.0037 and more for near misses (a cabinet's handles, a lamp's switch): a part under about 1 %
of the surface breaks no symmetry.  Geometry only: a telephone whose screen alone tells its
front from its back counts as symmetric.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

#: The data set's record of them: {shape id: [angles]}, written with its index (models.data.layout).
SYMMETRIES_FILE = "symmetries.json"

#: Candidate turns are multiples of this angle (degrees): 0, 15, ..., 345.
TURN_STEP_DEG = 15
TURN_ANGLES_DEG = tuple(range(0, 360, TURN_STEP_DEG))
#: Largest excess of the turned samples' 99th-percentile distance, a share of the bounding-box diagonal.
SYMMETRY_TOLERANCE = 0.003
SYMMETRY_PERCENTILE = 99
#: Surface samples turned per candidate, and the smaller set that screens out clear misses first.
PROBE_POINTS = 2048
SCREEN_POINTS = 256


def turn_about_up(angle_deg: float) -> np.ndarray:
    """(3, 3) rotation by ``angle_deg`` about +Y (right-handed)."""
    a = np.deg2rad(angle_deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def turn_symmetries(surface_points: np.ndarray, tolerance: float = SYMMETRY_TOLERANCE) -> list[int]:
    """Angles (degrees, from ``TURN_ANGLES_DEG``, starting with 0) of the turns about +Y that map
    a surface onto itself: the largest cyclic group of candidates whose every turn passes the
    test (a symmetry's multiples are symmetries too, so a lone small turn that a nearly round
    shape passes is not one).  surface_points: (S, 3) samples of the surface in the object
    frame, S >= 16; deterministic (a strided subset of them is turned)."""
    points = np.asarray(surface_points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 16:
        raise ValueError(f"surface points must be (S >= 16, 3), got {points.shape}")
    tree = cKDTree(points)
    probe = points[:: max(1, len(points) // PROBE_POINTS)][:PROBE_POINTS]
    spacing = np.percentile(tree.query(probe, k=2)[0][:, 1], SYMMETRY_PERCENTILE)  # the probe is in the tree
    limit = spacing + tolerance * float(np.linalg.norm(points.max(0) - points.min(0)))
    screen = probe[:: max(1, len(probe) // SCREEN_POINTS)]
    passed = {0}
    for angle in TURN_ANGLES_DEG[1:]:
        turn = turn_about_up(angle)
        # a clear miss shows on a few points: most candidates of an asymmetric shape stop here
        if np.percentile(tree.query(screen @ turn.T)[0], SYMMETRY_PERCENTILE) > 2.0 * limit:
            continue
        if np.percentile(tree.query(probe @ turn.T)[0], SYMMETRY_PERCENTILE) <= limit:
            passed.add(angle)
    for step in TURN_ANGLES_DEG[1:]:  # smallest step first: the largest group
        if 360 % step == 0 and all(a in passed for a in range(0, 360, step)):
            return list(range(0, 360, step))
    return [0]


def symmetry_mask(angles_deg: list[int]) -> np.ndarray:
    """(len(TURN_ANGLES_DEG),) bool: which candidate turns are symmetries."""
    return np.isin(np.array(TURN_ANGLES_DEG), np.asarray(angles_deg, dtype=int))


def candidate_turns() -> np.ndarray:
    """(len(TURN_ANGLES_DEG), 3, 3) float32 rotations of the candidate turns, in order."""
    return np.stack([turn_about_up(a) for a in TURN_ANGLES_DEG]).astype(np.float32)


def shape_symmetries(root: Path, shape_ids: list[str], known: dict[str, list[int]]) -> dict[str, list[int]]:
    """{shape id: angles} for ``shape_ids`` of the data set at ``root``: the entries of ``known``
    as they are, the others found from their ``eval.npz`` surface samples (a folder without one
    gets no entry, and the data set serves it the identity alone)."""
    found = {}
    for sid in shape_ids:
        targets = Path(root) / sid / "eval.npz"
        if sid in known:
            found[sid] = list(known[sid])
        elif targets.exists():
            with np.load(targets) as arrays:
                found[sid] = turn_symmetries(arrays["surface_points"])
    return found
