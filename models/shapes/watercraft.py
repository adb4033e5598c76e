"""Watercraft: rowboats and canoes, motorboats, sailboats, cargo ships, warships and submarines.

``build(rng, assembly)`` adds the parts of one object and returns its variant."""

from __future__ import annotations

import numpy as np

from models.shapes.builder import Assembly, pick, uniform
from models.shapes.materials import DARK, GLASS, jitter, metal_rgb, paint_rgb, shaded, wood_rgb
from models.shapes.parts import propeller
from models.shapes.primitives import (
    bar,
    box,
    cyl,
    ellipsoid,
    extrude,
    loft,
    rbox,
    revolve,
    rot_x,
    rot_z,
    transformed,
    tube,
    wing,
)


def _hull_rings(xs, beam, depth, deck, full, vee, m=22, extend=0.0):
    """Hull sections: U-shaped rings closed by the deck line (optionally extended upwards)."""
    t = np.linspace(0.0, 1.0, m)
    rings = []
    for x in xs:
        b, d, dk = beam(x), depth(x), deck(x)
        z = b / 2 * np.cos(np.pi * t)
        prof = (1 - vee) * np.sin(np.pi * t) ** full + vee * (1 - np.abs(np.cos(np.pi * t)))
        y = dk - d * prof
        if extend > 0:
            z = np.concatenate([[z[0]], z, [z[-1]]])
            y = np.concatenate([[dk + extend], y, [dk + extend]])
        rings.append(np.stack([np.full(len(z), x), y, z], 1))
    return rings


def _submarine(rng, assembly: Assembly):
    """A submarine: hull of revolution, sail with planes, cross of rudders, propeller."""
    R = uniform(rng, 0.1, 0.15)
    col = jitter(rng, pick(rng, [(40, 42, 46), (70, 74, 80), (30, 34, 40)]), 5)
    nose = uniform(rng, 0.15, 0.3)
    prof = [(0.0, -1.0)]
    for yv in np.linspace(-1.0, 1.0, 30):
        if yv > 1 - nose:
            sv = (yv - (1 - nose)) / nose
            r = R * np.sqrt(max(1 - sv**2, 0.0))
        elif yv < -0.45:
            sv = (-0.45 - yv) / 0.55
            r = R * (1 - sv**1.6) + 0.02 * sv
        else:
            r = R
        prof.append((max(r, 0.012), float(yv)))
    prof.append((0.0, 1.0))
    assembly.add(revolve(prof, "x", (0, 0, 0), 32), col)
    xs_ = uniform(rng, 0.05, 0.35)
    sl, sh = uniform(rng, 0.2, 0.32), uniform(rng, 0.14, 0.22)
    assembly.add(rbox((xs_, R + sh / 2 - 0.02, 0), (sl, sh + 0.04, uniform(rng, 0.05, 0.08)), 0.025, "y"), col)
    fin = wing(0.1, 0.12, 0.6, 0.1, 10).translate((xs_ + 0.03, R + sh * 0.6, 0))
    assembly.add(fin, col)
    assembly.add(fin.mirror((0, 0, 1)), col)
    for a in (0, 90, 180, 270):
        f = wing(0.14, R + 0.12, 0.6, 0.1, 25, 0)
        assembly.add(transformed(f, rot_x(a), (-0.85, 0, 0)), col)
    propeller(assembly, rng, (-1.0, 0, 0), int(rng.integers(5, 8)), 0.1, (150, 120, 70), (150, 120, 70), 0.03)


