"""Category-free objects: random compositions of primitives under one of several structural grammars.

They exist so that a network cannot reconstruct by recalling a category template: every grammar
has continuous parameters (proportions, counts, thicknesses, offsets) and discrete choices
(sections, supports, symmetric or asymmetric layouts), and its parts are the kinds the
categories are made of: boxes, rounded and bevelled boxes, cylinders, spheres, tori, extrusions,
thin rods and plates (0.02-0.07 nominal, 1-3.5 % of the ~2-unit object), holes through plates,
repeated elements (slats, rungs, posts) and joints.

The variant is the grammar's name (its family): ``frame_panels``, ``stacked_blocks``,
``rod_lattice``, ``shell_cutouts``, ``pedestal``, ``arch``, ``plate_on_supports``, ``ladder``,
``extrusion``, ``ring_spokes``.  Parts always overlap where they meet, so every object is one
connected solid; nominal units as the other categories (+Y up, the object's front towards +X).
"""

from __future__ import annotations

import manifold3d as m3d
import numpy as np

from models.shapes.builder import Assembly, pick, uniform
from models.shapes.materials import RGB, fabric_rgb, metal_rgb, paint_rgb, plastic_rgb, wood_rgb
from models.shapes.primitives import (
    Manifold,
    bar,
    box,
    box_span,
    cyl,
    extrude,
    hull_pts,
    rbox,
    revolve,
    rot_y,
    softbox,
    sphere,
    sq_post,
    torus,
    transformed,
)

_MATERIALS = (wood_rgb, metal_rgb, plastic_rgb, paint_rgb, fabric_rgb)


def _colours(rng, count: int = 3) -> list[RGB]:
    """``count`` colours, each of a randomly drawn material kind."""
    return [_MATERIALS[int(rng.integers(len(_MATERIALS)))](rng) for _ in range(count)]


def _thin(rng, low: float = 0.02, high: float = 0.07) -> float:
    """Thickness of a plate or rod, nominal units."""
    return uniform(rng, low, high)


def _rod(p0, p1, width: float, round_: bool) -> Manifold:
    """A rod of diameter / side ``width`` from p0 to p1, lengthened by width / 2 at both ends so
    that rods meeting at a point overlap there."""
    p0, p1 = np.asarray(p0, np.float64), np.asarray(p1, np.float64)
    d = (p1 - p0) / np.linalg.norm(p1 - p0) * width / 2
    if round_:
        return cyl(p0 - d, p1 + d, width / 2, seg=10)
    return bar(p0 - d, p1 + d, width)


def _union(parts: list[Manifold]) -> Manifold:
    """One solid of many (a single boolean: many cutters cost one cut instead of one each)."""
    return Manifold.batch_boolean(parts, m3d.OpType.Add)


