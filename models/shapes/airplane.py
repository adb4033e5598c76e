"""Airplanes: airliners (2 or 4 engines), business jets, fighters and propeller planes; from the
second extension's seeds also biplanes, strut-braced high wings, gliders and twin-boom pushers.

``build(rng, assembly)`` adds the parts of one object and returns its variant."""

from __future__ import annotations

import numpy as np

from models.shapes.builder import Assembly, pick, sometimes, uniform
from models.shapes.materials import DARK, GLASS, RGB, RUBBER, jitter, metal_rgb, paint_rgb, shaded
from models.shapes.parts import propeller
from models.shapes.primitives import (
    Manifold,
    bar,
    box,
    cyl,
    cyl_axis,
    ellipsoid,
    loft,
    revolve,
    rot_x,
    transformed,
    vec,
    wing,
)


def _fuselage(x0, x1, R, nose_len, nose_pow, tail_len, tail_r, tail_up, ysq=1.0, n=30, m=24):
    """Loft of a fuselage along x (tail at x0, nose at x1) with an upswept tail cone."""
    u = np.linspace(0.0, 1.0, n)
    xs = x0 + (x1 - x0) * (1 - np.cos(np.pi * u)) / 2
    th = np.linspace(0, 2 * np.pi, m, endpoint=False)
    rings = []
    for x in xs:
        r, yc = R, 0.0
        if x > x1 - nose_len:
            s = min((x - (x1 - nose_len)) / nose_len, 1.0)
            r = R * max((1 - s**nose_pow), 0.0) ** (1 / nose_pow)
            r = max(r, 0.05 * R)
        elif x < x0 + tail_len:
            s = (x0 + tail_len - x) / tail_len
            r = R - (R - tail_r) * s**1.3
            yc = tail_up * (R - r)
        rings.append(np.stack([np.full(m, x), yc + r * ysq * np.sin(th), r * np.cos(th)], 1))
    return loft(rings)


def _tail_y(x, x0, R, tail_len, tail_r, tail_up):
    if x >= x0 + tail_len:
        return 0.0, R
    s = (x0 + tail_len - x) / tail_len
    r = R - (R - tail_r) * s**1.3
    return tail_up * (R - r), r


def _nacelle(c, Ln, Rn, col, fan_col, seg=24) -> list[tuple[Manifold, RGB, str]]:
    prof = [
        (0, -Ln / 2),
        (Rn * 0.55, -Ln / 2),
        (Rn * 0.95, -Ln * 0.2),
        (Rn, Ln * 0.3),
        (Rn * 0.92, Ln / 2),
        (0, Ln / 2),
    ]
    body = revolve(prof, "x", c, seg)
    cut = cyl_axis(vec(c) + (Ln / 2, 0, 0), "x", 0.05, Rn * 0.75, seg=seg)
    spinner = cyl(vec(c) + (Ln / 2 - 0.03, 0, 0), vec(c) + (Ln / 2 - 0.005, 0, 0), Rn * 0.3, 0.004, 12)
    return [(body, col, "add"), (cut, fan_col, "cut"), (spinner, shaded(col, 0.8), "add")]


def _airliner_engines(rng, assembly: Assembly, R, body, le_at, metal, span, variant):
    """Two or four podded engines under the wings (nacelles on pylons)."""
    ne = 2 if rng.random() < 0.7 else 4
    fr = [uniform(rng, 0.3, 0.4)] if ne == 2 else [uniform(rng, 0.28, 0.35), uniform(rng, 0.58, 0.68)]
    Ln, Rn = uniform(rng, 0.22, 0.32), R * uniform(rng, 0.5, 0.75)
    for f in fr:
        for sz in (-1, 1):
            z = f * span
            xl, yl, c = le_at(z)
            cn = (xl + Ln * uniform(rng, 0.05, 0.3), yl - Rn - 0.035, sz * z)
            for m, col, op in _nacelle(cn, Ln, Rn, metal if rng.random() < 0.3 else body, DARK):
                (assembly.add if op == "add" else assembly.cut)(m, col)
            assembly.add(
                bar(
                    (cn[0] - Ln * 0.3, cn[1] + Rn * 0.6, cn[2]),
                    (xl - 0.35 * c, yl, cn[2]),
                    0.02,
                    0.04,
                ),
                body,
            )
    variant += f"/{ne}eng"
    return variant