def _rowboat_fittings(
    rng, assembly: Assembly, beam, canoe, deck, deck_col, depth, double_ender, full, hull_col, variant, vee, xs
):
    """Open rowboat / canoe: the hull hollowed to a shell of thickness t, thwarts, sometimes oars;
    returns the variant."""
    t = uniform(rng, 0.022, 0.03)
    ok = np.array([beam(x) > 2 * t + 0.05 for x in xs])
    xi = xs[ok & (xs > -1 + t)]
    if not double_ender:
        xi = np.concatenate([[-1 + t], xi])
    inner = loft(_hull_rings(xi, lambda x: beam(x) - 2 * t, lambda x: depth(x) - t, deck, full, vee, extend=0.3))
    assembly.cut(inner, deck_col if rng.random() < 0.5 else shaded(hull_col, 0.85))
    for xt in np.linspace(-0.5, 0.4, int(rng.integers(2, 4))):
        assembly.add(box((xt, deck(xt) - 0.05, 0), (0.08, 0.022, beam(xt) - 0.01)), deck_col)
    variant += "/canoe" if canoe else ""
    if rng.random() < 0.5:
        xo = uniform(rng, -0.2, 0.1)
        for sz in (-1, 1):
            a = np.array([xo - 0.15, deck(xo) + 0.02, sz * 0.02])
            b = np.array([xo + 0.35, deck(xo) - 0.15, sz * (beam(xo) / 2 + 0.5)])
            assembly.add(cyl(a, b, 0.013, seg=8), deck_col)
            assembly.add(bar(b - (b - a) * 0.25, b, 0.07, 0.02), deck_col)  # oar blade
            assembly.add(
                cyl(
                    (xo, deck(xo) - 0.01, sz * beam(xo) / 2 * 0.97),
                    (xo, deck(xo) + 0.04, sz * beam(xo) / 2 * 0.97),
                    0.012,
                    seg=8,
                ),
                DARK,
            )
    return variant


def _sailboat_rig(rng, assembly: Assembly, B, D, bottom_col, deck, depth, fb, sup_col, variant):
    """Sailboat cabin, mast, boom and (sometimes) sails; returns the variant."""
    cl = uniform(rng, 0.4, 0.7)
    cx = uniform(rng, -0.35, -0.05)
    ch = uniform(rng, 0.06, 0.1)
    cw = B * uniform(rng, 0.5, 0.65)
    assembly.add(rbox((cx, fb + ch / 2, 0), (cl, ch, cw), cw / 2.5, "y"), sup_col)
    for sz in (-1, 1):
        assembly.add(box((cx, fb + ch * 0.6, sz * cw / 2 * 0.96), (cl * 0.6, ch * 0.3, 0.02)), GLASS)
    xm = cx + cl / 2 + uniform(rng, 0.02, 0.15)
    hm = uniform(rng, 1.1, 1.7)
    mr = uniform(rng, 0.014, 0.02)
    mast_col = metal_rgb(rng, [0, 1, 5])
    assembly.add(cyl((xm, fb - 0.02, 0), (xm, fb + hm, 0), mr, mr * 0.7, 12), mast_col)
    yb = fb + uniform(rng, 0.12, 0.2)
    lb = uniform(rng, 0.55, 0.85)
    assembly.add(cyl((xm, yb, 0), (xm - lb, yb, 0), 0.013, seg=10), mast_col)
    yr_ = deck(-0.92) - depth(-0.92)
    assembly.add(box((-0.92, yr_ - 0.04, 0), (0.08, 0.2, 0.02)), bottom_col)
    kl = uniform(rng, 0.25, 0.4)
    kd = uniform(rng, 0.2, 0.35)
    kp = [
        (0.1 + kl / 2, 0.0),
        (0.1 - kl / 2, 0.0),
        (0.1 - kl / 2 - 0.08, -D - kd),
        (0.1 + kl / 2 - 0.15, -D - kd),
    ]
    xk = xm - 0.4
    yk = deck(xk + 0.1) - depth(xk + 0.1) + 0.03
    assembly.add(extrude(np.asarray(kp) + (xk, yk), "xy", -0.018, 0.018), bottom_col)
    if rng.random() < 0.5:
        assembly.add(ellipsoid((xk + 0.1 - 0.1, yk - D - kd + 0.03, 0), (0.14, 0.035, 0.035), 12), DARK)
    sail_col = jitter(rng, pick(rng, [(245, 245, 240), (240, 235, 215), (230, 230, 230)]), 5)
    if rng.random() < 0.8:
        main = [
            (xm - 0.005, yb + 0.02),
            (xm - 0.005, fb + hm - 0.04),
            (xm - lb + 0.03, yb + 0.02),
        ]
        assembly.add(extrude(np.asarray(main), "xy", -0.011, 0.011), sail_col)
        xb = 0.97
        jib = [
            (xm + 0.02, fb + 0.06),
            (xm + 0.01, fb + hm * 0.8),
            (xb - 0.04, deck(xb - 0.04) + 0.03),
        ]
        assembly.add(extrude(np.asarray(jib), "xy", -0.011, 0.011), sail_col)
        variant += "/sails"
    else:
        assembly.add(cyl((xm, fb + hm * 0.9, 0), (0.95, deck(0.95), 0), 0.01, seg=8), mast_col)
        variant += "/bare"
    return variant


