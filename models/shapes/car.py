"""Cars: sedans, hatchbacks, sports cars, SUVs, vans and pickups.

``build(rng, assembly)`` adds the parts of one object and returns its variant."""

from __future__ import annotations

import numpy as np

from models.shapes.builder import Assembly, pick, uniform
from models.shapes.materials import DARK, GLASS, RGB, RUBBER, jitter, metal_rgb, paint_rgb, shaded
from models.shapes.primitives import (
    Vec,
    bar,
    box,
    box_span,
    cyl,
    cyl_axis,
    hull_pts,
    loft,
    rbox,
    revolve,
    rrect,
    softbox,
    transformed,
    vec,
)


def _superellipse_ring(x, zc, yc, a, b, n_exp, m=28):
    th = np.linspace(0, 2 * np.pi, m, endpoint=False)
    c, s = np.cos(th), np.sin(th)
    z = zc + a * np.sign(c) * np.abs(c) ** (2 / n_exp)
    y = yc + b * np.sign(s) * np.abs(s) ** (2 / n_exp)
    return np.stack([np.full(m, x), y, z], 1)


def _wheel(assembly: Assembly, c: Vec, r: float, wt: float, side: int, rim_col: RGB, rng) -> None:
    c = vec(c)
    r_rim = r * uniform(rng, 0.55, 0.7)
    prof = rrect(r - r_rim, wt, min(0.03, wt / 3), 10).translate(((r + r_rim) / 2, 0.0))
    assembly.add(revolve(prof, "z", c, 32), RUBBER)
    assembly.add(cyl_axis(c, "z", wt - 0.03, r_rim + 0.006, seg=28), rim_col)
    face = c + (0, 0, side * (wt / 2 - 0.015))
    assembly.add(cyl_axis(face, "z", 0.02, r_rim * 0.28, seg=16), shaded(rim_col, 0.8))
    ns = int(rng.integers(0, 7))
    if ns >= 3:
        ph = uniform(rng, 0, 360)
        for i in range(ns):
            a = np.radians(ph + 360 * i / ns)
            d = np.array([np.cos(a), np.sin(a), 0.0])
            assembly.add(
                cyl(face + d * r_rim * 0.2, face + d * r_rim * 0.97, 0.014, seg=8),
                shaded(rim_col, 0.9),
            )


def _lights_and_trim(rng, assembly: Assembly, bot, paint, top, width, x_ws, y):
    """Head and tail lights, grille, bumpers and mirrors on the body (profile functions top, bot, width)."""
    hl = jitter(rng, (240, 238, 215), 8)
    for sz in (-1, 1):
        for xe, col, f in ((1.0, hl, 0.72), (-1.0, (200, 25, 25), 0.75)):
            y = bot(xe) + f * (top(xe) - bot(xe))
            zc = sz * (width(xe) / 2 - uniform(rng, 0.1, 0.14))
            assembly.add(
                softbox(
                    (xe - np.sign(xe) * 0.012, y, zc),
                    (0.05, uniform(rng, 0.035, 0.06), uniform(rng, 0.1, 0.16)),
                    0.012,
                    8,
                ),
                col,
            )
    yg = bot(1.0) + 0.45 * (top(1.0) - bot(1.0))
    assembly.add(
        rbox((0.99, yg, 0), (0.04, uniform(rng, 0.04, 0.08), width(1.0) * uniform(rng, 0.3, 0.5)), 0.01, "x"),
        DARK,
    )
    if rng.random() < 0.6:
        bc = DARK if rng.random() < 0.5 else shaded(paint, 0.8)
        for xe in (1.0, -1.0):
            assembly.add(
                rbox(
                    (xe - np.sign(xe) * 0.01, bot(xe) + 0.035, 0),
                    (0.05, 0.05, width(xe) * 0.92),
                    0.02,
                    "y",
                ),
                bc,
            )
    for sz in (-1, 1):
        xm = x_ws - 0.03
        ym = top(xm) + 0.02
        zm = width(xm) / 2
        assembly.add(softbox((xm, ym, sz * (zm + 0.01)), (0.05, 0.045, 0.06), 0.01, 8), paint)
        assembly.add(bar((xm, ym - 0.04, sz * zm * 0.6), (xm, ym, sz * (zm + 0.005)), 0.025, 0.025), DARK)