def _bizjet_engines(rng, assembly: Assembly, R, body, tail_len, tail_r, tail_up, x0):
    """Two engines on the rear fuselage, on short pylons."""
    Ln, Rn = uniform(rng, 0.2, 0.26), R * uniform(rng, 0.5, 0.65)
    xe = x0 + tail_len + uniform(rng, -0.05, 0.08)
    ye, re = _tail_y(xe, x0, R, tail_len, tail_r, tail_up)
    for sz in (-1, 1):
        cn = (xe, ye + re * 0.3, sz * (re + Rn + 0.04))
        for m, col, op in _nacelle(cn, Ln, Rn, body, DARK):
            (assembly.add if op == "add" else assembly.cut)(m, col)
        assembly.add(
            bar((xe - 0.03, ye + re * 0.3, 0), (xe - 0.03, ye + re * 0.3, cn[2]), 0.025, 0.03),
            body,
        )


def _propeller_engines(rng, assembly: Assembly, R, body, le_at, span, x1, xw, variant):
    """A nose propeller, or two wing nacelles with propellers (twin)."""
    nb = int(rng.integers(2, 5))
    pcol = pick(rng, [DARK, (40, 40, 44), (180, 180, 185)])
    if rng.random() < 0.5:
        _nose_propeller(rng, assembly, R, body, x1, nb, pcol)
        variant += "/nose"
    else:
        Ln, Rn = uniform(rng, 0.2, 0.28), R * uniform(rng, 0.45, 0.6)
        z = uniform(rng, 0.25, 0.35) * span
        for sz in (-1, 1):
            xl, yl, c = le_at(z)
            cn = np.array([xl - c * 0.3 + Ln / 2, yl, sz * z])
            assembly.add(
                revolve(
                    [
                        (0, -Ln / 2),
                        (Rn * 0.6, -Ln / 2),
                        (Rn, 0),
                        (Rn * 0.9, Ln / 2),
                        (0, Ln / 2),
                    ],
                    "x",
                    cn,
                    20,
                ),
                body,
            )
            propeller(
                assembly,
                rng,
                cn + (Ln / 2, 0, 0),
                nb,
                uniform(rng, 0.14, 0.2),
                pcol,
                shaded(body, 0.8),
                Rn * 0.5,
            )
        variant += "/twin"
    if rng.random() < 0.5:
        _fixed_gear(assembly, R, xw, x1)
    return variant


def _nose_propeller(rng, assembly: Assembly, R, body, x1, nb, pcol):
    """A spinner cowl at the nose (x1) and an nb-bladed propeller."""
    assembly.add(cyl((x1 - 0.03, 0, 0), (x1 + 0.06, 0, 0), R * 0.45, 0.006, 16), shaded(body, 0.8))
    propeller(assembly, rng, (x1 + 0.0, 0, 0), nb, uniform(rng, 0.18, 0.26), pcol, shaded(body, 0.8), R * 0.3)


def _fixed_gear(assembly: Assembly, R, xw, x1):
    """A fixed tricycle landing gear: two main legs with wheels behind the wing's quarter chord
    (xw), one nose leg 0.2 behind the nose (x1)."""
    for sz in (-1, 1):
        base = np.array([xw - 0.05, -R * 0.7, sz * R * 0.6])
        foot = np.array([xw - 0.05, -R - 0.14, sz * (R + 0.1)])
        assembly.add(cyl(base, foot, 0.012, seg=8), DARK)
        assembly.add(cyl_axis(foot, "z", 0.03, 0.04, seg=16), RUBBER)
    assembly.add(cyl((x1 - 0.2, -R * 0.7, 0), (x1 - 0.2, -R - 0.12, 0), 0.012, seg=8), DARK)
    assembly.add(cyl_axis((x1 - 0.2, -R - 0.12, 0), "z", 0.025, 0.035, seg=16), RUBBER)