def _motorboat_cabin(rng, assembly: Assembly, beam, deck, fb, sup_col):
    """Motorboat cabin with windscreen and drive."""
    n = int(rng.integers(1, 4))
    x_c, l_c = uniform(rng, -0.4, -0.1), uniform(rng, 0.6, 0.95)
    y = fb
    for i in range(n):
        h = uniform(rng, 0.08, 0.13)
        w = min(beam(x_c), beam(x_c + l_c / 2)) * (uniform(rng, 0.7, 0.85) - 0.08 * i)
        c = (x_c - 0.05 * i, y + h / 2, 0)
        assembly.add(rbox(c, (l_c, h, w), w / 3, "y"), sup_col)
        assembly.add(
            rbox((c[0] + 0.01, y + h * 0.6, 0), (l_c * 0.9, h * 0.35, w + 0.012), w / 3, "y"),
            GLASS,
        )
        y += h - 0.005
        l_c *= uniform(rng, 0.55, 0.8)
    assembly.add(
        cyl((x_c - 0.1, y - 0.01, 0), (x_c - 0.1, y + uniform(rng, 0.1, 0.2), 0), 0.015, seg=10),
        metal_rgb(rng, [1, 5]),
    )
    rail = [(x, deck(x) + 0.06, beam(x) / 2 - 0.015) for x in np.linspace(-0.95, 0.9, 8)]
    for sz in (-1, 1):
        pts = [(p[0], p[1], sz * p[2]) for p in rail]
        assembly.add(tube(pts, 0.01, 8), metal_rgb(rng, [1]))
        for p in pts[::2]:
            assembly.add(cyl((p[0], p[1] - 0.09, p[2]), p, 0.01, seg=8), metal_rgb(rng, [1]))


def _hull_proportions(rng, kind):
    """Beam B, depth D, freeboard fb, fullness, vee, sheer, transom ratio tr and bow exponent
    bow_k of a kind's hull, and whether a rowboat is a (double-ended) canoe."""
    canoe = False
    if kind == "sailboat":
        B, D, fb, full, vee, sheer = (
            uniform(rng, 0.42, 0.6),
            uniform(rng, 0.1, 0.16),
            uniform(rng, 0.08, 0.13),
            0.7,
            uniform(rng, 0.2, 0.5),
            0.03,
        )
        tr, bow_k = uniform(rng, 0.5, 0.8), uniform(rng, 1.6, 2.4)
    elif kind == "motorboat":
        B, D, fb, full, vee, sheer = (
            uniform(rng, 0.48, 0.66),
            uniform(rng, 0.1, 0.16),
            uniform(rng, 0.12, 0.18),
            0.5,
            uniform(rng, 0.4, 0.7),
            0.06,
        )
        tr, bow_k = uniform(rng, 0.75, 0.95), uniform(rng, 1.5, 2.2)
    elif kind == "ship":
        B, D, fb, full, vee, sheer = (
            uniform(rng, 0.24, 0.34),
            uniform(rng, 0.1, 0.15),
            uniform(rng, 0.1, 0.16),
            0.3,
            0.05,
            0.04,
        )
        tr, bow_k = uniform(rng, 0.7, 0.95), uniform(rng, 2.5, 4.0)
    else:
        canoe = rng.random() < 0.4
        B = uniform(rng, 0.3, 0.4) if canoe else uniform(rng, 0.5, 0.75)
        D, fb, full, vee, sheer = (
            uniform(rng, 0.14, 0.22),
            uniform(rng, 0.06, 0.1),
            0.8,
            0.2,
            0.1 if canoe else 0.06,
        )
        tr, bow_k = (0.0, 2.0) if canoe else (uniform(rng, 0.35, 0.6), uniform(rng, 1.5, 2.2))
    return B, D, bow_k, canoe, fb, full, sheer, tr, vee


