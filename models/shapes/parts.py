"""Part builders shared by several categories: splayed legs, propellers."""

from __future__ import annotations

import numpy as np

from models.shapes.builder import Assembly, uniform
from models.shapes.materials import RGB
from models.shapes.primitives import Vec, box, cyl, rot_x, rot_y, sq_post, transformed, vec


def splayed_legs(rng, assembly: Assembly, pts_top, y_bot, thick, col, round_, taper, splay, seg=14):
    """Four (or more) legs from their top points down to y_bot, splayed outwards in plan."""
    bottoms = []
    for p in pts_top:
        p = vec(p)
        out = np.array([np.sign(p[0]), 0.0, np.sign(p[2])]) * splay
        b = np.array([p[0], y_bot, p[2]]) + out
        if round_:
            assembly.add(cyl(b, p, thick / 2 * taper, thick / 2, seg), col)
        else:
            assembly.add(sq_post(b, p, thick * taper, thick), col)
        bottoms.append(b)
    return bottoms


def propeller(assembly: Assembly, rng, c: Vec, nb: int, Lb: float, col: RGB, hub_col: RGB, hub_r: float):
    """Spinner plus nb pitched blades in the y-z plane, facing +x, at c."""
    c = vec(c)
    assembly.add(cyl(c - (0.02, 0, 0), c + (0.07, 0, 0), hub_r, 0.005, 16), hub_col)
    ph = uniform(rng, 0, 180)
    pitch = uniform(rng, 15, 30)
    bw = uniform(rng, 0.035, 0.05)
    for i in range(nb):
        blade = box((0, hub_r * 0.5 + Lb / 2, 0), (0.02, Lb, bw), rot_y(pitch))
        assembly.add(transformed(blade, rot_x(ph + 360.0 * i / nb), c + (0.015, 0, 0)), col)