def _civil_colours(rng) -> tuple[RGB, RGB, RGB]:
    """Body, wing and tail colours of a civil airplane: white to light grey, grey wings and a
    painted tail now and then."""
    body = jitter(rng, pick(rng, [(240, 240, 242), (225, 228, 232), (200, 204, 210), (250, 250, 250)]), 4)
    wing_col = jitter(rng, (190, 194, 200), 6) if rng.random() < 0.6 else body
    tail_col = paint_rgb(rng) if rng.random() < 0.6 else body
    return body, wing_col, tail_col


def _fighter_engines(rng, assembly: Assembly, R, body, le_at, span, tail_r, x0, xw):
    """Exhaust nozzles at the tail and air intakes on the fuselage sides."""
    assembly.cut(cyl_axis((x0, 0, 0), "x", 0.06, tail_r * 0.8, seg=20), DARK)
    if rng.random() < 0.6:
        for sz in (-1, 1):
            assembly.add(
                box((xw + 0.15, -R * 0.1, sz * R * 0.95), (0.45, R * 1.2, R * 0.7)),
                shaded(body, 0.9),
            )
    if rng.random() < 0.4:
        for sz in (-1, 1):
            xl, yl, c = le_at(span * 0.98)
            assembly.add(
                cyl(
                    (xl - c - 0.1, yl, sz * span * 0.98),
                    (xl + 0.15, yl, sz * span * 0.98),
                    0.015,
                    seg=10,
                ),
                (220, 220, 220),
            )


def _proportions(rng, kind):
    """Fuselage radius and shape, main wing planform and position of a kind of airplane."""
    if kind == "airliner":
        R = uniform(rng, 0.07, 0.1)
        nose_len, nose_pow, tail_len, tail_r, tail_up = (
            uniform(rng, 0.14, 0.2),
            2.0,
            uniform(rng, 0.4, 0.5),
            0.15 * R,
            0.8,
        )
        cr, span, taper, tr, sweep, dih = (
            uniform(rng, 0.35, 0.5),
            uniform(rng, 0.75, 1.0),
            uniform(rng, 0.25, 0.4),
            0.12,
            uniform(rng, 25, 35),
            uniform(rng, 3, 7),
        )
        xw, yw = uniform(rng, -0.05, 0.15), -0.55 * R
    elif kind == "fighter":
        R = uniform(rng, 0.08, 0.11)
        nose_len, nose_pow, tail_len, tail_r, tail_up = uniform(rng, 0.35, 0.5), 1.3, 0.15, 0.6 * R, 0.0
        cr, span, taper, tr, sweep, dih = (
            uniform(rng, 0.6, 0.95),
            uniform(rng, 0.55, 0.78),
            uniform(rng, 0.06, 0.25),
            0.05,
            uniform(rng, 35, 58),
            uniform(rng, -4, 0),
        )
        xw, yw = uniform(rng, -0.35, -0.12), 0.0
    elif kind == "prop":
        R = uniform(rng, 0.06, 0.085)
        nose_len, nose_pow, tail_len, tail_r, tail_up = 0.15, 2.0, uniform(rng, 0.4, 0.5), 0.12 * R, 0.7
        cr, span, taper, tr, sweep, dih = (
            uniform(rng, 0.2, 0.3),
            uniform(rng, 0.8, 1.05),
            uniform(rng, 0.5, 1.0),
            0.14,
            uniform(rng, -2, 5),
            uniform(rng, 1, 6),
        )
        xw = uniform(rng, 0.15, 0.35)
        yw = 0.75 * R if rng.random() < 0.5 else -0.6 * R
    else:
        R = uniform(rng, 0.06, 0.08)
        nose_len, nose_pow, tail_len, tail_r, tail_up = (
            0.22,
            1.6,
            uniform(rng, 0.38, 0.45),
            0.15 * R,
            0.6,
        )
        cr, span, taper, tr, sweep, dih = (
            uniform(rng, 0.3, 0.4),
            uniform(rng, 0.6, 0.8),
            uniform(rng, 0.35, 0.5),
            0.11,
            uniform(rng, 25, 35),
            uniform(rng, 2, 5),
        )
        xw, yw = uniform(rng, -0.15, 0.02), -0.55 * R
    return R, cr, dih, nose_len, nose_pow, span, sweep, tail_len, tail_r, tail_up, taper, tr, xw, yw


