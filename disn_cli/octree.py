"""Coarse-to-fine (octree) evaluation of a signed distance field on the reconstruction grid.

The reconstruction evaluates an SDF network f over a regular grid and runs marching cubes on the
result.  Most of the grid is far from the surface; this module evaluates the network only where
the surface can be and fills the rest from coarser samples, so that marching cubes produces the
same mesh as on the dense grid for a fraction of the evaluations.

Grid layout (one convention, shared with :func:`evaluate_dense`)
    ``resolution`` counts CELLS per axis.  The grid has ``resolution + 1`` NODES per axis (DISN's
    257^3 for 256), at ``conventions.grid_axis(resolution + 1)`` on x, y and z, and arrays are
    indexed ``[ix, iy, iz]``.  With cell counts, halving nests exactly: node i of the grid with c
    cells is node 2i of the grid with 2c cells, so every coarse sample is reused as a fine node.
    Use :func:`grid_nodes` to go from a resolution to the node count that ``conventions`` takes,
    e.g. ``conventions.grid_to_object(marching_cubes_vertices, grid_nodes(resolution))``.

Levels
    The coarsest grid has ``resolution / 2**k`` cells for the largest k that keeps that an integer
    no smaller than ``base_resolution`` (see :func:`level_resolutions`); 256 with base 32 gives
    32 -> 64 -> 128 -> 256 cells (33, 65, 129, 257 nodes).  The coarsest grid is evaluated densely.

Refinement rule
    Let g = f - level.  A cell with edge h is subdivided when

        min over its 8 corners |g|  <=  L * (sqrt(3) / 2) * h,

    or when its corners disagree in sign; but not when its corners share a sign and the balls
    of radii |g| / L around the two ends of one of its diagonals cover it (the test of "Child
    certification" below; a far corner lets a near one pass).  L bounds how steep g can be
    inside the cell:

    * ``bound="lipschitz"``: L = ``safety_factor`` (default 1.5), one global Lipschitz bound.
      Every point of a cell is within half the cell diagonal, sqrt(3)/2 h, of one of its
      corners, so for a field whose Lipschitz constant is at most L a cell that fails the test
      cannot contain a point with g = 0.  The test asks how far the surface can be, not whether
      the corners change sign: a part thinner than a coarse cell that falls between coarse
      samples (all corners outside) is still refined, which OccNet's sign-change rule (MISE)
      misses.  An exact SDF is 1-Lipschitz; a learned one is not exactly, hence the factor.
    * ``bound="local"`` (the default): L = ``safety_factor`` (default 1.0) x the slope measured
      around the cell (:func:`local_slope`: the corner gradient's norm, maximised over the
      cell's 3x3x3 neighbourhood).  For an exact SDF that slope is about 1 and the rule is the
      one above; a learned field is often much flatter near its surface (model 0.4.1:
      median |grad f| 0.07 within two fine cells of the surface, 13 % of a 257^3 grid within
      0.02 of zero), where a global bound refines a thick shell around every surface.  The
      local bound follows the field's own scale (a scaled field gives the same octree) and,
      with surface tracing below, gave meshes identical to dense on every analytic test field
      and on model 0.4.1's fields (bench/bench_octree_fields.py) for 1.3-3.4x fewer
      evaluations.
      It is measured, not proved: a part thinner than one fine cell that no sample comes near
      can be lost, nothing thicker (tests/test_octree.py, and the hypothesis test in
      tests/test_reliability.py); likewise a void thinner than one fine cell inside the solid
      can be filled (model 0.2.0's airplane field at 256 has one: a single outside node,
      sdf +0.0003, whose 26 neighbours are inside; the outer surface is unchanged).

    Only children of refined cells are candidates at the next level (an octree).  Nodes of a
    candidate cell are evaluated exactly once (coarse nodes are reused, shared nodes deduplicated).
    A node of the fine grid that lies in no refined cell is set by trilinear interpolation of the
    coarse grid: the corners of its unrefined cell share one sign, so the interpolated value has
    that sign too, the true sign of the field there.

Child certification (``prune=True``, the default)
    A refined cell's centre is evaluated first.  Each of its 8 children then has two exact
    corners at the ends of a diagonal: the centre and one coarse corner, a and b.  A field of
    slope at most L has no zero within |g_a| / L of a, nor within |g_b| / L of b; a child whose
    two exact corners share a sign and whose cube is covered by those two balls holds no zero
    (:func:`_two_balls_cover`, an exact test: equal radii need |g| > L * sqrt(5)/2 * h, a far
    corner lets the other be nearer).  It is *certified*: its other nodes are not evaluated
    (their interpolated values get that sign where they lack it) and it is not refined further.
    Only the nodes of the remaining (uncertain) children are evaluated, and only those children
    are tested for the next level.  With the local bound the finest level, after which nothing
    is refined and tracing completes any surface a tight test cuts off, is bolder: its two-ball
    test takes the slope x :data:`FINEST_COVER_FACTOR` (0.7) in place of the safety factor's 1.0,
    and it also certifies a child when both
    corners pass the equal-radii rule with ``finest_safety_factor`` (0.5) in place of L's
    factor.  A cell whose corners, evaluated for its neighbours, turn out to disagree in sign
    although it was certified (the field was steeper there than assumed) is tested for
    refinement like an uncertain one.  ``prune=False`` evaluates every node of every child
    (lipschitz bound only, for comparison).

Surface tracing (with ``prune``)
    After a level's evaluations, every node whose exact sign differs from the coarser levels'
    prediction seeds a search: each cell around it whose corners change sign while one of them
    is still interpolated gets all its corners evaluated, and the nodes that flip in turn seed
    the next round, until every cell with a sign change has exact corners.  A surface that
    leaves the refined region (the field is steeper than assumed there) is thus followed, not
    cut off, at the cost of a few evaluations where it does; the traced cells are refined at
    the next level like any other.

Guarantee (``bound="lipschitz"``, for a field that is deterministic per point and Lipschitz
<= safety_factor, in object units)
    the octree grid has the sign of the dense grid at EVERY node, and both endpoints of every edge
    along which the sign changes hold exact values (a zero on that edge lies in a chain of cells
    that all pass the test, down to a finest cell having that edge), so marching cubes returns
    the same vertices and faces as on the dense grid.  A steeper field loses that guarantee: a
    part whose |g| at all corners of a coarse cell exceeds the margin is not found (e.g. a tiny
    blob near the centre of a coarse cell), while parts that the coarse samples do see are still
    refined and traced.  Raise ``safety_factor`` (or ``base_resolution``) for such fields.

Units
    ``sdf_fn`` must return the SDF in object units (conventions: unit-sphere radius 1, negative
    inside).  With ``bound="lipschitz"`` a network output scaled by ``conventions.SDF_SCALE`` must
    be divided by it first, or the safety factor multiplied by it; otherwise the margin is ten
    times too small.  (The local bound measures the slope and needs no such care.)

Index arithmetic on the node and cell grids (linear indices, a cell's corners and children, the
cells around a node), the grid kernels (upsampling, :func:`local_slope`) and the two-ball
covering test live in :mod:`disn_cli.octree_cells`.  numpy only.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from disn_cli import conventions
from disn_cli.octree_cells import (
    _all8,
    _any8,
    _cells_around,
    _children,
    _corner_lin,
    _diagonals_cover,
    _offsets,
    _sorted_unique,
    _two_balls_cover,
    _upsample,
    local_slope,
)

#: ``sdf_fn(points)``: points (N, 3) float32 C-contiguous, object frame -> (N,) float32 SDF.
SdfFn = Callable[[np.ndarray], np.ndarray]
#: ``progress(level_index, levels, done, total)``: points done / to do at that level.
ProgressFn = Callable[[int, int, int, int], None]

#: bound="lipschitz": the margin multiplier, i.e. the largest Lipschitz constant the refinement
#: is exact for.
DEFAULT_SAFETY_FACTOR = 1.5
#: bound="local" (the default): multiplier of the slope measured around each cell.  Measured
#: (bench/bench_octree.py): the smallest that keeps every analytic test field, thin parts and a
#: sub-cell blob included, identical to dense.
LOCAL_SAFETY_FACTOR = 1.0
#: bound="local": the finest level's certification multiplier (surface tracing backs it up).
#: 0.25 saves another 12-15 % of evaluations on model 0.4.1's fields but loses whole rods
#: thinner than one fine cell that dense still samples (tests/test_reliability.py's hypothesis
#: test; evaluations: bench/bench_octree_fields.py).
FINEST_SAFETY_FACTOR = 0.5
#: bound="local": the finest level's two-ball test (:func:`_two_balls_cover`) takes the measured
#: slope x this in place of ``safety_factor`` (when that is larger; never below
#: ``finest_safety_factor``).  0.5 saves another 2 % on the table's field but loses a node of a
#: part 1.1 fine cells thick in 2 of 5000 random unions of spheres and boxes; 0.7 loses nothing
#: the equal-radii rule keeps in 10000 (1.0: 3 % more evaluations on the table).  Evaluations:
#: bench/bench_octree_fields.py; the unions: as tests/test_reliability.py's hypothesis test.
FINEST_COVER_FACTOR = 0.7
#: Cells per axis of the dense coarsest level.  16 rather than 32: with the local bound every
#: analytic test field (thin plate, rods, sub-cell sphere) comes out as dense from a base of 8
#: already, and model 0.4.1's fields as with 32, for ~25k fewer evaluations (a third of
#: the 128^3 octree's coarse work; bench/bench_octree.py).
DEFAULT_BASE_RESOLUTION = 16
#: bound="local": the smallest base.  The slope is measured on the coarsest grid first; from a
#: base of 4 cells a whole sphere three fine cells across is lost (1 of 3000 random unions of
#: spheres and boxes, at every resolution from 64 to 256), from 8 and 16 nothing.
MIN_LOCAL_BASE_RESOLUTION = 8

_HALF_DIAGONAL = math.sqrt(3.0) / 2.0
_TWO_CORNER_RADIUS = math.sqrt(5.0) / 2.0
#: Refined cells handled per vectorised step when listing fine nodes (bounds temporary memory).
_CELL_CHUNK = 1 << 16


@dataclass
class OctreeStats:
    """What one grid evaluation cost.

    evaluated_points: points passed to ``sdf_fn`` in all (each node at most once).
    dense_points: ``(resolution + 1) ** 3``, what a dense grid evaluates.
    per_level: one dict per level, coarse to fine, with
        ``level_resolution`` (cells per axis), ``nodes`` (nodes per axis), ``evaluated`` (points
        evaluated for this level), ``candidate_cells`` (cells tested for refinement),
        ``refined_cells`` (cells subdivided for the next level; 0 at the finest), ``seconds``
        (wall time of the level) and ``sdf_seconds`` (of that, time inside ``sdf_fn``).
    """

    evaluated_points: int
    dense_points: int
    per_level: list[dict] = field(default_factory=list)

    @property
    def fraction(self) -> float:
        """evaluated_points / dense_points."""
        return self.evaluated_points / self.dense_points

    @property
    def seconds(self) -> float:
        """Total wall time over all levels."""
        return float(sum(lv["seconds"] for lv in self.per_level))

    @property
    def bookkeeping_seconds(self) -> float:
        """Wall time spent outside ``sdf_fn``."""
        return float(sum(lv["seconds"] - lv["sdf_seconds"] for lv in self.per_level))


def grid_nodes(resolution: int) -> int:
    """Nodes per axis of a grid of ``resolution`` cells per axis: ``resolution + 1``.

    This is the count that ``conventions.grid_axis`` / ``grid_spacing`` / ``grid_to_object`` take.
    """
    return int(resolution) + 1


def level_resolutions(resolution: int, base_resolution: int = DEFAULT_BASE_RESOLUTION) -> list[int]:
    """Cells per axis of each level, coarse to fine, ending with ``resolution``.

    The coarsest is ``resolution / 2**k`` for the largest k keeping it an integer
    >= ``base_resolution``; e.g. (256, 32) -> [32, 64, 128, 256], (96, 32) -> [48, 96],
    (40, 32) -> [40] (dense).
    """
    resolution = int(resolution)
    base_resolution = int(base_resolution)
    if resolution < 1:
        raise ValueError(f"resolution must be >= 1 cell, got {resolution}")
    if base_resolution < 1:
        raise ValueError(f"base_resolution must be >= 1 cell, got {base_resolution}")
    levels = [resolution]
    while levels[0] % 2 == 0 and levels[0] // 2 >= base_resolution:
        levels.insert(0, levels[0] // 2)
    return levels


def refinement_margin(level_resolution: int, safety_factor: float = DEFAULT_SAFETY_FACTOR) -> float:
    """Object-unit margin for cells of a grid with ``level_resolution`` cells per axis.

    ``safety_factor * half the cell diagonal``; a cell is refined when min |sdf - level| over its
    corners is at most this.
    """
    h = 2.0 * conventions.GRID_HALF_EXTENT / level_resolution
    return safety_factor * _HALF_DIAGONAL * h


class _Evaluator:
    """Calls ``sdf_fn`` in batches on nodes of the final grid given by linear level indices."""

    def __init__(self, sdf_fn: SdfFn, resolution: int, batch_points: int, progress: ProgressFn | None, levels: int):
        self.sdf_fn = sdf_fn
        self.axis = conventions.grid_axis(grid_nodes(resolution)).astype(np.float32)
        self.batch_points = int(batch_points)
        self.progress = progress
        self.levels = levels
        self.sdf_seconds = 0.0

    def __call__(
        self, lin: np.ndarray | None, nodes: int, stride: int, level_index: int, report: bool = True, offset: int = 0
    ) -> np.ndarray:
        """(M,) int64 linear indices into a (nodes,)*3 level grid -> (M,) float32 sdf values.

        ``lin=None`` means every node in order (M = nodes**3, no index array is built).
        Level node i is final node ``i * stride``.  Progress is reported as ``offset + done`` of
        ``offset + M`` (``report=False``: not at all).
        """
        total = nodes**3 if lin is None else int(lin.size)
        out = np.empty(total, dtype=np.float32)
        progress = self.progress if report else None
        if total == 0 and progress is not None:
            progress(level_index, self.levels, offset, offset)
        for start in range(0, total, self.batch_points):
            if lin is None:
                chunk = np.arange(start, min(start + self.batch_points, total), dtype=np.int64)
            else:
                chunk = lin[start : start + self.batch_points]
            ix, rem = np.divmod(chunk, nodes * nodes)
            iy, iz = np.divmod(rem, nodes)
            pts = np.empty((chunk.size, 3), dtype=np.float32)
            pts[:, 0] = self.axis[ix * stride]
            pts[:, 1] = self.axis[iy * stride]
            pts[:, 2] = self.axis[iz * stride]
            t0 = time.perf_counter()
            values = self.sdf_fn(pts)
            self.sdf_seconds += time.perf_counter() - t0
            values = np.asarray(values, dtype=np.float32).reshape(-1)
            if values.size != chunk.size:
                raise ValueError(f"sdf_fn returned {values.size} values for {chunk.size} points")
            out[start : start + chunk.size] = values
            if progress is not None:
                progress(level_index, self.levels, offset + start + chunk.size, offset + total)
        return out


def _check_args(resolution: int, batch_points: int) -> None:
    if int(resolution) < 1:
        raise ValueError(f"resolution must be >= 1 cell, got {resolution}")
    if int(batch_points) < 1:
        raise ValueError(f"batch_points must be >= 1, got {batch_points}")


def certification_margin(level_resolution: int, safety_factor: float = DEFAULT_SAFETY_FACTOR) -> float:
    """Object-unit margin for certifying a cell of a grid with ``level_resolution`` cells per
    axis from two opposite corners: ``safety_factor * sqrt(5)/2 * h``.

    Every point of a cube of edge h is within sqrt(5)/2 h of one of two opposite corners, so when
    both of them have |sdf - level| above this margin (with one sign), the closed cell holds no
    zero of a field whose Lipschitz constant is at most ``safety_factor``.
    """
    h = 2.0 * conventions.GRID_HALF_EXTENT / level_resolution
    return safety_factor * _TWO_CORNER_RADIUS * h


def _close_surface(
    flat: np.ndarray,
    exact: np.ndarray,
    nodes: int,
    stride: int,
    level_index: int,
    evaluator: _Evaluator,
    level32: np.float32,
    seeds: np.ndarray,
    offset: int,
) -> tuple[int, np.ndarray, np.ndarray]:
    """Follow the surface out of the evaluated region: every cell next to a seed node whose
    corners change sign while some corner is not exact gets its corners evaluated, and the
    corners that then flip sign seed the next round, until no such cell is left.

    flat / exact: the level's (nodes**3,) values and exact-mask, updated in place.  seeds:
    nodes whose sign may disagree with a neighbour's unexpectedly (exact nodes whose sign
    differs from the coarser levels' prediction, nodes a certification gave a sign).  Returns (points
    evaluated, the cells that were completed, every node that flipped: the seeds and the
    later rounds' seeds).  Progress continues from ``offset`` points.
    """
    corner_off = _offsets(nodes, (0, 1))
    n_evaluated = 0
    completed = []
    flipped = [seeds]
    while seeds.size:
        cells_lin = _cells_around(seeds, nodes)
        corners = _corner_lin(cells_lin, nodes - 1, 1)[:, None] + corner_off[None, :]
        inside = flat[corners] < level32
        mixed = _any8(inside) & ~_all8(inside) & ~_all8(exact[corners])
        if not mixed.any():
            break
        todo = corners[mixed].reshape(-1)
        todo = _sorted_unique(todo[~exact[todo]], flat.size)
        completed.append(cells_lin[mixed])
        before = flat[todo] < level32
        flat[todo] = evaluator(todo, nodes, stride, level_index, offset=offset + n_evaluated)
        exact[todo] = True
        n_evaluated += int(todo.size)
        seeds = todo[before != (flat[todo] < level32)]
        flipped.append(seeds)
    done = np.concatenate(completed) if completed else np.empty(0, dtype=np.int64)
    return n_evaluated, done, np.concatenate(flipped)


class _Certification(NamedTuple):
    """What :func:`_certify_children` found for one level's children of refined cells."""

    need: np.ndarray  # (nodes**3,) bool: nodes of uncertain children still to evaluate
    uncertain: np.ndarray | None  # the uncertain children (cells of this level); None unless wanted
    signed: list[np.ndarray]  # interpolated nodes given the sign of a certified child
    n_certified: int