def _cabin(rng, assembly: Assembly, kind, paint, roof, top, width, x_rf, x_rr, x_rw, x_ws):
    """The greenhouse: hull of the window-line points up to the roof, its glass band, pillars."""
    pts = []
    for x, y, hw in (
        (x_ws, top(x_ws) - 0.04, width(x_ws) / 2 - 0.03),
        (x_rw, top(x_rw) - 0.04, width(x_rw) / 2 - 0.03),
    ):
        pts += [(x, y, hw), (x, y, -hw)]
    k = uniform(rng, 0.75, 0.88)
    for x in np.linspace(x_rf, x_rr, 4):
        arch = 0.015 * np.sin(np.pi * (x - x_rf) / (x_rr - x_rf + 1e-9))
        hw = width(x) / 2 * k - 0.02
        pts += [(x, roof + arch, hw), (x, roof + arch, -hw)]
    cab = hull_pts(pts)
    assembly.add(cab, paint)
    yb_lo = top((x_rf + x_rr) / 2) + 0.02
    cen = np.mean(np.asarray(pts), axis=0)
    cab_s = transformed(cab.translate(tuple(-cen)).scale(1.012), None, cen)
    band = box_span((-1.2, yb_lo, -1), (1.2, roof - 0.025, 1))
    glass = cab_s ^ band
    if kind != "pickup":
        xp = (x_rf + x_rr) / 2 + uniform(rng, -0.05, 0.05)
        glass = glass - box((xp, roof, 0), (uniform(rng, 0.04, 0.07), 1.0, 2.0))
    assembly.add(glass, GLASS)
    return k, y


def _profile(rng, kind, W):
    """Side-profile control points (x, y) of a kind of car, its width, roof height, window and axle stations."""
    if kind == "sedan":
        g, yh, roof = uniform(rng, 0.08, 0.11), uniform(rng, 0.36, 0.42), uniform(rng, 0.6, 0.67)
        yt = yh + uniform(rng, 0.05, 0.1)
        x_ws, x_rw = uniform(rng, 0.22, 0.38), uniform(rng, -0.58, -0.42)
        x_rf, x_rr = x_ws - uniform(rng, 0.3, 0.42), x_rw + uniform(rng, 0.22, 0.32)
        rw = uniform(rng, 0.14, 0.17)
    elif kind == "hatch":
        g, yh, roof = uniform(rng, 0.08, 0.11), uniform(rng, 0.38, 0.44), uniform(rng, 0.66, 0.75)
        yt = yh + uniform(rng, 0.04, 0.08)
        x_ws, x_rw = uniform(rng, 0.3, 0.45), uniform(rng, -0.97, -0.9)
        x_rf, x_rr = x_ws - uniform(rng, 0.35, 0.45), uniform(rng, -0.85, -0.75)
        rw = uniform(rng, 0.15, 0.17)
        W = uniform(rng, 0.82, 0.9)
    elif kind == "suv":
        g, yh, roof = uniform(rng, 0.1, 0.15), uniform(rng, 0.45, 0.52), uniform(rng, 0.74, 0.84)
        yt = yh + uniform(rng, 0.04, 0.08)
        x_ws, x_rw = uniform(rng, 0.35, 0.48), uniform(rng, -0.97, -0.93)
        x_rf, x_rr = x_ws - uniform(rng, 0.3, 0.4), uniform(rng, -0.92, -0.86)
        rw = uniform(rng, 0.17, 0.19)
    elif kind == "pickup":
        g, yh, roof = uniform(rng, 0.12, 0.16), uniform(rng, 0.45, 0.52), uniform(rng, 0.72, 0.8)
        yt = yh + uniform(rng, 0.06, 0.1)
        x_ws, x_rw = uniform(rng, 0.32, 0.42), uniform(rng, -0.22, -0.05)
        x_rf, x_rr = x_ws - uniform(rng, 0.28, 0.35), x_rw + 0.03
        rw = uniform(rng, 0.17, 0.19)
    elif kind == "sports":
        g, yh, roof = uniform(rng, 0.05, 0.07), uniform(rng, 0.3, 0.34), uniform(rng, 0.5, 0.56)
        yt = yh + uniform(rng, 0.06, 0.1)
        x_ws, x_rw = uniform(rng, 0.1, 0.25), uniform(rng, -0.75, -0.55)
        x_rf, x_rr = x_ws - uniform(rng, 0.35, 0.45), x_rw + uniform(rng, 0.3, 0.4)
        rw = uniform(rng, 0.14, 0.16)
        W = uniform(rng, 0.82, 0.9)
    else:  # van
        g, yh, roof = uniform(rng, 0.09, 0.12), uniform(rng, 0.4, 0.46), uniform(rng, 0.8, 0.9)
        yt = yh + 0.06
        x_ws, x_rw = uniform(rng, 0.62, 0.72), uniform(rng, -0.97, -0.94)
        x_rf, x_rr = x_ws - uniform(rng, 0.25, 0.32), uniform(rng, -0.94, -0.9)
        rw = uniform(rng, 0.14, 0.16)
    if kind == "pickup":
        ctrl = [
            (-1.0, yt - 0.04),
            (-0.96, yt),
            (x_rw, yt),
            (x_ws, yh + 0.04),
            (0.86, yh),
            (1.0, yh - 0.08),
        ]
    elif kind in ("suv", "van", "hatch"):
        ctrl = [(-1.0, yt - 0.05), (-0.94, yt), (x_ws, yh + 0.04), (0.86, yh), (1.0, yh - 0.08)]
    else:
        ctrl = [
            (-1.0, yt - 0.06),
            (-0.92, yt),
            (x_rw, yt + 0.01),
            (x_ws, yh + 0.04),
            (0.85, yh),
            (1.0, yh - 0.08),
        ]
    return W, ctrl, g, roof, rw, x_rf, x_rr, x_rw, x_ws, yt