def _tail(rng, assembly: Assembly, kind, R, x0, tail_len, tail_r, tail_up, tail_col, wing_col):
    """The fin (twin fins on some fighters) and the horizontal tail, at the fuselage's tail (x0);
    a T-tail on business jets and on some propeller planes."""
    fin_h = uniform(rng, 0.25, 0.4) if kind != "fighter" else uniform(rng, 0.18, 0.28)
    fin_c = uniform(rng, 0.25, 0.35) if kind != "fighter" else uniform(rng, 0.2, 0.3)
    fin_sweep = uniform(rng, 35, 50)
    xf = x0 + fin_c * 0.25 + uniform(rng, 0.02, 0.08)
    ty, trr = _tail_y(xf, x0, R, tail_len, tail_r, tail_up)
    t_tail = kind == "bizjet" or (kind == "prop" and rng.random() < 0.3)
    fin_taper = uniform(rng, 0.35, 0.6) if not t_tail else 0.75
    twin = kind == "fighter" and rng.random() < 0.5
    if twin:
        for sz in (-1, 1):
            f = wing(fin_c, fin_h, fin_taper, 0.06, fin_sweep, 0)
            assembly.add(transformed(f, rot_x(sz * 15) @ rot_x(-90), (xf + 0.05, R * 0.5, sz * R * 0.8)), tail_col)
    else:
        f = wing(fin_c, fin_h + trr, fin_taper, 0.1, fin_sweep, 0)
        assembly.add(transformed(f, rot_x(-90), (xf, ty, 0)), tail_col)
    h_span = uniform(rng, 0.25, 0.38) if kind != "fighter" else uniform(rng, 0.22, 0.35)
    h_c = uniform(rng, 0.14, 0.22) if kind != "fighter" else uniform(rng, 0.2, 0.3)
    if t_tail:
        xh = xf - np.tan(np.radians(fin_sweep)) * (fin_h + trr) * 0.95
        yh = ty + fin_h + trr * 0.95
    else:
        xh = x0 + h_c * 0.25 + uniform(rng, 0.03, 0.08)
        yh, _ = _tail_y(xh, x0, R, tail_len, tail_r, tail_up)
    h = wing(
        h_c,
        h_span,
        uniform(rng, 0.35, 0.6),
        0.1,
        uniform(rng, 25, 40) if kind != "prop" else 8,
        0 if t_tail else uniform(rng, 0, 6),
    )
    h = h.translate((xh, yh, 0))
    assembly.add(h, tail_col if t_tail else wing_col)
    assembly.add(h.mirror((0, 0, 1)), tail_col if t_tail else wing_col)