def _bevelled_box(c, s, bevel: float) -> Manifold:
    """Box of size s at c with every edge chamfered by ``bevel`` (hull of three inset boxes)."""
    c, s = np.asarray(c, np.float64), np.asarray(s, np.float64)
    bevel = min(bevel, *(s / 2 - 1e-3))
    pts = []
    for axis in range(3):  # the box shrunk by the bevel on the two other axes
        half = s / 2 - bevel
        half[axis] = s[axis] / 2
        pts += [c + half * (sx, sy, sz) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    return hull_pts(pts)


def _block(rng, c, s, kind: str) -> Manifold:
    """One solid block of a kind: box, rounded, soft, bevelled, cylinder or sphere-capped."""
    c, s = np.asarray(c, np.float64), np.asarray(s, np.float64)
    if kind == "box":
        return box(c, s)
    if kind == "rounded":
        return rbox(c, s, uniform(rng, 0.05, 0.4) * min(s[0], s[2]), "y")
    if kind == "soft":
        return softbox(c, s, uniform(rng, 0.1, 0.3) * s.min())
    if kind == "bevelled":
        return _bevelled_box(c, s, uniform(rng, 0.08, 0.25) * s.min())
    r = min(s[0], s[2]) / 2
    return cyl(c - (0, s[1] / 2, 0), c + (0, s[1] / 2, 0), r, r * uniform(rng, 0.6, 1.0), seg=28)


def _supports(rng, assembly: Assembly, half_x: float, half_z: float, y_top: float, col: RGB) -> None:
    """Something holding a part whose underside spans [-half_x, half_x] x [-half_z, half_z] at
    y_top above the floor (y = 0): legs, splayed or tapered legs, A-frames, sled runners, a
    column on a cross foot, or side panels."""
    kind = pick(rng, ["legs", "splayed", "aframe", "sled", "column", "panels"], [3, 2, 1, 1, 1.5, 1])
    t = _thin(rng, 0.03, 0.08)
    round_ = rng.random() < 0.5
    inset_x, inset_z = half_x * uniform(rng, 0.6, 0.95), half_z * uniform(rng, 0.6, 0.95)
    top = y_top + 0.01
    if kind in ("legs", "splayed"):
        count = int(pick(rng, [3, 4, 4, 6]))
        if count == 3:
            angles = np.radians([90.0, 210.0, 330.0]) + uniform(rng, 0, 0.5)
            feet = [(inset_x * np.cos(a), inset_z * np.sin(a)) for a in angles]
        else:
            xs = np.linspace(-inset_x, inset_x, count // 2)
            feet = [(x, sz * inset_z) for x in xs for sz in (-1, 1)]
        splay = uniform(rng, 0.05, 0.25) if kind == "splayed" else 0.0
        taper = uniform(rng, 0.5, 1.0)
        for x, z in feet:
            p_top = np.array([x, top, z])
            p_bot = np.array([x * (1 + splay), 0.0, z * (1 + splay)])
            if round_:
                assembly.add(cyl(p_bot, p_top, t / 2 * taper, t / 2, seg=12), col)
            else:
                assembly.add(sq_post(p_bot, p_top, t * taper, t), col)
        if rng.random() < 0.5:  # stretchers between the legs, at a random height
            y = uniform(rng, 0.15, 0.5) * y_top
            f = 1 + splay * (1 - y / max(top, 1e-6))
            for i in range(len(feet)):
                a, b = feet[i], feet[(i + 1) % len(feet)] if count == 3 else feet[i ^ 1]
                assembly.add(_rod((a[0] * f, y, a[1] * f), (b[0] * f, y, b[1] * f), t * 0.6, round_), col)
    elif kind == "aframe":
        spread = uniform(rng, 0.6, 1.0) * half_z
        for x in (-inset_x, inset_x):
            for sz in (-1, 1):
                assembly.add(_rod((x, 0.0, sz * spread), (x, top, 0.0), t, round_), col)
        z = spread * 0.6  # where the legs of each A are at 0.4 of the height
        assembly.add(_rod((-inset_x, top * 0.4, z), (inset_x, top * 0.4, z), t, round_), col)
        assembly.add(_rod((-inset_x, top, 0.0), (inset_x, top, 0.0), t, round_), col)
    elif kind == "sled":
        for z in (-inset_z, inset_z):
            assembly.add(_rod((-inset_x, t / 2, z), (inset_x, t / 2, z), t, round_), col)
            for x in (-inset_x, inset_x):
                assembly.add(_rod((x, t / 2, z), (x * 0.8, top, z * 0.9), t, round_), col)
    elif kind == "column":
        r = uniform(rng, 0.04, 0.12)
        assembly.add(cyl((0, 0.02, 0), (0, top, 0), r, r * uniform(rng, 0.5, 1.2), seg=20), col)
        arms = int(pick(rng, [3, 4, 5]))
        reach = min(half_x, half_z) * uniform(rng, 0.6, 1.0)
        for i in range(arms):
            a = 2 * np.pi * i / arms
            assembly.add(_rod((0, t / 2, 0), (reach * np.cos(a), t / 2, reach * np.sin(a)), t * 1.2, False), col)
    else:  # panels: two side plates, optionally with a hole
        for x in (-inset_x, inset_x):
            assembly.add(box((x, top / 2, 0), (t, top, 2 * inset_z)), col)
        if rng.random() < 0.6:
            r = min(top, 2 * inset_z) * uniform(rng, 0.15, 0.3)
            assembly.cut(cyl((-inset_x - t, top * 0.45, 0), (inset_x + t, top * 0.45, 0), r, seg=24), col)


# ---------------------------------------------------------------------------------------------
# the grammars: each adds one object and returns nothing


def _frame_panels(rng, assembly: Assembly) -> None:
    """A cuboid frame of rods (12 edges) with some side or bottom faces closed by plates, holes
    through plates, and repeated shelves or a divider inside.

    Never closed on top, for the reason the shells are open: a frame closed on top and on the
    sides facing the camera is the image of a solid box, and its empty inside cannot be read
    from the image.  The views' 20-30 deg elevation shows the open top in every view."""
    frame_col, panel_col, shelf_col = _colours(rng)
    size = np.array([uniform(rng, 0.5, 1.6), uniform(rng, 0.6, 1.8), uniform(rng, 0.4, 1.4)])
    t = _thin(rng)
    round_ = rng.random() < 0.4
    raised = rng.random() < 0.5
    base_y = uniform(rng, 0.15, 0.6) if raised else 0.0
    lo = np.array([-size[0] / 2, base_y, -size[2] / 2])
    hi = np.array([size[0] / 2, base_y + size[1], size[2] / 2])
    corners = [np.where(np.array(bits, bool), hi, lo) for bits in np.ndindex(2, 2, 2)]
    for i, a in enumerate(corners):
        for b in corners[i + 1 :]:
            if np.count_nonzero(a != b) == 1:  # an edge of the cuboid
                assembly.add(_rod(a, b, t, round_), frame_col)
    plate = _thin(rng, 0.02, 0.05)
    faces = [(0, -1), (0, 1), (1, -1), (2, -1), (2, 1)]  # (axis, side); never (1, 1), the top
    closed = [f for f in faces if rng.random() < 0.45] or [faces[int(rng.integers(len(faces)))]]
    if raised and (1, -1) not in closed:  # the supports carry a bottom plate
        closed.append((1, -1))
    for axis, side in closed:
        c = (lo + hi) / 2
        c[axis] = hi[axis] if side > 0 else lo[axis]
        s = hi - lo
        s[axis] = plate
        assembly.add(box(c, s), panel_col)
        if rng.random() < 0.5:  # a hole (round or slot) through the plate
            other = [k for k in range(3) if k != axis]
            p = c.copy()
            for k in other:
                p[k] += uniform(rng, -0.2, 0.2) * s[k]
            r = 0.2 * min(s[k] for k in other)
            e = np.zeros(3)
            e[axis] = plate * 2
            if rng.random() < 0.5:
                assembly.cut(cyl(p - e, p + e, r, seg=24), shelf_col)
            else:
                ss = np.full(3, r * 2)
                ss[axis] = plate * 4
                ss[other[0]] *= uniform(rng, 1.0, 2.5)
                assembly.cut(box(p, ss), shelf_col)
    shelves = int(rng.integers(0, 4))
    for y in np.linspace(base_y, base_y + size[1], shelves + 2)[1:-1]:
        y += uniform(rng, -0.08, 0.08) * size[1] / (shelves + 1)
        assembly.add(box((0, y, 0), (size[0], plate, size[2])), shelf_col)
    if rng.random() < 0.4:  # an off-centre divider
        x = uniform(rng, -0.3, 0.3) * size[0]
        assembly.add(box((x, base_y + size[1] / 2, 0), (plate, size[1], size[2])), panel_col)
    if raised:
        _supports(rng, assembly, size[0] / 2, size[2] / 2, base_y, frame_col)


def _stacked_blocks(rng, assembly: Assembly) -> None:
    """Two to five blocks of mixed kinds stacked with offsets (symmetric or not), each resting
    into the one below; some with a hole or notch through them."""
    colours = _colours(rng, 3)
    count = int(rng.integers(2, 6))
    symmetric = rng.random() < 0.5
    y = 0.0
    width = uniform(rng, 0.6, 1.4)
    depth = width * uniform(rng, 0.4, 1.2)
    x = z = 0.0
    for i in range(count):
        h = uniform(rng, 0.12, 0.6)
        kind = pick(rng, ["box", "rounded", "soft", "bevelled", "cylinder"])
        if not symmetric and i:
            x += uniform(rng, -0.25, 0.25) * width
            z += uniform(rng, -0.2, 0.2) * depth
        s = np.array([width, h, depth])
        assembly.add(_block(rng, (x, y + h / 2, z), s, kind), colours[i % 3])
        if rng.random() < 0.3 and h > 0.2:  # a hole through the block, along x or z
            axis = int(pick(rng, [0, 2]))
            e = np.zeros(3)
            e[axis] = s[axis]
            c = np.array([x, y + h / 2, z])
            assembly.cut(cyl(c - e, c + e, 0.3 * min(h, s[2 - axis]), seg=20), colours[(i + 1) % 3])
        y += h * 0.98
        width *= uniform(rng, 0.5, 1.15)
        depth *= uniform(rng, 0.5, 1.15)
    if rng.random() < 0.4:  # a thin mast on top, sometimes with a ball
        r = _thin(rng) / 2
        mast = uniform(rng, 0.2, 0.6)
        assembly.add(cyl((x, y - 0.02, z), (x, y + mast, z), r, seg=10), colours[0])
        if rng.random() < 0.4:
            assembly.add(sphere((x, y + mast, z), r * 2.5, 12), colours[1])


def _rod_lattice(rng, assembly: Assembly) -> None:
    """A lattice of thin rods on an nx x ny x nz grid: every post, the whole bottom ring, the
    other horizontal rods each with some probability, optional joint balls and diagonal braces."""
    col, rail_col, joint_col = _colours(rng)
    n = [int(rng.integers(1, 4)), int(rng.integers(1, 5)), int(rng.integers(1, 4))]
    while np.prod(np.add(n, 1)) > 36:  # at most 36 nodes: booleans of many rods get slow
        n[int(np.argmax(n))] -= 1
    size = np.array([uniform(rng, 0.6, 1.6), uniform(rng, 0.6, 1.8), uniform(rng, 0.5, 1.4)])
    t = _thin(rng, 0.02, 0.05)
    round_ = rng.random() < 0.6
    keep = uniform(rng, 0.4, 0.9)
    grid = [np.linspace(-size[0] / 2, size[0] / 2, n[0] + 1), np.linspace(0, size[1], n[1] + 1)]
    grid.append(np.linspace(-size[2] / 2, size[2] / 2, n[2] + 1))
    for i in range(n[0] + 1):
        for k in range(n[2] + 1):
            assembly.add(_rod((grid[0][i], 0, grid[2][k]), (grid[0][i], size[1], grid[2][k]), t, round_), col)
    for j, y in enumerate(grid[1]):
        for i in range(n[0] + 1):
            for k in range(n[2] + 1):
                p = np.array([grid[0][i], y, grid[2][k]])
                if i < n[0] and (j == 0 or rng.random() < keep):
                    assembly.add(_rod(p, (grid[0][i + 1], y, grid[2][k]), t, round_), rail_col)
                if k < n[2] and (j == 0 or rng.random() < keep):
                    assembly.add(_rod(p, (grid[0][i], y, grid[2][k + 1]), t, round_), rail_col)
    if rng.random() < 0.4 and np.prod(np.add(n, 1)) <= 18:
        for i in range(n[0] + 1):
            for k in range(n[2] + 1):
                for y in grid[1]:
                    assembly.add(sphere((grid[0][i], y, grid[2][k]), t * uniform(rng, 0.8, 1.4), 8), joint_col)
    if rng.random() < 0.5:  # diagonal braces in the front face
        for j in range(n[1]):
            i = int(rng.integers(n[0]))
            a = (grid[0][i], grid[1][j], grid[2][-1])
            b = (grid[0][i + 1], grid[1][j + 1], grid[2][-1])
            assembly.add(_rod(a, b, t * 0.8, round_), col)
    if rng.random() < 0.5:  # a plate on the top
        assembly.add(box((0, size[1], 0), (size[0] + t, _thin(rng, 0.02, 0.04), size[2] + t)), joint_col)


def _shell_cutouts(rng, assembly: Assembly) -> None:
    """A hollow box or cylinder (wall 0.02-0.05), open on top, with rows of windows or round
    holes cut through its walls, and a rim or a handle across the opening.

    Never closed on top: seen from outside, a lidded shell whose windows face away from the
    camera is the image of a solid, and its empty inside cannot be read from the image.  The
    views' 20-30 deg elevation shows the opening in every view."""
    outer_col, inner_col, extra_col = _colours(rng)
    wall = _thin(rng, 0.02, 0.05)
    round_ = rng.random() < 0.45
    h = uniform(rng, 0.5, 1.8)
    w = uniform(rng, 0.5, 1.4)
    d = w * uniform(rng, 0.5, 1.3) if not round_ else w
    top_inner = h + 0.1  # cut through the top: the opening
    if round_:
        assembly.add(cyl((0, 0, 0), (0, h, 0), w / 2, seg=40), outer_col)
        assembly.cut(cyl((0, wall, 0), (0, top_inner, 0), w / 2 - wall, seg=40), inner_col)
    else:
        assembly.add(box((0, h / 2, 0), (w, h, d)), outer_col)
        assembly.cut(box_span((-w / 2 + wall, wall, -d / 2 + wall), (w / 2 - wall, top_inner, d / 2 - wall)), inner_col)
    rows = int(rng.integers(1, 4))
    cols = int(rng.integers(1, 4))
    hole_round = rng.random() < 0.5
    cell_h = (h - 4 * wall) / rows
    windows = []
    for side in range(int(rng.integers(1, 5))):  # the +X face, then -Z, -X, +Z
        angle = 90.0 * side
        span, reach = (d, w / 2) if side % 2 == 0 else (w, d / 2)
        cell_w = (span - 4 * wall) / cols
        for r in range(rows):
            for c in range(cols):
                u = -span / 2 + 2 * wall + (c + 0.5) * cell_w
                y = 2 * wall + (r + 0.5) * cell_h
                hw, hh = cell_w * uniform(rng, 0.35, 0.7), cell_h * uniform(rng, 0.35, 0.7)
                # from inside the (empty) interior out through the wall, flat or curved
                if hole_round:
                    cutter = cyl((0.05, y, u), (reach + wall, y, u), min(hw, hh) / 2, seg=16)
                else:
                    cutter = box_span((0.05, y - hh / 2, u - hw / 2), (reach + wall, y + hh / 2, u + hw / 2))
                windows.append(transformed(cutter, rot_y(angle)))
    assembly.cut(_union(windows), extra_col)
    finish = rng.random()
    if finish < 0.5:  # a rim around the opening
        if round_:
            assembly.add(torus((0, h, 0), w / 2 - wall / 2, wall, seg=40), extra_col)
        else:  # a frame: the slab with the opening cut through it again
            assembly.add(box((0, h, 0), (w + wall, wall * 1.5, d + wall)), extra_col)
            opening = box_span((-w / 2 + wall, h - wall, -d / 2 + wall), (w / 2 - wall, h + wall, d / 2 - wall))
            assembly.cut(opening, inner_col)
    elif finish < 0.75:  # a bucket's handle across the opening, from wall to wall
        g = _thin(rng, 0.025, 0.05)
        rise = h + uniform(rng, 0.1, 0.35)
        x0 = w / 2 - wall / 2
        pts = [(-x0, h - 0.02, 0), (-x0, rise, 0), (x0, rise, 0), (x0, h - 0.02, 0)]
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            assembly.add(_rod(a, b, g, True), extra_col)


def _pedestal(rng, assembly: Assembly) -> None:
    """A base (disc, plate or cross), a column (turned, tapered, square or a rod cluster) and a
    top element (plate, bowl, sphere, ring or block)."""
    base_col, column_col, top_col = _colours(rng)
    base_r = uniform(rng, 0.25, 0.6)
    base_t = _thin(rng, 0.03, 0.1)
    base = pick(rng, ["disc", "plate", "cross"])
    if base == "disc":
        assembly.add(cyl((0, 0, 0), (0, base_t, 0), base_r, base_r * uniform(rng, 0.8, 1.0), seg=36), base_col)
    elif base == "plate":
        assembly.add(
            rbox((0, base_t / 2, 0), (2 * base_r, base_t, 2 * base_r * uniform(rng, 0.6, 1.0)), 0.05), base_col
        )
    else:
        for a in (0.0, 90.0) if rng.random() < 0.5 else (0.0, 60.0, 120.0):
            assembly.add(transformed(box((0, base_t / 2, 0), (2 * base_r, base_t, base_t * 1.5)), rot_y(a)), base_col)
    h = uniform(rng, 0.6, 1.6)
    column = pick(rng, ["turned", "tapered", "square", "rods"])
    r = uniform(rng, 0.03, 0.12)
    if column == "turned":
        ys = np.linspace(0, h, 8)
        radii = r * (1 + 0.6 * np.abs(np.sin(ys / h * np.pi * uniform(rng, 1, 3))))
        profile = [(0.0, base_t - 0.01)] + [(float(q), float(y + base_t)) for q, y in zip(radii, ys, strict=True)]
        assembly.add(revolve(profile + [(0.0, h + base_t)], "y", seg=24), column_col)
    elif column == "tapered":
        assembly.add(cyl((0, base_t - 0.01, 0), (0, base_t + h, 0), r * 1.6, r * 0.7, seg=24), column_col)
    elif column == "square":
        assembly.add(
            sq_post((0, base_t - 0.01, 0), (0, base_t + h, 0), 2 * r, 2 * r * uniform(rng, 0.5, 1)), column_col
        )
    else:
        count = int(rng.integers(3, 6))
        g = _thin(rng, 0.02, 0.04)
        twist = uniform(rng, -60, 60)
        assembly.add(cyl((0, base_t - 0.01, 0), (0, base_t + g, 0), base_r * 0.65, seg=28), column_col)
        for i in range(count):
            a0 = np.radians(360.0 * i / count)
            a1 = a0 + np.radians(twist)
            p0 = (base_r * 0.6 * np.cos(a0), base_t, base_r * 0.6 * np.sin(a0))
            p1 = (r * np.cos(a1), base_t + h, r * np.sin(a1))
            assembly.add(_rod(p0, p1, g, True), column_col)
        assembly.add(cyl((0, base_t + h - 0.03, 0), (0, base_t + h + 0.02, 0), r * 1.5, seg=20), column_col)
    y = base_t + h
    top = pick(rng, ["plate", "bowl", "sphere", "ring", "block"])
    s = uniform(rng, 0.25, 0.7)
    if top == "plate":
        assembly.add(cyl((0, y - 0.01, 0), (0, y + _thin(rng, 0.02, 0.05), 0), s, seg=40), top_col)
    elif top == "bowl":
        t = _thin(rng, 0.02, 0.04)
        depth = s * uniform(rng, 0.3, 0.8)
        outer = [(0.0, y - 0.01)] + [(s * np.sin(a), y + depth * (1 - np.cos(a))) for a in np.linspace(0.2, 1.5, 8)]
        inner = [((s - t) * np.sin(a), y + t + depth * (1 - np.cos(a))) for a in np.linspace(1.5, 0.2, 8)]
        assembly.add(revolve(outer + inner + [(0.0, y + t)], "y", seg=36), top_col)
    elif top == "sphere":
        assembly.add(sphere((0, y + s * 0.5, 0), s * 0.6, 24), top_col)
    elif top == "ring":
        rr = _thin(rng, 0.02, 0.05)
        assembly.add(torus((0, y + s, 0), s, rr, "z", seg=36), top_col)
    else:
        assembly.add(_block(rng, (0, y + s * 0.3 - 0.01, 0), (s * 1.5, s * 0.6, s), "bevelled"), top_col)


def _arch(rng, assembly: Assembly) -> None:
    """A bridge: a deck plate over one to three arches (extruded annular sectors) on piers,
    with railings of repeated thin posts."""
    deck_col, arch_col, rail_col = _colours(rng)
    spans = int(rng.integers(1, 4))
    span = uniform(rng, 0.5, 1.2)
    length = spans * span
    width = uniform(rng, 0.25, 0.8)
    rise = span * uniform(rng, 0.25, 0.55)
    arch_t = _thin(rng, 0.03, 0.08)
    pier_h = uniform(rng, 0.0, 0.6)
    deck_y = pier_h + rise + arch_t
    deck_t = _thin(rng, 0.03, 0.07)
    assembly.add(box((0, deck_y + deck_t / 2, 0), (length + 0.1, deck_t, width)), deck_col)
    for i in range(spans):
        xc = -length / 2 + (i + 0.5) * span
        a = np.linspace(0, np.pi, 17)
        outer_r, inner_r = span / 2, span / 2 - arch_t
        outer = np.stack([xc + outer_r * np.cos(a), pier_h + rise * np.sin(a)], 1)
        inner = np.stack([xc + inner_r * np.cos(a[::-1]), pier_h + (rise - arch_t) * np.sin(a[::-1])], 1)
        ring = np.concatenate([outer, inner])
        fill = rng.random() < 0.4  # a spandrel wall up to the deck
        if fill:  # the wall above the inner curve, up into the deck
            top = [(xc + outer_r, deck_y + 0.01), (xc - outer_r, deck_y + 0.01), (xc - outer_r, pier_h)]
            ring = np.concatenate([top, inner, [(xc + outer_r, pier_h)]])
        for z in (-width / 2 + arch_t, width / 2 - arch_t) if width > 0.4 else (0.0,):
            assembly.add(extrude(ring, "xy", z - arch_t / 2, z + arch_t / 2), arch_col)
        if not fill:  # struts from the arch to the deck
            for x in np.linspace(xc - outer_r * 0.7, xc + outer_r * 0.7, int(rng.integers(2, 6))):
                y_arch = pier_h + rise * np.sqrt(max(0.0, 1 - ((x - xc) / outer_r) ** 2)) - 0.01
                assembly.add(
                    box((x, (y_arch + deck_y) / 2 + 0.005, 0), (arch_t * 0.7, deck_y - y_arch + 0.02, width)), arch_col
                )
    if pier_h > 0.05:
        for i in range(spans + 1):
            x = -length / 2 + i * span
            assembly.add(box((x, pier_h / 2, 0), (arch_t * 2, pier_h + 0.01, width)), arch_col)
    if rng.random() < 0.7:
        post = _thin(rng, 0.02, 0.035)
        rail_h = uniform(rng, 0.08, 0.25)
        for z in (-width / 2 + post, width / 2 - post):
            for x in np.linspace(-length / 2, length / 2, int(rng.integers(4, 14))):
                assembly.add(box((x, deck_y + deck_t + rail_h / 2 - 0.005, z), (post, rail_h, post)), rail_col)
            assembly.add(box((0, deck_y + deck_t + rail_h, z), (length + post, post, post * 1.5)), rail_col)


def _plate_on_supports(rng, assembly: Assembly) -> None:
    """A plate (rectangular, rounded, round or polygonal) with a pattern of holes or slots,
    on supports of a drawn kind, optionally with a lower shelf."""
    plate_col, support_col, shelf_col = _colours(rng)
    w, d = uniform(rng, 0.6, 1.8), uniform(rng, 0.4, 1.4)
    t = _thin(rng, 0.02, 0.06)
    y = uniform(rng, 0.3, 1.2)
    shape = pick(rng, ["rect", "rounded", "round", "polygon"])
    if shape == "rect":
        plate = box((0, y + t / 2, 0), (w, t, d))
    elif shape == "rounded":
        plate = rbox((0, y + t / 2, 0), (w, t, d), uniform(rng, 0.05, 0.3) * min(w, d))
    elif shape == "round":
        plate = cyl((0, y, 0), (0, y + t, 0), w / 2, seg=48).scale((1.0, 1.0, d / w))
    else:
        sides = int(rng.integers(5, 9))
        a = np.linspace(0, 2 * np.pi, sides, endpoint=False) + uniform(rng, 0, 1)
        poly = np.stack([w / 2 * np.cos(a), d / 2 * np.sin(a)], 1)
        plate = extrude(poly, "xz", y, y + t)
    assembly.add(plate, plate_col)
    pattern = pick(rng, ["none", "grid", "slots", "one"])
    if pattern == "grid":
        nx, nz = int(rng.integers(2, 5)), int(rng.integers(1, 4))
        r = min(w / nx, d / nz) * uniform(rng, 0.12, 0.3)
        holes = [
            cyl((x, y - t, z), (x, y + 2 * t, z), r, seg=16)
            for x in np.linspace(-w * 0.3, w * 0.3, nx)
            for z in np.linspace(-d * 0.25, d * 0.25, nz)
        ]
        assembly.cut(_union(holes), shelf_col)
    elif pattern == "slots":
        count = int(rng.integers(2, 7))
        slots = [
            box((x, y + t / 2, 0), (w * 0.3 / count, 3 * t, d * uniform(rng, 0.3, 0.6)))
            for x in np.linspace(-w * 0.3, w * 0.3, count)
        ]
        assembly.cut(_union(slots), shelf_col)
    elif pattern == "one":
        x = uniform(rng, -0.2, 0.2) * w
        assembly.cut(cyl((x, y - t, 0), (x, y + 2 * t, 0), 0.2 * min(w, d), seg=32), shelf_col)
    inscribed = 0.55 if shape in ("round", "polygon") else 0.8  # legs stay under the plate
    half_x, half_z = w / 2 * inscribed, d / 2 * inscribed
    _supports(rng, assembly, half_x, half_z, y, support_col)
    if rng.random() < 0.3:
        ys = y * uniform(rng, 0.2, 0.45)
        assembly.add(box((0, ys, 0), (2 * half_x * 0.9, _thin(rng, 0.02, 0.04), 2 * half_z * 0.9)), shelf_col)


def _ladder(rng, assembly: Assembly) -> None:
    """Two rails joined by repeated rungs or slats: standing on feet, leaning as an A-frame pair,
    or curved; rungs round or flat."""
    rail_col, rung_col = _colours(rng, 2)
    h = uniform(rng, 0.9, 1.9)
    w = uniform(rng, 0.3, 0.8)
    t = _thin(rng, 0.025, 0.06)
    rungs = int(rng.integers(3, 11))
    flat = rng.random() < 0.4
    form = pick(rng, ["standing", "aframe", "curved"])
    lean = uniform(rng, 0.25, 0.5) * h if form == "aframe" else 0.0
    sides = (1, -1) if form == "aframe" else (1,)
    for side in sides:
        bottom_x = side * lean
        bow = uniform(rng, 0.1, 0.3) if form == "curved" else 0.0
        for z in (-w / 2, w / 2):
            ys = np.linspace(0, h, 6 if bow else 2)
            xs = bottom_x * (1 - ys / h) + bow * np.sin(ys / h * np.pi)
            for k in range(len(ys) - 1):
                assembly.add(_rod((xs[k], ys[k], z), (xs[k + 1], ys[k + 1], z), t, not flat), rail_col)
        for y in np.linspace(h * 0.1, h * 0.9, rungs):
            x = bottom_x * (1 - y / h) + bow * np.sin(y / h * np.pi)
            if flat:
                assembly.add(box((x, y, 0), (t * 3, _thin(rng, 0.02, 0.03), w)), rung_col)
            else:
                assembly.add(_rod((x, y, -w / 2), (x, y, w / 2), t * 0.7, True), rung_col)
    if form == "standing":
        foot = uniform(rng, 0.2, 0.5)
        for z in (-w / 2, w / 2):
            assembly.add(_rod((-foot, t / 2, z), (foot, t / 2, z), t * 1.2, False), rail_col)
    elif form == "aframe":
        assembly.add(box((0, h, 0), (t * 4, t * 1.5, w + t)), rung_col)


def _extrusion(rng, assembly: Assembly) -> None:
    """A profile (star, L, U, T, cross or gear) extruded upright or lying, with a hole through it,
    optionally a chamfered or rounded copy as a second tier, on a plinth or feet."""
    main_col, second_col, base_col = _colours(rng)
    kind = pick(rng, ["star", "L", "U", "T", "cross", "gear"])
    s = uniform(rng, 0.5, 1.0)
    a, b = uniform(rng, 0.15, 0.45) * s, s
    if kind in ("star", "gear"):
        n = int(rng.integers(5, 13))
        ang = np.linspace(0, 2 * np.pi, 2 * n, endpoint=False)
        radii = np.where(np.arange(2 * n) % 2 == 0, s, s * uniform(rng, 0.45, 0.85))
        poly = np.stack([radii * np.cos(ang), radii * np.sin(ang)], 1)
        if kind == "gear":
            poly = np.repeat(poly, 2, axis=0) * np.tile([[1.0], [0.97]], (2 * n, 1))
    elif kind == "L":
        poly = np.array([(-b, -b), (b, -b), (b, -b + 2 * a), (-b + 2 * a, -b + 2 * a), (-b + 2 * a, b), (-b, b)])
    elif kind == "U":
        poly = np.array(
            [
                (-b, -b),
                (b, -b),
                (b, b),
                (b - 2 * a, b),
                (b - 2 * a, -b + 2 * a),
                (-b + 2 * a, -b + 2 * a),
                (-b + 2 * a, b),
                (-b, b),
            ]
        )
    elif kind == "T":
        poly = np.array(
            [(-a, -b), (a, -b), (a, b - 2 * a), (b, b - 2 * a), (b, b), (-b, b), (-b, b - 2 * a), (-a, b - 2 * a)]
        )
    else:
        poly = np.array(
            [(-a, -b), (a, -b), (a, -a), (b, -a), (b, a), (a, a), (a, b), (-a, b), (-a, a), (-b, a), (-b, -a), (-a, -a)]
        )
    depth = uniform(rng, 0.05, 0.6)
    upright = rng.random() < 0.6
    lift = _thin(rng, 0.03, 0.1)
    shift = -poly[:, 1].min() + lift - 0.01
    if upright:  # profile in the x-y plane, standing on its lowest point
        poly = poly + (0, shift)
        solid = extrude(poly, "xy", -depth / 2, depth / 2)
    else:
        solid = extrude(poly, "xz", lift - 0.01, lift - 0.01 + depth)
    assembly.add(solid, main_col)
    if rng.random() < 0.6:  # a hole through the profile, in its thickest bar
        r = a * uniform(rng, 0.3, 0.7)
        centre = {"L": (-b + a, -b + a), "U": (0.0, -b + a), "T": (0.0, b - a)}.get(kind, (0.0, 0.0))
        u, v = centre[0], centre[1] + (shift if upright else 0.0)
        if upright:
            assembly.cut(cyl((u, v, -depth), (u, v, depth), r, seg=20), second_col)
        else:
            assembly.cut(cyl((u, 0, v), (u, lift + depth + 0.1, v), r, seg=20), second_col)
    base = pick(rng, ["plinth", "feet", "none"])
    span = np.ptp(poly[:, 0])
    if base == "plinth" or (base == "none" and upright):
        assembly.add(
            _block(rng, (poly[:, 0].mean(), lift / 2, 0), (span * 0.8, lift, max(depth, 0.2) * 1.5), "bevelled"),
            base_col,
        )
    elif base == "none":  # lying: a smaller second tier on top
        c = poly.mean(0)
        tier = c + (poly - c) * uniform(rng, 0.5, 0.8)
        top = lift - 0.01 + depth
        assembly.add(extrude(tier, "xz", top - 0.01, top + uniform(rng, 0.03, 0.3)), second_col)
    elif base == "feet":
        for x in (poly[:, 0].min() * 0.6, poly[:, 0].max() * 0.6):
            assembly.add(sphere((x, lift / 2, 0), lift * 0.8, 12), base_col)
        assembly.add(box((0, lift * 0.5 + 0.005, 0), (span * 0.6, lift + 0.01, lift)), base_col)


def _ring_spokes(rng, assembly: Assembly) -> None:
    """A rim (torus or flat band) with a hub and thin spokes, upright on a stand or lying on
    legs; spokes evenly spaced or irregular."""
    rim_col, spoke_col, stand_col = _colours(rng)
    R = uniform(rng, 0.4, 0.8)
    rim_r = _thin(rng, 0.02, 0.06)
    hub_r = uniform(rng, 0.05, 0.15)
    spokes = int(rng.integers(3, 13))
    upright = rng.random() < 0.6
    y = R + rim_r + uniform(rng, 0.05, 0.5) if upright else uniform(rng, 0.2, 0.8)
    axis = "x" if upright else "y"
    c = np.array([0.0, y, 0.0])
    if rng.random() < 0.6:
        assembly.add(torus(c, R, rim_r, axis, seg=48, seg_r=10), rim_col)
    else:
        band = _thin(rng, 0.05, 0.2)
        e = np.array([band / 2, 0, 0]) if upright else np.array([0, band / 2, 0])
        assembly.add(cyl(c - e, c + e, R + rim_r, seg=48), rim_col)
        assembly.cut(cyl(c - 2 * e, c + 2 * e, R - rim_r, seg=48), spoke_col)
    e = np.array([1.0, 0, 0]) if upright else np.array([0, 1.0, 0])
    hub_len = uniform(rng, 0.05, 0.25)
    assembly.add(cyl(c - e * hub_len / 2, c + e * hub_len / 2, hub_r, seg=24), spoke_col)
    g = _thin(rng, 0.02, 0.04)
    irregular = rng.random() < 0.3
    phase = uniform(rng, 0, 2 * np.pi)
    for i in range(spokes):
        a = phase + 2 * np.pi * i / spokes + (uniform(rng, -0.3, 0.3) if irregular else 0.0)
        d = np.array([0, np.cos(a), np.sin(a)]) if upright else np.array([np.cos(a), 0, np.sin(a)])
        assembly.add(_rod(c + d * hub_r * 0.5, c + d * R, g, rng.random() < 0.7), spoke_col)
    if upright:  # a fork from the hub down to a foot
        t = _thin(rng, 0.03, 0.06)
        foot = uniform(rng, 0.3, 0.7)
        for sx in (-1, 1):
            x = sx * (hub_len / 2 + t)
            assembly.add(_rod((x, y, 0), (x, t / 2, 0), t, False), stand_col)
            assembly.add(_rod((x, t / 2, -foot), (x, t / 2, foot), t, False), stand_col)
        assembly.add(cyl((-hub_len / 2 - 2 * t, y, 0), (hub_len / 2 + 2 * t, y, 0), hub_r * 0.4, seg=12), stand_col)
    elif rng.random() < 0.5:  # legs under the rim
        t = _thin(rng, 0.03, 0.06)
        for i in range(int(rng.integers(3, 5))):
            a = phase + np.pi / spokes + 2 * np.pi * i / max(spokes, 3)
            p = np.array([R * np.cos(a), y, R * np.sin(a)])
            assembly.add(_rod(p * (1, 0, 1), p, t, rng.random() < 0.5), stand_col)
    else:  # a support under the hub (legs, an A-frame, a sled, a column or side panels: _supports)
        _supports(rng, assembly, R * 0.7, R * 0.7, y - hub_len / 2, stand_col)


GRAMMARS = {
    "frame_panels": _frame_panels,
    "stacked_blocks": _stacked_blocks,
    "rod_lattice": _rod_lattice,
    "shell_cutouts": _shell_cutouts,
    "pedestal": _pedestal,
    "arch": _arch,
    "plate_on_supports": _plate_on_supports,
    "ladder": _ladder,
    "extrusion": _extrusion,
    "ring_spokes": _ring_spokes,
}


def build(rng, assembly: Assembly) -> str:
    """One object of a grammar drawn uniformly; returns the grammar's name (the variant)."""
    assembly.largest_body_only = True
    name = pick(rng, list(GRAMMARS))
    GRAMMARS[name](rng, assembly)
    return name