def build(rng, assembly: Assembly) -> str:
    kind = pick(
        rng,
        ["sedan", "hatch", "suv", "pickup", "sports", "van"],
        [0.28, 0.14, 0.2, 0.12, 0.14, 0.12],
    )
    paint = paint_rgb(rng)
    rim_col = metal_rgb(rng, [0, 1, 2, 3])
    W = uniform(rng, 0.74, 0.86)
    n_exp = uniform(rng, 3.5, 6.0)
    W, ctrl, g, roof, rw, x_rf, x_rr, x_rw, x_ws, yt = _profile(rng, kind, W)
    cx, cy = np.array([c[0] for c in ctrl]), np.array([c[1] for c in ctrl])

    def top(x):
        return float(np.interp(x, cx, cy))

    def bot(x):
        return g + 0.09 * max(0.0, (abs(x) - 0.78) / 0.22) ** 1.6

    def width(x):
        return W * (1 - 0.14 * max(0.0, (abs(x) - 0.55) / 0.45) ** 2)

    u = np.linspace(0, 1, 26)
    xs = -1 + 2 * (1 - np.cos(np.pi * u)) / 2
    rings = [_superellipse_ring(x, 0.0, (top(x) + bot(x)) / 2, width(x) / 2, (top(x) - bot(x)) / 2, n_exp) for x in xs]
    assembly.add(loft(rings), paint)
    # greenhouse
    k, y = _cabin(rng, assembly, kind, paint, roof, top, width, x_rf, x_rr, x_rw, x_ws)
    # wheels, arches, axles
    wt = uniform(rng, 0.1, 0.15)
    xa = (1 - uniform(rng, 0.3, 0.4), -(1 - uniform(rng, 0.3, 0.4)))
    for x in xa:
        for sz in (-1, 1):
            z0, z1 = W / 2 - wt - 0.02, W / 2 + 0.1
            assembly.cut(cyl((x, rw, sz * z0), (x, rw, sz * z1), rw + 0.03, seg=32), DARK)
    if kind == "pickup":
        assembly.cut(
            box_span(
                (-0.96, yt - uniform(rng, 0.16, 0.24), -W / 2 + 0.045),
                (x_rw - 0.035, 2.0, W / 2 - 0.045),
            ),
            DARK,
        )
    for x in xa:
        assembly.add(cyl((x, rw, -W / 2 + 0.03), (x, rw, W / 2 - 0.03), rw * 0.3, seg=12), DARK)
        for sz in (-1, 1):
            _wheel(assembly, (x, rw, sz * (W / 2 - wt / 2 + 0.01)), rw, wt, sz, rim_col, rng)
    # lights, grille, bumpers, mirrors
    _lights_and_trim(rng, assembly, bot, paint, top, width, x_ws, y)
    variant = kind
    if kind == "sports" and rng.random() < 0.5:
        ys = top(-0.9) + uniform(rng, 0.06, 0.12)
        assembly.add(rbox((-0.9, ys, 0), (0.14, 0.02, W * 0.85), 0.008, "z"), paint)
        for sz in (-1, 1):
            assembly.add(
                box(
                    (-0.9, (ys + top(-0.9)) / 2 - 0.01, sz * W * 0.3),
                    (0.05, ys - top(-0.9) + 0.04, 0.02),
                ),
                DARK,
            )
        variant += "/spoiler"
    if kind in ("suv", "van") and rng.random() < 0.4:
        for sz in (-1, 1):
            z = sz * (width(0) / 2 * k - 0.06)
            assembly.add(
                cyl((x_rr + 0.08, roof + 0.05, z), (x_rf - 0.05, roof + 0.05, z), 0.013, seg=8),
                DARK,
            )
            for x in (x_rr + 0.1, (x_rr + x_rf) / 2, x_rf - 0.07):
                assembly.add(box((x, roof + 0.03, z), (0.03, 0.05, 0.03)), DARK)
        variant += "/rack"
    return variant