def build(rng, assembly: Assembly) -> str:
    kind = pick(rng, ["airliner", "fighter", "prop", "bizjet"], [0.38, 0.22, 0.24, 0.16])
    if kind == "fighter":
        body = jitter(rng, pick(rng, [(120, 128, 136), (90, 100, 80), (60, 64, 70), (170, 175, 180)]), 8)
        wing_col, tail_col = body, body
    else:
        body, wing_col, tail_col = _civil_colours(rng)
    metal = metal_rgb(rng, [0, 3])
    x0, x1 = -1.0, 1.0
    R, cr, dih, nose_len, nose_pow, span, sweep, tail_len, tail_r, tail_up, taper, tr, xw, yw = _proportions(rng, kind)
    assembly.add(_fuselage(x0, x1, R, nose_len, nose_pow, tail_len, tail_r, tail_up), body)
    # cockpit windows
    if kind == "fighter":
        xc = x1 - nose_len * uniform(rng, 0.75, 0.95)
        assembly.add(ellipsoid((xc, R * 0.75, 0), (uniform(rng, 0.14, 0.2), R * 0.55, R * 0.6), 16), GLASS)
    else:
        xc = x1 - nose_len * 0.55
        assembly.add(
            ellipsoid((xc, R * 0.45, 0), (nose_len * 0.22, R * 0.35, R * 0.75), 16)
            ^ box((xc, R * 0.6, 0), (nose_len, R * 0.5, 2 * R)),
            GLASS,
        )
        if kind == "airliner" and rng.random() < 0.7:
            band = cyl_axis(
                ((x0 + tail_len + xc) / 2 - 0.02, 0, 0),
                "x",
                xc - x0 - tail_len - 0.1,
                R * 1.01,
                seg=24,
            )
            assembly.add(band ^ box((0, R * 0.3, 0), (3, R * 0.14, 3)), GLASS)
    # wings
    w = wing(cr, span, taper, tr, sweep, dih).translate((xw, yw, 0))
    assembly.add(w, wing_col)
    assembly.add(w.mirror((0, 0, 1)), wing_col)

    def le_at(z):  # leading edge x and centre y of the main wing at span z
        c = cr * (1 - (1 - taper) * z / span)
        return xw + 0.25 * c - np.tan(np.radians(sweep)) * z, yw + np.tan(np.radians(dih)) * z, c

    _tail(rng, assembly, kind, R, x0, tail_len, tail_r, tail_up, tail_col, wing_col)
    # engines
    variant = kind
    if kind == "airliner":
        variant = _airliner_engines(rng, assembly, R, body, le_at, metal, span, variant)
    elif kind == "bizjet":
        _bizjet_engines(rng, assembly, R, body, tail_len, tail_r, tail_up, x0)
    elif kind == "prop":
        variant = _propeller_engines(rng, assembly, R, body, le_at, span, x1, xw, variant)
    else:  # fighter
        _fighter_engines(rng, assembly, R, body, le_at, span, tail_r, x0, xw)
    return variant


# ---------------------------------------------------------------------------------------------
# Second extension (seeds >= registry.SECOND_EXTENDED_SEED): light aircraft full of thin parts
# (struts, booms, axles) and long slender wings; none is a fighter, the held-out family.


def _wing_pair(assembly: Assembly, w: Manifold, x, y, col: RGB):
    """A wing across the centre line: the half ``w`` (local frame of :func:`wing`) at (x, y)
    and its mirror image, overlapping over 0.02 at z = 0 so that the two halves are one body."""
    w = w.translate((x, y, -0.01))
    assembly.add(w, col)
    assembly.add(w.mirror((0, 0, 1)), col)


def _floats(rng, assembly: Assembly, R, x_mid, col: RGB):
    """Two seaplane floats under the fuselage, each on a front and a rear strut."""
    length, radius = uniform(rng, 0.9, 1.1), uniform(rng, 0.045, 0.06)
    y, z = -R - uniform(rng, 0.18, 0.24), uniform(rng, 0.2, 0.28)
    profile = [
        (0, -length / 2),
        (radius * 0.3, -length / 2),
        (radius, -length / 6),
        (radius, length / 6),
        (radius * 0.5, 0.42 * length),
        (0, length / 2),
    ]
    for sz in (-1, 1):
        assembly.add(revolve(profile, "x", (x_mid, y, sz * z), 20), col)
        for dx in (-0.22, 0.22):
            top = (x_mid + dx, y + 0.8 * radius, sz * z)
            assembly.add(cyl(top, (x_mid + dx, -0.6 * R, sz * 0.5 * R), 0.011, seg=8), DARK)