def _ship_superstructure(rng, assembly: Assembly, beam, fb, hull_col, sup_col):
    """A cargo ship, liner or warship above the deck: superstructure, funnel, mast, then
    containers, boats or guns; returns which."""
    sub = pick(rng, ["cargo", "liner", "warship"])
    if sub == "warship":
        grey = jitter(rng, (130, 136, 142), 6)
        assembly.ops = [(k, m, grey if c == hull_col else c) for k, m, c in assembly.ops]
        sup_col = grey
    xs0 = uniform(rng, -0.75, -0.5) if sub == "cargo" else uniform(rng, -0.4, -0.1)
    ls = uniform(rng, 0.2, 0.35) if sub == "cargo" else uniform(rng, 0.5, 0.9)
    n = int(rng.integers(2, 5))
    y = fb
    for i in range(n):
        h = uniform(rng, 0.05, 0.09)
        w = beam(xs0) * (0.85 - 0.08 * i)
        assembly.add(box((xs0, y + h / 2, 0), (ls, h, w)), sup_col)
        assembly.add(box((xs0 + 0.004, y + h * 0.6, 0), (ls - 0.02, h * 0.3, w + 0.01)), GLASS)
        y += h - 0.004
        top_l = ls
        ls *= uniform(rng, 0.7, 0.95)
    fun_col = pick(rng, [(200, 40, 30), (30, 30, 34), (230, 190, 40), sup_col])
    fh = uniform(rng, 0.12, 0.22)
    assembly.add(
        transformed(
            ellipsoid((0, 0, 0), (1, 1, 1), 16).scale((0.08, fh, 0.05)) ^ box((0, fh / 2, 0), (1, fh, 1)),
            rot_z(10),
            (xs0 - 0.02, y - 0.02, 0),
        ),
        fun_col,
    )
    assembly.add(cyl((xs0 + 0.05, y, 0), (xs0 + 0.05, y + uniform(rng, 0.15, 0.3), 0), 0.012, seg=8), DARK)
    if sub == "cargo":
        x = xs0 + 0.25
        while x < 0.7:
            nz = int(beam(x) / 0.08)
            nh = int(rng.integers(1, 4))
            for iz in range(nz):
                for ih in range(nh):
                    zc = -beam(x) / 2 + 0.04 + iz * 0.08 + 0.005
                    assembly.add(
                        box((x, fb + 0.008 + 0.04 * ih + 0.021, zc), (0.16, 0.042, 0.075)),
                        paint_rgb(rng),
                    )
            x += 0.18
    elif sub == "warship":
        for xt in (0.45, xs0 - 0.35):
            assembly.add(cyl((xt, fb, 0), (xt, fb + 0.05, 0), 0.07, 0.06, 16), sup_col)
            sgn = 1 if xt > 0 else -1
            for sz in (-0.02, 0.02):
                assembly.add(cyl((xt, fb + 0.03, sz), (xt + sgn * 0.25, fb + 0.04, sz), 0.012, seg=8), DARK)
        assembly.add(cyl((xs0, y, 0), (xs0, y + 0.35, 0), 0.015, seg=8), DARK)
        assembly.add(box((xs0, y + 0.28, 0), (0.03, 0.03, 0.2)), DARK)
    else:
        assembly.add(
            cyl((xs0 + top_l * 0.3, y - 0.02, 0), (xs0 + top_l * 0.3, y + 0.2, 0), 0.013, seg=8),
            DARK,
        )
    return sub