def _certified_sides(
    g_centre: np.ndarray, g_corner: np.ndarray, margin: np.ndarray, corner_margin: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """(k,) centre and (k, 8) coarse-corner values (sdf - level) of k refined cells, (k, 1)
    margins -> (k, 8) masks of the children certified outside and inside.

    A child is certified when both its exact corners are on one side and its cube is covered by
    the two balls the slope bound clears around them (margin = L sqrt(5)/2 h, so
    margin / (sqrt(5)/2) = L h), or, with ``corner_margin`` (the finest level), when both
    corners are farther than that from the level.
    """
    covered = _two_balls_cover(g_centre[:, None], g_corner, margin * np.float32(1.0 / _TWO_CORNER_RADIUS))
    if corner_margin is not None:
        covered |= (np.abs(g_centre[:, None]) > corner_margin) & (np.abs(g_corner) > corner_margin)
    outside = covered & (g_centre[:, None] > 0) & (g_corner > 0)
    inside = covered & (g_centre[:, None] < 0) & (g_corner < 0)
    return outside, inside


def _sign_certified_nodes(
    flat: np.ndarray,
    level32: np.float32,
    child_low: np.ndarray,
    low: np.ndarray,
    g_corner: np.ndarray,
    outside: np.ndarray,
    certified: np.ndarray,
    margin: np.ndarray,
) -> np.ndarray | None:
    """Give the nodes of certified children the sign of their exact corners where their
    interpolated values lack it; returns the nodes changed (None: none).

    A certified child has no zero in the closed cell, so every node of it has that sign.  Values,
    not only signs, are kept otherwise: they feed the interpolation of finer levels.  Only
    parents whose corners disagree in sign can hold such values: a child's interpolated nodes
    are trilinear in its parent's corners alone (convex weights, so they keep a sign all corners
    share), and a certified child has the sign of its parent corner.
    """
    mixed_parent = _any8(g_corner <= 0) & _any8(g_corner >= 0)
    fix = certified & mixed_parent[:, None]
    fix_low = child_low[fix]
    if not fix_low.size:
        return None
    sign = np.where(outside[fix], np.float32(1), np.float32(-1))
    idx = (fix_low[:, None] + low[None, :]).reshape(-1)
    s8 = np.repeat(sign, 8)
    m8 = np.repeat(np.broadcast_to(margin, fix.shape)[fix], 8)
    v = flat[idx] - level32
    wrong = v * s8 <= 0
    if not wrong.any():
        return None
    flat[idx[wrong]] = level32 + s8[wrong] * np.maximum(np.abs(v[wrong]), m8[wrong])
    return idx[wrong]


def _certify_children(
    flat: np.ndarray,
    refined: np.ndarray,
    cells: int,
    level32: np.float32,
    margin: np.ndarray | float,
    corner_margin: np.ndarray | float | None,
    want_candidates: bool,
) -> _Certification:
    """Certify the children of the refined cells from their exact centre and coarse corner.

    Child (a, b, c) of a refined cell has its lowest node at base + low[a, b, c] and the exact
    corners centre and base + 2 low[a, b, c] at the two ends of a diagonal.  ``flat``: this
    level's (nodes**3,) values, centres evaluated; certified signs are written into it.
    """
    nodes = cells + 1
    coarse_cells = cells // 2
    centre_off = (nodes + 1) * nodes + 1
    margins = np.broadcast_to(np.asarray(margin, dtype=np.float32), refined.shape)
    corner_margins = None
    if corner_margin is not None:
        corner_margins = np.broadcast_to(np.asarray(corner_margin, dtype=np.float32), refined.shape)
    low = _offsets(nodes, (0, 1))
    need = np.zeros(nodes**3, dtype=bool)
    uncertain_parts = []
    signed = []
    n_certified = 0
    for start in range(0, refined.size, _CELL_CHUNK):
        part = slice(start, start + _CELL_CHUNK)
        base = _corner_lin(refined[part], coarse_cells, 2)
        chunk_margin = margins[part, None]
        g_centre = flat[base + centre_off] - level32
        g_corner = flat[base[:, None] + 2 * low[None, :]] - level32
        cm = None if corner_margins is None else corner_margins[part, None]
        outside, inside = _certified_sides(g_centre, g_corner, chunk_margin, cm)
        certified = outside | inside
        child_low = base[:, None] + low[None, :]
        changed = _sign_certified_nodes(flat, level32, child_low, low, g_corner, outside, certified, chunk_margin)
        if changed is not None:
            signed.append(changed)
        n_certified += int(np.count_nonzero(certified))
        unc = ~certified
        need[(child_low[unc][:, None] + low[None, :]).reshape(-1)] = True
        if want_candidates:
            uncertain_parts.append(_children(refined[part], coarse_cells).reshape(-1, 8)[unc])
    # exact already: the coarse nodes (even, even, even) and the centres (odd, odd, odd) - every
    # child has exactly one of each as a corner
    cube = need.reshape(nodes, nodes, nodes)
    cube[::2, ::2, ::2] = False
    cube[1::2, 1::2, 1::2] = False
    uncertain = None
    if want_candidates:
        uncertain = np.concatenate(uncertain_parts) if uncertain_parts else np.empty(0, dtype=np.int64)
    return _Certification(need, uncertain, signed, n_certified)


def _missed_sign_changes(
    flat: np.ndarray, nodes: int, level32: np.float32, flips: np.ndarray, candidates: np.ndarray
) -> np.ndarray:
    """Cells around ``flips`` whose corners show a sign change and that are not candidates.

    Such a cell had all its corners made exact for its neighbours, though it was certified (the
    field is steeper there than the bound) or lies in an unrefined parent: nothing in it would
    ever be refined.  Its sign change needs a node that flipped or whose sign a certification
    set (certified and unrefined cells otherwise start with one sign at every corner), so the
    cells around those (the tracing's seeds) are all there is to check.
    """
    cells = nodes - 1
    around = _cells_around(flips, nodes)
    corners = _corner_lin(around, cells, 1)[:, None] + _offsets(nodes, (0, 1))[None, :]
    inside_now = flat[corners] < level32
    around = around[_any8(inside_now) & ~_all8(inside_now)]
    listed = np.zeros(cells**3, dtype=bool)
    listed[candidates] = True
    return around[~listed[around]]


def _refine_level(
    grid: np.ndarray,
    exact: np.ndarray,
    refined: np.ndarray,
    cells: int,
    stride: int,
    level_index: int,
    evaluator: _Evaluator,
    level32: np.float32,
    margin: np.ndarray | float,
    corner_margin: np.ndarray | float | None,
    want_candidates: bool,
) -> tuple[np.ndarray, int, np.ndarray | None, int, np.ndarray]:
    """One finer level with child certification and surface tracing.

    grid / exact: the (cells/2 + 1)^3 grid of the previous level and its exact-value mask;
    refined: its refined cells.  margin: per refined cell (or one for all), the two-ball test's
    L sqrt(5)/2 h; corner_margin (the finest level): a child is also certified when both its
    exact corners are farther than this from the level, with one sign.  Returns (the
    (cells + 1)^3 grid, points evaluated, the uncertain and traced children (this level's cells
    that the refinement test sees; None unless ``want_candidates``), number of certified
    children, this level's (nodes**3,) exact-value mask).
    """
    nodes = cells + 1
    grid = _upsample(grid)
    flat = grid.reshape(-1)
    fine_exact = np.zeros((nodes,) * 3, dtype=bool)
    fine_exact[::2, ::2, ::2] = exact
    exact = fine_exact.reshape(-1)
    # step 1: the centre of every refined cell (odd, odd, odd node)
    centre = _corner_lin(refined, cells // 2, 2) + ((nodes + 1) * nodes + 1)
    before_centre = flat[centre] - level32
    flat[centre] = evaluator(centre, nodes, stride, level_index, report=False)
    # step 2: certify children from the centre and a coarse corner; evaluate the others' nodes
    cert = _certify_children(flat, refined, cells, level32, margin, corner_margin, want_candidates)
    lin = np.flatnonzero(cert.need)
    before = flat[lin] - level32
    flat[lin] = evaluator(lin, nodes, stride, level_index, offset=int(centre.size))
    n_evaluated = int(centre.size) + int(lin.size)
    exact[centre] = True
    exact[lin] = True
    # step 3: trace the surface from the nodes whose exact sign differs from what the coarser
    # levels predicted there, and from the nodes whose sign the certification set: two certified
    # children of opposite signs (the field steeper than the bound) can share one, which then
    # has the wrong sign for one of them, so its cells may change sign with no node ever flipping
    flipped = np.concatenate(
        [
            centre[(before_centre < 0) != (flat[centre] < level32)],
            lin[(before < 0) != (flat[lin] < level32)],
            *cert.signed,
        ]
    )
    del before, before_centre
    n_closed, closed_cells, flips = _close_surface(
        flat, exact, nodes, stride, level_index, evaluator, level32, flipped, n_evaluated
    )
    n_evaluated += n_closed
    candidates = cert.uncertain
    if want_candidates:
        # the traced cells are disjoint from the uncertain children (whose corners were all
        # exact already) and from one another (a completed cell is never selected again)
        candidates = np.concatenate([candidates, closed_cells])
        if flips.size:
            candidates = np.concatenate([candidates, _missed_sign_changes(flat, nodes, level32, flips, candidates)])
    return grid, n_evaluated, candidates, cert.n_certified, exact


def _plain_level(
    grid: np.ndarray,
    refined: np.ndarray,
    cells: int,
    stride: int,
    level_index: int,
    evaluator: _Evaluator,
    finest: bool,
) -> tuple[np.ndarray, int, np.ndarray | None]:
    """One finer level without certification (``prune=False``): every node of the children of
    refined cells, less the coarse nodes (exact, reused).  Returns (grid, points evaluated, the
    children as this level's candidates; None at the finest level, which tests nothing)."""
    nodes = cells + 1
    need = np.zeros(nodes**3, dtype=bool)
    new_nodes = _offsets(nodes, (0, 1, 2), skip_all_even=True)
    for start in range(0, refined.size, _CELL_CHUNK):
        first = _corner_lin(refined[start : start + _CELL_CHUNK], cells // 2, 2)
        need[(first[:, None] + new_nodes[None, :]).reshape(-1)] = True
    lin = np.flatnonzero(need)
    del need
    grid = _upsample(grid)
    grid.reshape(-1)[lin] = evaluator(lin, nodes, stride, level_index)
    candidates = None if finest else _children(refined, cells // 2)
    return grid, int(lin.size), candidates


def _needs_refinement(g: np.ndarray, m: np.ndarray) -> np.ndarray:
    """(k, 8) corner values (sdf - level) and (k, 1) margins L sqrt(3)/2 h -> (k,) refine mask.

    min |g| <= m or a sign change is exactly lo <= m and hi >= -m, lo / hi the corners' min /
    max (a NaN corner is ignored here: its cell is refined when its other corners say so); but
    not when the corners share a sign and the two balls of some diagonal cover the cell.
    """
    refine = _any8(g <= m) & _any8(g >= -m)
    one_sign = _all8(g > 0) | _all8(g < 0)
    refine &= ~(one_sign & _diagonals_cover(g, m[:, 0] * np.float32(1.0 / _HALF_DIAGONAL)))
    return refine


def _select_refined(
    grid: np.ndarray, candidates: np.ndarray | None, cells: int, safety_factor: float, local: bool, level32: np.float32
) -> tuple[np.ndarray, np.ndarray | float]:
    """The candidate cells to subdivide for the next level (their corners all exact), and their
    slope bound (x safety_factor; 1.0 with the global bound).  No candidates: nothing, and no
    slopes left over for the next level."""
    if candidates is None or not candidates.size:
        return np.empty(0, dtype=np.int64), 1.0
    margin = np.float32(refinement_margin(cells, safety_factor) * (1.0 + 1e-6))
    slope = local_slope(grid) if local else None
    flat = grid.reshape(-1)
    corner_off = _offsets(cells + 1, (0, 1))
    keep = np.empty(candidates.size, dtype=bool)
    for start in range(0, candidates.size, _CELL_CHUNK):  # bounded temporaries
        part = candidates[start : start + _CELL_CHUNK]
        corners = flat[_corner_lin(part, cells, 1)[:, None] + corner_off[None, :]]
        m = margin if slope is None else margin * slope[part]
        keep[start : start + part.size] = _needs_refinement(corners - level32, np.reshape(m, (-1, 1)))
    refined = candidates[keep]
    return refined, (1.0 if slope is None else slope[refined])


def _grid_settings(
    resolution: int,
    base_resolution: int,
    batch_points: int,
    safety_factor: float | None,
    prune: bool,
    bound: str,
    finest_safety_factor: float | None,
) -> tuple[bool, float, float]:
    """Check :func:`evaluate_grid`'s arguments; returns (local bound?, safety_factor,
    finest_safety_factor) with the defaults filled in."""
    if bound not in ("local", "lipschitz"):
        raise ValueError(f"bound must be 'local' or 'lipschitz', got {bound!r}")
    local = bound == "local"
    if safety_factor is None:
        safety_factor = LOCAL_SAFETY_FACTOR if local else DEFAULT_SAFETY_FACTOR
    if finest_safety_factor is None:
        finest_safety_factor = FINEST_SAFETY_FACTOR if local else safety_factor
    if local and not prune:
        raise ValueError("prune=False (the plain octree) needs bound='lipschitz'")
    _check_args(resolution, batch_points)
    if local and int(base_resolution) < min(MIN_LOCAL_BASE_RESOLUTION, int(resolution)):
        raise ValueError(
            f"bound='local' needs base_resolution >= {MIN_LOCAL_BASE_RESOLUTION} "
            f"(or the resolution itself), got {base_resolution}"
        )
    if not (safety_factor > 0 and finest_safety_factor > 0):
        raise ValueError(f"safety factors must be > 0, got {safety_factor}, {finest_safety_factor}")
    return local, safety_factor, finest_safety_factor


def _certification_margins(
    cells: int, refined_slope: np.ndarray | float, finest: bool, safety_factor: float, finest_safety_factor: float
) -> tuple[np.ndarray | float, np.ndarray | float | None]:
    """(two-ball margin, equal-radii corner margin or None) for certifying a level's children.

    The finest level's two-ball test takes :data:`FINEST_COVER_FACTOR` in place of a larger
    ``safety_factor`` (never below ``finest_safety_factor``) and adds the corner rule.
    """
    factor = max(finest_safety_factor, min(safety_factor, FINEST_COVER_FACTOR)) if finest else safety_factor
    margin = certification_margin(cells, factor) * (1.0 + 1e-6) * refined_slope
    if not finest:
        return margin, None
    return margin, certification_margin(cells, finest_safety_factor) * (1.0 + 1e-6) * refined_slope


def evaluate_grid(
    sdf_fn: SdfFn,
    resolution: int = 256,
    base_resolution: int = DEFAULT_BASE_RESOLUTION,
    batch_points: int = 32768,
    level: float = 0.0,
    safety_factor: float | None = None,
    progress: ProgressFn | None = None,
    prune: bool = True,
    bound: str = "local",
    finest_safety_factor: float | None = None,
) -> tuple[np.ndarray, OctreeStats]:
    """SDF on the reconstruction grid, evaluated coarse to fine where the surface can be.

    sdf_fn: called with (N, 3) float32 C-contiguous object-frame points, N <= batch_points, never
        the same point twice; returns (N,) (or (N, 1)) SDF values in object units, negative inside.
    resolution: CELLS per axis of the final grid; the result has ``resolution + 1`` nodes per axis
        at ``conventions.grid_axis(resolution + 1)``.
    base_resolution: cells per axis of the dense coarsest grid (see :func:`level_resolutions`);
        at least :data:`MIN_LOCAL_BASE_RESOLUTION` (or ``resolution``) with the local bound.
    level: iso level that marching cubes will extract; refinement is on |sdf - level|.
    bound: how steep the field is assumed to be between samples (see the module docstring):
        "local" (default): ``safety_factor`` x the slope measured around each cell
        (:func:`local_slope`); "lipschitz": ``safety_factor`` itself, a global Lipschitz
        bound, for which the result provably matches :func:`evaluate_dense` in sign everywhere.
    safety_factor: the margin multiplier; None: :data:`LOCAL_SAFETY_FACTOR` (local) or
        :data:`DEFAULT_SAFETY_FACTOR` (lipschitz).
    finest_safety_factor: ("local" only) the finest level also certifies a child whose two
        exact corners both pass the equal-radii test with this multiplier; None:
        :data:`FINEST_SAFETY_FACTOR`.  The finest level refines nothing further, and surface
        tracing completes whatever surface a tight certification cuts off.
    progress: optional ``progress(level_index, levels, done, total)`` after each batch (with
        ``prune``, from the second step of a level on; ``total`` is then the level's count).
    prune: certify children of refined cells from their centre and corner first and trace the
        surface (see the module docstring); False evaluates every node of every child (the plain
        octree, for comparison; ``bound`` "lipschitz" only).

    Returns (grid, stats): grid is (resolution+1,)*3 float32 indexed [ix, iy, iz], exact sdf_fn
    values at evaluated nodes and trilinear interpolation of the coarser level elsewhere.
    """
    local, safety_factor, finest_safety_factor = _grid_settings(
        resolution, base_resolution, batch_points, safety_factor, prune, bound, finest_safety_factor
    )
    levels = level_resolutions(resolution, base_resolution)
    evaluator = _Evaluator(sdf_fn, resolution, batch_points, progress, len(levels))
    level32 = np.float32(level)
    stats = OctreeStats(evaluated_points=0, dense_points=grid_nodes(resolution) ** 3)

    grid = np.empty((0, 0, 0), dtype=np.float32)
    exact: np.ndarray | None = None  # the level's exact-value mask (prune only)
    refined = np.empty(0, dtype=np.int64)  # linear indices of the cells subdivided
    refined_slope: np.ndarray | float = 1.0  # slope bound of each refined cell (x safety_factor)
    for li, cells in enumerate(levels):
        t0 = time.perf_counter()
        sdf0 = evaluator.sdf_seconds
        nodes = cells + 1
        stride = resolution // cells
        finest = li + 1 == len(levels)
        n_certified = 0
        n_candidates = 8 * int(refined.size)
        if li == 0:  # the dense coarsest level
            grid = evaluator(None, nodes, stride, li).reshape(nodes, nodes, nodes)
            exact = np.ones((nodes,) * 3, dtype=bool) if prune else None
            evaluated = nodes**3
            n_candidates = cells**3
            candidates = None if finest else np.arange(n_candidates, dtype=np.int64)
        elif prune:
            margin, corner_margin = _certification_margins(
                cells, refined_slope, finest, safety_factor, finest_safety_factor
            )
            grid, evaluated, candidates, n_certified, exact = _refine_level(
                grid, exact, refined, cells, stride, li, evaluator, level32, margin, corner_margin, not finest
            )
            exact = exact.reshape((nodes,) * 3)
        else:
            grid, evaluated, candidates = _plain_level(grid, refined, cells, stride, li, evaluator, finest)
        refined, refined_slope = _select_refined(grid, candidates, cells, safety_factor, local, level32)
        stats.evaluated_points += evaluated
        stats.per_level.append(
            {
                "level_resolution": cells,
                "nodes": nodes,
                "evaluated": evaluated,
                "candidate_cells": n_candidates,
                "certified_cells": n_certified,
                "refined_cells": int(refined.size),
                "seconds": time.perf_counter() - t0,
                "sdf_seconds": evaluator.sdf_seconds - sdf0,
            }
        )
    return grid, stats


def evaluate_dense(
    sdf_fn: SdfFn,
    resolution: int = 256,
    batch_points: int = 32768,
    progress: ProgressFn | None = None,
) -> tuple[np.ndarray, OctreeStats]:
    """The reference: sdf_fn at every node of the grid of :func:`evaluate_grid`.

    Same arguments and layout: ``resolution`` cells -> (resolution+1,)*3 float32 indexed
    [ix, iy, iz] at ``conventions.grid_axis(resolution + 1)``; sdf_fn gets (N, 3) float32
    object-frame batches with N <= batch_points.
    """
    _check_args(resolution, batch_points)
    t0 = time.perf_counter()
    nodes = grid_nodes(resolution)
    evaluator = _Evaluator(sdf_fn, resolution, batch_points, progress, 1)
    grid = evaluator(None, nodes, 1, 0).reshape(nodes, nodes, nodes)
    stats = OctreeStats(evaluated_points=nodes**3, dense_points=nodes**3)
    stats.per_level.append(
        {
            "level_resolution": int(resolution),
            "nodes": nodes,
            "evaluated": nodes**3,
            "candidate_cells": int(resolution) ** 3,
            "refined_cells": 0,
            "seconds": time.perf_counter() - t0,
            "sdf_seconds": evaluator.sdf_seconds,
        }
    )
    return grid, stats
