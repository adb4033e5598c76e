"""Index arithmetic and array kernels on the octree's node and cell grids (:mod:`disn_cli.octree`).

Layout (that of :mod:`disn_cli.octree`)
    A level with ``cells`` cells per axis has ``nodes = cells + 1`` nodes per axis; both grids
    are indexed ``[ix, iy, iz]`` and flattened in C order, so node (i, j, k) has the linear
    index ``(i * nodes + j) * nodes + k`` in the (nodes**3,) view of a (nodes,)*3 array, and
    cell (i, j, k) has ``(i * cells + j) * cells + k`` in the (cells**3,) cell grid.  Cell
    (i, j, k) has the nodes (i + a, j + b, k + c), a, b, c in {0, 1}, as corners, listed as
    corner ``4a + 2b + c`` (:func:`_offsets` with steps (0, 1)), so corner 7 - i is opposite
    corner i.  Halving nests: node i of a level is node 2i of the next, and cell (i, j, k) has
    the children (2i + a, 2j + b, 2k + c) there.

Also the closed-form test of whether two balls at opposite corners cover a cell, which the
refinement and certification rules of :mod:`disn_cli.octree` are built on.  Linear indices are
int64 throughout.  numpy only; everything here is a pure function of its arguments.
"""

from __future__ import annotations

import numpy as np

from disn_cli import conventions

_ALL8 = np.uint64(0x0101010101010101)


def _words8(flags: np.ndarray) -> np.ndarray:
    """(n, 8) bool -> (n,) uint64: each row read as one 8-byte word."""
    if flags.dtype != np.bool_ or flags.ndim != 2 or flags.shape[1] != 8:
        raise ValueError(f"expected (n, 8) bool, got {flags.shape} {flags.dtype}")
    return np.ascontiguousarray(flags).view(np.uint64).reshape(-1)


def _any8(flags: np.ndarray) -> np.ndarray:
    """(n, 8) bool -> (n,) bool: any per row (numpy's any over a short axis is several times
    slower)."""
    return _words8(flags) != 0


def _all8(flags: np.ndarray) -> np.ndarray:
    """(n, 8) bool -> (n,) bool: all per row."""
    return _words8(flags) == _ALL8


def _sorted_unique(index: np.ndarray, size: int) -> np.ndarray:
    """(m,) ints in [0, size) -> (u,) int64, their sorted distinct values: np.unique, or a mask
    of ``size`` when the indices are many (a mask pass costs O(size): at 257^3 it wins from
    ~1/64 of the nodes on, and loses 10x on a few thousand)."""
    if index.size * 64 < size:
        return np.unique(index)
    hit = np.zeros(size, dtype=bool)
    hit[index] = True
    return np.flatnonzero(hit)


def _upsample(coarse: np.ndarray) -> np.ndarray:
    """(n, n, n) node grid -> (2n-1, 2n-1, 2n-1) float32 grid: the coarse values at the even
    nodes, trilinear interpolation at the new ones.

    Midpoint averaging separably along z, then y, then x is exactly trilinear interpolation at
    edge midpoints, face centres and cell centres (up to float32 rounding).  Every pass writes
    straight into the result (each node once), with no intermediate grids.
    """
    a = np.asarray(coarse, dtype=np.float32)
    n = a.shape[0]
    m = 2 * n - 1
    out = np.empty((m, m, m), dtype=np.float32)
    even = out[::2, ::2]  # even x, even y
    even[:, :, ::2] = a
    z = even[:, :, 1::2]
    np.add(a[:, :, :-1], a[:, :, 1:], out=z)
    z *= 0.5
    even_x = out[::2]
    y = even_x[:, 1::2]
    np.add(even_x[:, :-2:2], even_x[:, 2::2], out=y)
    y *= 0.5
    x = out[1::2]
    np.add(out[:-2:2], out[2::2], out=x)
    x *= 0.5
    return out


def _offsets(nodes: int, steps: tuple[int, ...], skip_all_even: bool = False) -> np.ndarray:
    """(K,) int64 linear offsets (a*nodes + b)*nodes + c in a (nodes,)*3 grid, for a, b, c in
    ``steps`` (K = len(steps)**3, a slowest), less those with a, b and c all even when
    ``skip_all_even``.  Steps (0, 1) give a cell's 8 corners from its lowest node, in corner
    order 4a + 2b + c."""
    a, b, c = np.meshgrid(steps, steps, steps, indexing="ij")
    keep = np.ones(a.shape, dtype=bool)
    if skip_all_even:
        keep = ~((a % 2 == 0) & (b % 2 == 0) & (c % 2 == 0))
    return ((a * nodes + b) * nodes + c)[keep].astype(np.int64)


def _corner_lin(cells_lin: np.ndarray, cells: int, scale: int) -> np.ndarray:
    """(m,) linear cell indices of a (cells,)*3 cell grid -> (m,) linear index of each cell's
    lowest node in a grid of ``cells * scale + 1`` nodes per axis.

    Cell (i, j, k) has its lowest corner at node (scale i, scale j, scale k): scale 1 is the
    cell's own node grid, scale 2 that of the next level.
    """
    nodes = cells * scale + 1
    i, rem = np.divmod(cells_lin, cells * cells)
    j, k = np.divmod(rem, cells)
    return ((i * scale) * nodes + j * scale) * nodes + k * scale