def _taildragger_gear(assembly: Assembly, R, x_main, x0, tail_len, tail_r, tail_up):
    """Two main legs ahead of the wing with wheels on a common axle, and a tail skid."""
    feet = []
    for sz in (-1, 1):
        foot = np.array([x_main + 0.05, -R - 0.18, sz * (R + 0.12)])
        assembly.add(cyl((x_main, -0.7 * R, sz * 0.5 * R), foot, 0.012, seg=8), DARK)
        assembly.add(cyl_axis(foot, "z", 0.035, 0.055, seg=16), RUBBER)
        feet.append(foot)
    assembly.add(cyl(feet[0], feet[1], 0.01, seg=8), DARK)
    x_skid = x0 + 0.12
    yc, r = _tail_y(x_skid, x0, R, tail_len, tail_r, tail_up)
    assembly.add(cyl((x_skid, yc - 0.5 * r, 0), (x_skid - 0.05, yc - r - 0.05, 0), 0.008, seg=8), DARK)


def _biplane(rng, assembly: Assembly) -> str:
    """Two stacked straight wings joined by interplane and cabane struts, a nose propeller, a
    tail-dragger gear or floats."""
    body = paint_rgb(rng) if rng.random() < 0.5 else jitter(rng, (235, 230, 215), 6)
    wing_col = jitter(rng, pick(rng, [(235, 230, 215), (200, 60, 50), (230, 200, 60)]), 6)
    x0, x1 = -1.0, 1.0
    R, tail_len = uniform(rng, 0.08, 0.1), uniform(rng, 0.45, 0.55)
    assembly.add(_fuselage(x0, x1, R, 0.15, 2.0, tail_len, 0.12 * R, 0.6), body)
    chord, span = uniform(rng, 0.26, 0.34), uniform(rng, 0.85, 1.1)
    gap, stagger = uniform(rng, 0.9, 1.2) * chord, uniform(rng, 0.0, 0.35) * chord
    xw, y_low, dih_low, dih_up = uniform(rng, 0.3, 0.45), -0.6 * R, uniform(rng, 2, 5), uniform(rng, 0, 2)
    y_up, span_low = y_low + gap, span * uniform(rng, 0.8, 0.95)
    _wing_pair(assembly, wing(chord, span_low, uniform(rng, 0.9, 1.0), 0.1, 0, dih_low), xw, y_low, wing_col)
    _wing_pair(assembly, wing(chord, span, uniform(rng, 0.9, 1.0), 0.1, 0, dih_up), xw + stagger, y_up, wing_col)
    z_strut = 0.7 * span_low
    for sz in (-1, 1):
        for dx in (0.05 * chord, -0.45 * chord):  # front and rear spar
            low = (xw + dx, y_low + np.tan(np.radians(dih_low)) * z_strut, sz * z_strut)
            up = (xw + stagger + dx, y_up + np.tan(np.radians(dih_up)) * z_strut, sz * z_strut)
            assembly.add(cyl(low, up, 0.011, seg=8), DARK)
            cabane_low = (xw + 0.5 * stagger + dx, 0.6 * R, sz * 0.5 * R)
            assembly.add(cyl(cabane_low, (xw + stagger + dx, y_up, sz * 0.9 * R), 0.01, seg=8), DARK)
    _tail(rng, assembly, "prop", R, x0, tail_len, 0.12 * R, 0.6, body, wing_col)
    _nose_propeller(rng, assembly, R, body, x1, 2, pick(rng, [(120, 80, 45), DARK]))
    if rng.random() < 0.3:
        _floats(rng, assembly, R, xw - 0.1, wing_col)
        return "biplane/floats"
    _taildragger_gear(assembly, R, xw + 0.12, x0, tail_len, 0.12 * R, 0.6)
    return "biplane/gear"