def build(rng, assembly: Assembly) -> str:
    kind = pick(
        rng,
        ["sailboat", "motorboat", "ship", "rowboat", "submarine"],
        [0.26, 0.24, 0.24, 0.14, 0.12],
    )
    if kind == "submarine":
        _submarine(rng, assembly)
        return kind
    hull_col = jitter(
        rng,
        pick(
            rng,
            [
                (240, 240, 240),
                (30, 40, 70),
                (200, 30, 30),
                (245, 245, 235),
                (120, 125, 130),
                (20, 20, 24),
            ],
        ),
        6,
    )
    bottom_col = jitter(rng, pick(rng, [(170, 40, 35), (30, 30, 34), (60, 90, 150), hull_col]), 6)
    deck_col = wood_rgb(rng) if rng.random() < 0.5 else jitter(rng, (225, 225, 220), 8)
    sup_col = jitter(rng, (240, 240, 240), 6) if rng.random() < 0.7 else jitter(rng, hull_col, 6)
    B, D, bow_k, canoe, fb, full, sheer, tr, vee = _hull_proportions(rng, kind)
    smax = uniform(rng, 0.4, 0.55)
    double_ender = kind == "rowboat" and canoe

    def beam(x):
        sv = (x + 1) / 2
        if double_ender:
            return max(B * max(1 - abs(2 * sv - 1) ** 2.0, 0.0) ** 0.6, 0.012)
        if sv >= smax:
            uu = (sv - smax) / (1 - smax)
            return max(B * max(1 - uu**bow_k, 0.0) ** 0.5, 0.012)
        uu = (smax - sv) / smax
        return B * (1 - (1 - tr) * uu**2)

    def depth(x):
        sv = (x + 1) / 2
        return D * (1 - 0.75 * max(0.0, (sv - 0.7) / 0.3) ** 1.5) * (1 - 0.3 * max(0.0, (0.15 - sv) / 0.15))

    def deck(x):
        if double_ender:
            return fb + sheer * abs(x) ** 3
        return fb + sheer * ((x + 1) / 2) ** 3

    u = np.linspace(0, 1, 28)
    xs = -1 + 2 * (1 - np.cos(np.pi * u)) / 2
    hull = loft(_hull_rings(xs, beam, depth, deck, full, vee))
    above, below = hull.split_by_plane((0, 1, 0), 0.0)
    assembly.add(above, hull_col)
    assembly.add(below, bottom_col)
    variant = kind
    if kind == "rowboat":
        variant = _rowboat_fittings(
            rng, assembly, beam, canoe, deck, deck_col, depth, double_ender, full, hull_col, variant, vee, xs
        )
        return variant
    # deck plate
    xd = np.linspace(-1, 0.98, 24)
    deck_poly = [(x, beam(x) / 2 - 0.01) for x in xd] + [(x, -(beam(x) / 2 - 0.01)) for x in xd[::-1]]
    assembly.add(extrude(np.asarray(deck_poly), "xz", fb - 0.02, fb + 0.012), deck_col)
    if kind == "sailboat":
        variant = _sailboat_rig(rng, assembly, B, D, bottom_col, deck, depth, fb, sup_col, variant)
        return variant
    if kind == "motorboat":
        _motorboat_cabin(rng, assembly, beam, deck, fb, sup_col)
        return variant
    # ship
    sub = _ship_superstructure(rng, assembly, beam, fb, hull_col, sup_col)
    return f"{variant}/{sub}"