def _children(cells_lin: np.ndarray, cells: int) -> np.ndarray:
    """(m,) linear cell indices of a (cells,)*3 grid -> (8m,) linear indices of their children
    in the (2 cells,)*3 grid: the children of ``cells_lin[r]`` at [8r, 8r + 8), in corner order."""
    fine = 2 * cells
    i, rem = np.divmod(cells_lin, cells * cells)
    j, k = np.divmod(rem, cells)
    first = ((2 * i) * fine + 2 * j) * fine + 2 * k
    return (first[:, None] + _offsets(fine, (0, 1))[None, :]).reshape(-1)


def _cells_around(node_lin: np.ndarray, nodes: int) -> np.ndarray:
    """(m,) linear node indices of a (nodes,)*3 grid -> (u,) sorted distinct linear indices (in
    the (nodes-1,)*3 cell grid) of the cells having any of them as a corner (up to 8 each)."""
    cells = nodes - 1
    i, rem = np.divmod(node_lin, nodes * nodes)
    j, k = np.divmod(rem, nodes)
    out = []
    for a in (0, 1):
        for b in (0, 1):
            for c in (0, 1):
                ci, cj, ck = i - a, j - b, k - c
                ok = (ci >= 0) & (ci < cells) & (cj >= 0) & (cj < cells) & (ck >= 0) & (ck < cells)
                out.append((ci[ok] * cells + cj[ok]) * cells + ck[ok])
    return _sorted_unique(np.concatenate(out), cells**3)


def _max3(a: np.ndarray) -> np.ndarray:
    """(c, c, c) -> (c, c, c): the maximum over each cell's 3x3x3 neighbourhood (edge-clamped),
    separably along x, y, z."""
    out = a.copy()
    for ax in range(3):
        src = out.copy()
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[ax], hi[ax] = slice(0, -1), slice(1, None)
        np.maximum(out[tuple(lo)], src[tuple(hi)], out=out[tuple(lo)])
        np.maximum(out[tuple(hi)], src[tuple(lo)], out=out[tuple(hi)])
    return out


def local_slope(grid: np.ndarray) -> np.ndarray:
    """Estimated slope of the field around each cell of a (c + 1,)*3 node grid, in sdf units per
    object unit: (c**3,) float32, cells in linear order.

    Per cell, the gradient from its corners (each axis: the mean of the cell's four edge
    differences along it, over the edge length h), its norm, then the maximum over the cell's
    3x3x3 neighbourhood (a kink or medial axis inside one cell averages out; its neighbours
    still see the slope).  An exact SDF gives about 1 everywhere.
    """
    g = np.asarray(grid, dtype=np.float32)
    c = g.shape[0] - 1
    h = np.float32(2.0 * conventions.GRID_HALF_EXTENT / c)
    sq = None  # in place throughout: this runs on the whole grid at every level but the finest
    for ax in range(3):
        d = np.moveaxis(np.diff(g, axis=ax), ax, 0)  # (c, c+1, c+1), the axis moved first
        mean = d[:, :-1, :-1] + d[:, 1:, :-1]
        mean += d[:, :-1, 1:]
        mean += d[:, 1:, 1:]
        mean *= np.float32(0.25)
        mean = np.moveaxis(mean, 0, ax)
        mean *= mean
        if sq is None:
            sq = mean
        else:
            sq += mean
    np.sqrt(sq, out=sq)
    return (_max3(sq) / h).reshape(-1)


def _two_balls_cover(g_a: np.ndarray, g_b: np.ndarray, slope_h: np.ndarray) -> np.ndarray:
    """Whether a cube of edge h is covered by two balls at opposite corners a and b, of radii
    |g_a| / L and |g_b| / L: bool, the broadcast shape of the three arrays (g_a, g_b: sdf -
    level at a and b; ``slope_h`` = L h).  Then a field of slope <= L with those corner values
    has no zero in the cube.

    A point of the cube outside both balls can be moved, at its distance along the diagonal ab,
    away from the diagonal until it meets a cube edge, getting farther from both corners; so
    the cube is covered iff every edge is.  Along each edge one distance grows while the other
    shrinks, so an edge is uncovered iff the parameter where it leaves ball a comes no later
    than where it enters ball b.  In units of h, with r = |g| / (L h): the 3 edges from a
    (uncovered iff r_a <= 1 - sqrt(r_b^2 - 2)+), the 3 from b (the same with a and b swapped)
    and the 6 skew edges (uncovered iff sqrt(r_a^2 - 1)+ <= 1 - sqrt(r_b^2 - 1)+).  Equal radii
    need r > sqrt(5)/2, the two-corner rule of :mod:`disn_cli.octree`; unequal ones certify more.
    """
    inv = np.float32(1.0) / slope_h
    ra = np.abs(g_a) * inv
    rb = np.abs(g_b) * inv
    ra2, rb2 = ra * ra, rb * rb
    one = np.float32(1.0)

    def root(x):
        return np.sqrt(np.maximum(x, np.float32(0.0)))

    # each edge class covered (strict comparisons: a NaN radius covers nothing)
    skew = root(ra2 - one) > one - root(rb2 - one)
    from_a = ra > one - root(rb2 - np.float32(2.0))
    from_b = rb > one - root(ra2 - np.float32(2.0))
    return skew & from_a & from_b


def _diagonals_cover(g: np.ndarray, slope_h: np.ndarray) -> np.ndarray:
    """(n, 8) corner values (sdf - level, in corner order: corner 7 - i is opposite corner i) and
    (n,) L h -> (n,) bool: whether the two balls of one of the 4 diagonals cover the cell
    (:func:`_two_balls_cover`)."""
    covered = np.zeros(len(g), dtype=bool)
    for i in range(4):
        covered |= _two_balls_cover(g[:, i], g[:, 7 - i], slope_h)
    return covered