def _high_wing(rng, assembly: Assembly) -> str:
    """A light airplane with its wing on the cabin roof, braced by thin struts to the fuselage's
    underside; a tricycle gear or floats."""
    body, wing_col, tail_col = _civil_colours(rng)
    x0, x1 = -1.0, 1.0
    R, tail_len = uniform(rng, 0.07, 0.09), uniform(rng, 0.45, 0.55)
    assembly.add(_fuselage(x0, x1, R, 0.18, 2.0, tail_len, 0.12 * R, 0.7), body)
    chord, span, dih = uniform(rng, 0.2, 0.28), uniform(rng, 0.95, 1.2), uniform(rng, 1, 3)
    xw, yw = uniform(rng, 0.3, 0.45), 0.95 * R
    assembly.add(  # cabin windows under the wing
        ellipsoid((xw + 0.05, 0.35 * R, 0), (0.16, 0.45 * R, 1.02 * R), 16)
        ^ box((xw + 0.05, 0.5 * R, 0), (0.5, 0.5 * R, 3 * R)),
        GLASS,
    )
    _wing_pair(assembly, wing(chord, span, uniform(rng, 0.6, 1.0), 0.12, uniform(rng, 0, 2), dih), xw, yw, wing_col)
    z_strut = uniform(rng, 0.4, 0.55) * span
    offsets = (-0.1 * chord,) if rng.random() < 0.5 else (0.05 * chord, -0.4 * chord)  # I or V struts
    for sz in (-1, 1):
        for dx in offsets:
            top = (xw + dx, yw + np.tan(np.radians(dih)) * z_strut, sz * z_strut)
            assembly.add(cyl((xw + dx, -0.55 * R, sz * 0.75 * R), top, uniform(rng, 0.011, 0.014), seg=8), body)
    _tail(rng, assembly, "prop", R, x0, tail_len, 0.12 * R, 0.7, tail_col, wing_col)
    _nose_propeller(rng, assembly, R, body, x1, int(rng.integers(2, 4)), pick(rng, [DARK, (40, 40, 44)]))
    if rng.random() < 0.35:
        _floats(rng, assembly, R, xw - 0.1, body)
        return "highwing/floats"
    _fixed_gear(assembly, R, xw, x1)
    return "highwing/gear"


def _glider(rng, assembly: Assembly) -> str:
    """A sailplane: slim fuselage tapering to a long boom, a canopy, very long slender wings, a
    T-tail and a single wheel; winglets now and then."""
    body = jitter(rng, (246, 246, 246), 4)
    tail_col = paint_rgb(rng) if rng.random() < 0.3 else body
    x0, x1 = -1.0, 1.0
    R, tail_len, tail_up = uniform(rng, 0.055, 0.07), uniform(rng, 0.95, 1.15), 0.2
    assembly.add(_fuselage(x0, x1, R, uniform(rng, 0.3, 0.4), 1.8, tail_len, 0.22 * R, tail_up), body)
    assembly.add(ellipsoid((x1 - 0.45, 0.55 * R, 0), (0.22, 0.6 * R, 0.75 * R), 16), GLASS)
    chord, span, taper = uniform(rng, 0.13, 0.18), uniform(rng, 1.5, 1.9), uniform(rng, 0.35, 0.5)
    sweep, dih = uniform(rng, -1, 2), uniform(rng, 2, 5)
    xw, yw = uniform(rng, 0.25, 0.4), 0.45 * R
    # thicker than min_t's default: the long span shrinks the whole glider when it is normalised
    _wing_pair(assembly, wing(chord, span, taper, 0.14, sweep, dih, min_t=0.035), xw, yw, body)
    variant = "glider"
    if rng.random() < 0.3:
        c_tip = chord * taper
        for sz in (-1, 1):
            tip = (
                xw - np.tan(np.radians(sweep)) * span,
                yw + np.tan(np.radians(dih)) * span - 0.005,
                sz * (span - 0.02),
            )
            assembly.add(transformed(wing(c_tip, 0.08, 0.6, 0.1, 30, 0, min_t=0.03), rot_x(-90), tip), body)
        variant += "/winglets"
    _tail(rng, assembly, "bizjet", R, x0, tail_len, 0.22 * R, tail_up, tail_col, body)
    assembly.add(cyl_axis((xw - 0.1, -0.9 * R, 0), "z", 0.025, 0.04, seg=16), RUBBER)
    return variant


