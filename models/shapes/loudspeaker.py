"""Loudspeakers: bookshelf (with or without stand), tower, centre, column and subwoofer.

``build(rng, assembly)`` adds the parts of one object and returns its variant."""

from __future__ import annotations

import numpy as np

from models.shapes.builder import Assembly, pick, uniform
from models.shapes.materials import DARK, RUBBER, fabric_rgb, jitter, metal_rgb, plastic_rgb, shaded, wood_rgb
from models.shapes.primitives import box, cyl, rbox, revolve, sphere, torus


def _drivers(rng, assembly: Assembly, Hh, Wd, cone_col, drv, kind, ring_col, rt, rw, xf, y0):
    """Driver layout of a kind (woofers, mids, tweeters, ports) on the +X baffle, each with cone and surround."""
    if kind == "tower":
        yt = y0 + Hh - 0.15
        drv.append((yt, 0.0, rt, "tweeter"))
        nw = int(rng.integers(2, 4))
        for i in range(nw):
            drv.append((yt - rt - rw - 0.05 - i * (2 * rw + 0.05), 0.0, rw, "woofer"))
    elif kind == "bookshelf":
        drv.append((y0 + Hh - 0.07 - rt, 0.0, rt, "tweeter"))
        drv.append((y0 + Hh * 0.4, 0.0, min(rw * 1.15, Hh * 0.3), "woofer"))
    elif kind == "sub":
        drv.append((y0 + Hh / 2, 0.0, min(Wd, Hh) * uniform(rng, 0.32, 0.42), "woofer"))
    else:
        rr = min(Hh * 0.35, 0.18)
        drv += [
            (y0 + Hh / 2, -Wd * 0.28, rr, "woofer"),
            (y0 + Hh / 2, Wd * 0.28, rr, "woofer"),
            (y0 + Hh / 2, 0.0, rt, "tweeter"),
        ]
    for y, z, rd, dk in drv:
        dep = uniform(rng, 0.02, 0.04) if dk == "woofer" else 0.015
        assembly.cut(cyl((xf - dep, y, z), (xf + 0.05, y, z), rd + 0.02, seg=40), ring_col)
        if dk == "woofer":
            prof = [
                (0.0, -dep - 0.05),
                (rd, -dep - 0.05),
                (rd, -0.006),
                (rd * 0.85, -0.012),
                (rd * 0.3, -dep - 0.005),
                (0.0, -dep - 0.005),
            ]
            assembly.add(revolve(prof, "x", (xf, y, z), 40), cone_col)
            assembly.add(torus((xf - 0.012, y, z), rd * 0.9, 0.015, "x", 40, 8), RUBBER)
            assembly.add(sphere((xf - dep, y, z), rd * 0.3, 16) ^ box((xf, y, z), (2 * dep, 1, 1)), cone_col)
        else:
            assembly.add(
                sphere((xf - dep - 0.01, y, z), rd * 0.75, 16) ^ box((xf, y, z), (2 * dep + 0.02, 1, 1)),
                shaded(cone_col, 1.2),
            )


