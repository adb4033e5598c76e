"""Airplanes: airliners (2 or 4 engines), business jets, fighters and propeller planes.

``build(rng, assembly)`` adds the parts of one object and returns its variant."""

from __future__ import annotations

import numpy as np

from models.shapes.builder import Assembly, pick, uniform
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
        assembly.add(cyl((x1 - 0.03, 0, 0), (x1 + 0.06, 0, 0), R * 0.45, 0.006, 16), shaded(body, 0.8))
        propeller(assembly, rng, (x1 + 0.0, 0, 0), nb, uniform(rng, 0.18, 0.26), pcol, shaded(body, 0.8), R * 0.3)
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
    if rng.random() < 0.5:  # fixed landing gear
        for sz in (-1, 1):
            base = np.array([xw - 0.05, -R * 0.7, sz * R * 0.6])
            foot = np.array([xw - 0.05, -R - 0.14, sz * (R + 0.1)])
            assembly.add(cyl(base, foot, 0.012, seg=8), DARK)
            assembly.add(cyl_axis(foot, "z", 0.03, 0.04, seg=16), RUBBER)
        assembly.add(cyl((x1 - 0.2, -R * 0.7, 0), (x1 - 0.2, -R - 0.12, 0), 0.012, seg=8), DARK)
        assembly.add(cyl_axis((x1 - 0.2, -R - 0.12, 0), "z", 0.025, 0.035, seg=16), RUBBER)
    return variant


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


def build(rng, assembly: Assembly) -> str:
    kind = pick(rng, ["airliner", "fighter", "prop", "bizjet"], [0.38, 0.22, 0.24, 0.16])
    if kind == "fighter":
        body = jitter(rng, pick(rng, [(120, 128, 136), (90, 100, 80), (60, 64, 70), (170, 175, 180)]), 8)
        wing_col, tail_col = body, body
    else:
        body = jitter(rng, pick(rng, [(240, 240, 242), (225, 228, 232), (200, 204, 210), (250, 250, 250)]), 4)
        wing_col = jitter(rng, (190, 194, 200), 6) if rng.random() < 0.6 else body
        tail_col = paint_rgb(rng) if rng.random() < 0.6 else body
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

    # tail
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