def _twin_boom(rng, assembly: Assembly) -> str:
    """A short pod with a pusher propeller, two thin booms from the wing to twin fins joined by
    the horizontal tail (at the booms or at the fin tops)."""
    body, wing_col, tail_col = _civil_colours(rng)
    R, x_rear, x_tail = uniform(rng, 0.08, 0.1), uniform(rng, -0.35, -0.15), -1.0
    assembly.add(_fuselage(x_rear, 1.0, R, uniform(rng, 0.2, 0.3), 2.0, uniform(rng, 0.2, 0.3), 0.55 * R, 0.0), body)
    chord, span, dih = uniform(rng, 0.22, 0.3), uniform(rng, 0.9, 1.15), uniform(rng, 1, 4)
    xw, yw = uniform(rng, 0.0, 0.15), uniform(rng, -0.3, 0.5) * R
    _wing_pair(assembly, wing(chord, span, uniform(rng, 0.6, 0.9), 0.12, 0, dih), xw, yw, wing_col)
    z_boom, r_boom = uniform(rng, 0.22, 0.32), uniform(rng, 0.025, 0.035)
    y_boom = yw + np.tan(np.radians(dih)) * (z_boom + 0.01)
    fin_c, fin_h, h_c = uniform(rng, 0.18, 0.25), uniform(rng, 0.15, 0.22), uniform(rng, 0.12, 0.16)
    x_fin = x_tail + 0.25 * fin_c + 0.02
    for sz in (-1, 1):
        front = (xw + 0.25, y_boom, sz * z_boom)
        assembly.add(cyl(front, (x_tail, y_boom, sz * z_boom), r_boom, 0.7 * r_boom, seg=12), body)
        assembly.add(ellipsoid(front, (0.06, r_boom, r_boom), 12), body)
        fin = wing(fin_c, fin_h + r_boom, 0.6, 0.1, 30, 0)
        assembly.add(transformed(fin, rot_x(-90), (x_fin, y_boom, sz * z_boom)), tail_col)
    at_top = rng.random() < 0.5
    y_h = y_boom + 0.95 * fin_h if at_top else y_boom
    x_h = x_fin - np.tan(np.radians(30)) * 0.95 * fin_h if at_top else x_tail + 0.25 * h_c + 0.03
    _wing_pair(assembly, wing(h_c, z_boom + 2 * r_boom, 1.0, 0.1, 0, 0), x_h, y_h, tail_col)
    assembly.add(cyl((x_rear + 0.03, 0, 0), (x_rear - 0.08, 0, 0), 0.5 * R, 0.2 * R, seg=16), shaded(body, 0.8))
    nb = int(rng.integers(2, 4))
    propeller(assembly, rng, (x_rear - 0.07, 0, 0), nb, uniform(rng, 0.16, 0.22), DARK, shaded(body, 0.8), 0.3 * R)
    _fixed_gear(assembly, R, xw, 1.0)
    return "twinboom/" + ("t-tail" if at_top else "boom-tail")


def build_extended_2(rng, assembly: Assembly) -> str:
    """Seeds from SECOND_EXTENDED_SEED on: now and then (35 %) a biplane, a strut-braced high
    wing, a glider or a twin-boom pusher, else :func:`build` (airplanes have no first tier)."""
    return sometimes(rng, assembly, 0.35, [_biplane, _high_wing, _glider, _twin_boom], build)