def build(rng, assembly: Assembly) -> str:
    kind = pick(rng, ["tower", "bookshelf", "sub", "center", "column"], [0.3, 0.3, 0.14, 0.12, 0.14])
    cab_col = pick(
        rng,
        [
            wood_rgb(rng),
            jitter(rng, (25, 25, 28), 5),
            jitter(rng, (240, 240, 240), 5),
            plastic_rgb(rng),
        ],
        [0.4, 0.35, 0.15, 0.1],
    )
    cone_col = pick(
        rng,
        [
            jitter(rng, (30, 30, 32), 4),
            jitter(rng, (200, 200, 205), 5),
            jitter(rng, (190, 160, 60), 8),
        ],
    )
    ring_col = shaded(cab_col, 0.6) if rng.random() < 0.5 else DARK
    if kind == "column":
        R, H = uniform(rng, 0.25, 0.4), uniform(rng, 0.8, 1.6)
        assembly.add(cyl((0, 0.02, 0), (0, H, 0), R, seg=48), fabric_rgb(rng) if rng.random() < 0.6 else cab_col)
        assembly.add(cyl((0, H - 0.04, 0), (0, H + 0.01, 0), R * 1.01, seg=48), plastic_rgb(rng))
        assembly.add(cyl((0, 0, 0), (0, 0.04, 0), R * 0.95, seg=48), DARK)
        rd = min(R * 0.6, 0.18)
        nd = min(int(rng.integers(1, 4)), 1 + int((H - 0.55) / (2 * rd + 0.04)))
        for y in np.linspace(0.3, H - 0.25, nd) if nd > 1 else [0.3 + (H - 0.55) / 2]:
            assembly.cut(cyl((R - 0.03, y, 0), (R + 0.05, y, 0), rd, seg=32), ring_col)
            assembly.add(cyl((R - 0.04, y, 0), (R - 0.02, y, 0), rd * 0.9, rd * 0.6, 24), cone_col)
            assembly.add(sphere((R - 0.025, y, 0), rd * 0.3, 12), cone_col)
        assembly.add(cyl((0, H, 0), (0, H + 0.012, 0), R * 0.4, seg=32), jitter(rng, (120, 200, 255), 10))
        return kind
    dims = {
        "tower": (uniform(rng, 0.45, 0.65), uniform(rng, 0.6, 0.9), uniform(rng, 1.7, 2.2)),
        "bookshelf": (uniform(rng, 0.5, 0.7), uniform(rng, 0.6, 0.9), uniform(rng, 0.8, 1.1)),
        "sub": (uniform(rng, 0.8, 1.0), uniform(rng, 0.8, 1.0), uniform(rng, 0.8, 1.0)),
        "center": (uniform(rng, 1.3, 1.8), uniform(rng, 0.4, 0.6), uniform(rng, 0.4, 0.55)),
    }[kind]
    Wd, Dp, Hh = dims
    on_stand = kind == "bookshelf" and rng.random() < 0.35
    y0 = 0.0
    if on_stand:
        sh = uniform(rng, 0.6, 0.9)
        sc = metal_rgb(rng, [2, 3])
        assembly.add(box((0, 0.015, 0), (Dp * 1.1, 0.03, Wd * 1.1)), sc)
        assembly.add(box((0, sh - 0.015, 0), (Dp * 0.8, 0.03, Wd * 0.8)), sc)
        for sz in (0,) if rng.random() < 0.5 else (-1, 1):
            assembly.add(box((0, sh / 2, sz * Wd * 0.25), (0.08, sh, 0.08)), sc)
        y0 = sh - 0.005
    feet = rng.random() < 0.5 and not on_stand
    if feet:
        fh = uniform(rng, 0.03, 0.06)
        for sx in (-1, 1):
            for sz in (-1, 1):
                assembly.add(
                    cyl(
                        (sx * (Dp / 2 - 0.07), 0, sz * (Wd / 2 - 0.07)),
                        (sx * (Dp / 2 - 0.07), fh + 0.01, sz * (Wd / 2 - 0.07)),
                        0.01,
                        0.03,
                        12,
                    ),
                    DARK,
                )
        y0 = fh
    r = uniform(rng, 0.0, 0.06)
    assembly.add(rbox((0, y0 + Hh / 2, 0), (Dp, Hh, Wd), r, "y"), cab_col)
    xf = Dp / 2
    # drivers: list of (y, z, radius, kind)
    drv: list[tuple[float, float, float, str]] = []
    rw = min(Wd * uniform(rng, 0.3, 0.4), 0.4)
    rt = uniform(rng, 0.05, 0.08)
    _drivers(rng, assembly, Hh, Wd, cone_col, drv, kind, ring_col, rt, rw, xf, y0)
    if rng.random() < 0.5:  # bass reflex port
        pr = uniform(rng, 0.03, 0.05)
        yp = y0 + uniform(rng, 0.1, 0.2) if kind != "center" else y0 + Hh / 2
        zp = 0.0 if kind != "center" else Wd * 0.45 * (1 if rng.random() < 0.5 else -1)
        if kind == "sub":
            yp = y0 + 0.1
        assembly.cut(cyl((xf - 0.25, yp, zp), (xf + 0.05, yp, zp), pr, seg=24), DARK)
    if rng.random() < 0.3:
        assembly.add(sphere((xf - 0.004, y0 + 0.04, Wd / 2 - 0.06), 0.012, 8), (120, 200, 255))
    return f"{kind}{'/stand' if on_stand else ''}"
