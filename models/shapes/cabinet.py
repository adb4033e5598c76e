"""Cabinets: doors, drawers, glass fronts, open shelves or mixed fronts; legs, plinth or none.

``build(rng, assembly)`` adds the parts of one object and returns its variant."""

from __future__ import annotations

import numpy as np

from models.shapes.builder import Assembly, pick, uniform
from models.shapes.materials import RGB, metal_rgb, plastic_rgb, shaded, wood_rgb
from models.shapes.primitives import CrossSection, Vec, box, box_span, cyl, extrude, sphere, sq_post, vec


def _handle(rng, assembly: Assembly, kind: str, c: Vec, length: float, axis: str, col: RGB) -> None:
    """Cabinet/drawer handle on a +X-facing front at point c (x at the front surface)."""
    c = vec(c)
    if kind == "knob":
        assembly.add(cyl(c - (0.005, 0, 0), c + (0.03, 0, 0), 0.01, seg=10), col)
        assembly.add(sphere(c + (0.035, 0, 0), 0.022, 12), col)
        return
    e = np.array([0.0, 1.0, 0.0]) if axis == "y" else np.array([0.0, 0.0, 1.0])
    off = 0.035
    a, b = c - e * length / 2, c + e * length / 2
    if kind == "bar":
        r = 0.011
        assembly.add(cyl(a + (off, 0, 0), b + (off, 0, 0), r, seg=10), col)
        for p in (a + e * 0.02, b - e * 0.02):
            assembly.add(cyl(p - (0.005, 0, 0), p + (off, 0, 0), 0.009, seg=8), col)
    else:  # flat pull
        assembly.add(
            box(
                c + (0.015, 0, 0),
                (0.03, 0.02 if axis == "z" else length, length if axis == "z" else 0.02),
            ),
            col,
        )


def _front_details(rng, assembly: Assembly, Hc, fronts, groove_rect, hcol, hkind, style, xf, yb):
    """Grooves, handles and glass of each front (door, drawer, glass door), hinged sides alternating."""
    for y0, y1, z0, z1, kind in fronts:
        groove_rect(y0, y1, z0, z1)
        if style == "glass" and kind == "door":
            fw = uniform(rng, 0.05, 0.09)
            assembly.cut(
                box_span((xf - 0.012, y0 + fw, z0 + fw), (xf + 0.01, y1 - fw, z1 - fw)),
                (165, 190, 200),
            )
        if kind == "drawer":
            _handle(
                rng,
                assembly,
                hkind,
                (xf, (y0 + y1) / 2, (z0 + z1) / 2),
                min(0.2, (z1 - z0) * 0.4),
                "z",
                hcol,
            )
    doors = [f for f in fronts if f[4] == "door"]
    for k, (y0, y1, z0, z1, _) in enumerate(doors):
        if len(doors) == 1:
            zh = z1 - 0.06
        else:
            zh = (z1 - 0.05) if (k % 2 == 0) else (z0 + 0.05)
        yh = y1 - 0.12 if (y1 < yb + Hc * 0.6 and y1 - y0 > 0.4) else (y0 + y1) / 2
        _handle(rng, assembly, hkind, (xf, yh, zh), min(0.25, (y1 - y0) * 0.3), "y", hcol)


def _layout_fronts(rng, W, fronts, style, y_hi, y_lo, z_hi, z_lo):
    """Fronts of a style as (y0, y1, z0, z1, kind) rectangles on the +X face."""
    if style in ("doors", "glass"):
        nd = 1 if W < 0.7 else int(rng.integers(2, 4 if W > 1.1 else 3))
        for i in range(nd):
            fronts.append(
                (
                    y_lo,
                    y_hi,
                    z_lo + (z_hi - z_lo) * i / nd,
                    z_lo + (z_hi - z_lo) * (i + 1) / nd,
                    "door",
                )
            )
    elif style == "drawers":
        nr = int(rng.integers(2, 7))
        ncol = 2 if (W > 1.0 and rng.random() < 0.5) else 1
        for i in range(nr):
            for j in range(ncol):
                fronts.append(
                    (
                        y_lo + (y_hi - y_lo) * i / nr,
                        y_lo + (y_hi - y_lo) * (i + 1) / nr,
                        z_lo + (z_hi - z_lo) * j / ncol,
                        z_lo + (z_hi - z_lo) * (j + 1) / ncol,
                        "drawer",
                    )
                )
    elif style == "mixed":
        split = y_lo + (y_hi - y_lo) * uniform(rng, 0.35, 0.75)
        nr = int(rng.integers(1, 3))
        for i in range(nr):
            fronts.append(
                (
                    split + (y_hi - split) * i / nr,
                    split + (y_hi - split) * (i + 1) / nr,
                    z_lo,
                    z_hi,
                    "drawer",
                )
            )
        nd = 1 if W < 0.7 else 2
        for i in range(nd):
            fronts.append(
                (
                    y_lo,
                    split,
                    z_lo + (z_hi - z_lo) * i / nd,
                    z_lo + (z_hi - z_lo) * (i + 1) / nd,
                    "door",
                )
            )


def _legs(assembly: Assembly, D: float, W: float, yb: float, lt: float, col: RGB) -> None:
    """Four square posts (lt at the top, tapered, set out a little at the floor) under the
    corners of a D x W carcass whose bottom is at height yb."""
    for sx in (-1, 1):
        for sz in (-1, 1):
            p = (sx * (D / 2 - lt), yb + 0.01, sz * (W / 2 - lt))
            assembly.add(sq_post((p[0] + sx * 0.01, 0, p[2] + sz * 0.01), p, lt * 0.6, lt), col)


def _plinth(assembly: Assembly, D: float, W: float, yb: float, body_col: RGB) -> None:
    """A recessed, darker plinth of height yb under a D x W carcass."""
    assembly.add(box((-0.02, yb / 2 + 0.005, 0), (D - 0.06, yb + 0.01, W - 0.04)), shaded(body_col, 0.4))


def _groove_cutter(assembly: Assembly, g: float, xf: float, col: RGB):
    """groove_rect(y0, y1, z0, z1): cuts a g-wide groove around that rectangle into the +X face at x = xf."""

    def groove_rect(y0, y1, z0, z1):
        outer = CrossSection.square((z1 - z0 + g, y1 - y0 + g), True).translate(((z0 + z1) / 2, (y0 + y1) / 2))
        inner = CrossSection.square((z1 - z0 - g, y1 - y0 - g), True).translate(((z0 + z1) / 2, (y0 + y1) / 2))
        assembly.cut(extrude(outer - inner, "zy", xf - 0.012, xf + 0.01), col)

    return groove_rect


def build(rng, assembly: Assembly) -> str:
    W = uniform(rng, 0.6, 1.6)
    D = uniform(rng, 0.35, 0.65)
    H = uniform(rng, 0.5, 2.0)
    style = pick(rng, ["doors", "drawers", "mixed", "shelves", "glass"], [0.3, 0.22, 0.22, 0.14, 0.12])
    base = pick(rng, ["legs", "plinth", "none"], [0.35, 0.4, 0.25])
    body_col = wood_rgb(rng) if rng.random() < 0.65 else plastic_rgb(rng)
    groove = shaded(body_col, 0.5)
    hcol = metal_rgb(rng, [0, 1, 2, 4])
    hkind = pick(rng, ["knob", "bar", "pull"])
    yb = {"legs": uniform(rng, 0.06, 0.18), "plinth": uniform(rng, 0.05, 0.1), "none": 0.0}[base]
    top_over = uniform(rng, 0.01, 0.03) if rng.random() < 0.5 else 0.0
    tt = uniform(rng, 0.02, 0.04) if top_over else 0.0
    Hc = H - yb - tt
    xf = D / 2
    assembly.add(box((0, yb + Hc / 2, 0), (D, Hc, W)), body_col)
    if tt:
        assembly.add(
            box((top_over / 2, H - tt / 2 - 0.003, 0), (D + top_over, tt + 0.006, W + 2 * top_over)),
            body_col,
        )
    if base == "legs":
        lt = uniform(rng, 0.03, 0.06)
        _legs(assembly, D, W, yb, lt, hcol if rng.random() < 0.5 else shaded(body_col, 0.8))
    elif base == "plinth":
        _plinth(assembly, D, W, yb, body_col)
    g = uniform(rng, 0.012, 0.02)  # groove width
    m = uniform(rng, 0.015, 0.04)  # margin to the carcass edge
    y_lo, y_hi = yb + m, yb + Hc - m
    z_lo, z_hi = -W / 2 + m, W / 2 - m
    groove_rect = _groove_cutter(assembly, g, xf, groove)

    fronts: list[tuple[float, float, float, float, str]] = []  # y0, y1, z0, z1, 'door'|'drawer'
    _layout_fronts(rng, W, fronts, style, y_hi, y_lo, z_hi, z_lo)
    if style == "shelves":
        wt = uniform(rng, 0.02, 0.04)
        assembly.cut(
            box_span((-D / 2 + wt, yb + wt, -W / 2 + wt), (xf + 0.05, yb + Hc - wt, W / 2 - wt)),
            shaded(body_col, 0.85),
        )
        ns = max(1, int(Hc / uniform(rng, 0.3, 0.45)) - 1)
        for i in range(ns):
            y = yb + wt + (Hc - 2 * wt) * (i + 1) / (ns + 1)
            assembly.add(box((0.0, y, 0), (D - 0.01, uniform(rng, 0.018, 0.03), W - 2 * wt + 0.01)), body_col)
        if W > 1.0 and rng.random() < 0.5:
            assembly.add(box((0.0, yb + Hc / 2, 0), (D - 0.01, Hc - 0.01, wt)), body_col)
        return f"shelves/{base}"
    _front_details(rng, assembly, Hc, fronts, groove_rect, hcol, hkind, style, xf, yb)
    return f"{style}/{base}"


def _hutch(rng, assembly: Assembly) -> str:
    """A hutch (dresser): a lower cabinet of doors, drawers or both under an overhanging top, and
    a shallower, narrower-or-equal upper cabinet of doors or glass doors set at the back of that
    top, on a plinth, legs or none."""
    W, D = uniform(rng, 0.8, 1.5), uniform(rng, 0.4, 0.6)
    H_low, H_up = uniform(rng, 0.7, 1.0), uniform(rng, 0.6, 1.2)
    D_up, W_up = D * uniform(rng, 0.45, 0.65), W * uniform(rng, 0.85, 1.0)
    base = pick(rng, ["legs", "plinth", "none"], [0.3, 0.45, 0.25])
    body_col = wood_rgb(rng) if rng.random() < 0.7 else plastic_rgb(rng)
    groove = shaded(body_col, 0.5)
    hcol = metal_rgb(rng, [0, 1, 2, 4])
    hkind = pick(rng, ["knob", "bar", "pull"])
    yb = {"legs": uniform(rng, 0.06, 0.15), "plinth": uniform(rng, 0.05, 0.1), "none": 0.0}[base]
    tt, over = uniform(rng, 0.025, 0.045), uniform(rng, 0.015, 0.04)
    Hc = H_low - yb - tt
    assembly.add(box((0, yb + Hc / 2, 0), (D, Hc, W)), body_col)
    y_top = yb + Hc + tt
    assembly.add(box((over / 2, y_top - tt / 2 - 0.003, 0), (D + over, tt + 0.006, W + 2 * over)), body_col)
    x_up = -D / 2 + D_up / 2
    assembly.add(box((x_up, y_top + H_up / 2 - 0.005, 0), (D_up, H_up + 0.01, W_up)), body_col)
    assembly.add(box((x_up + over / 2, y_top + H_up + tt / 2, 0), (D_up + over, tt, W_up + 2 * over)), body_col)
    if base == "legs":
        _legs(assembly, D, W, yb, uniform(rng, 0.03, 0.06), body_col)
    elif base == "plinth":
        _plinth(assembly, D, W, yb, body_col)
    g, m = uniform(rng, 0.012, 0.02), uniform(rng, 0.015, 0.035)

    def section(xf, y0, y1, width, style):
        groove_rect = _groove_cutter(assembly, g, xf, groove)
        fronts: list[tuple[float, float, float, float, str]] = []
        _layout_fronts(rng, width, fronts, style, y1 - m, y0 + m, width / 2 - m, -width / 2 + m)
        _front_details(rng, assembly, y1 - y0, fronts, groove_rect, hcol, hkind, style, xf, y0)

    lower = pick(rng, ["doors", "drawers", "mixed"], [0.4, 0.2, 0.4])
    upper = pick(rng, ["doors", "glass"], [0.4, 0.6])
    section(D / 2, yb, yb + Hc, W, lower)
    section(-D / 2 + D_up, y_top, y_top + H_up, W_up, upper)
    return f"hutch/{upper}/{lower}"


def build_extended_2(rng, assembly: Assembly) -> str:
    """Seeds from SECOND_EXTENDED_SEED on: a hutch now and then (25 %), else :func:`build`. Open
    shelves stay out of the hutch: they are the cabinets' held-out family."""
    assembly.largest_body_only = True
    if rng.random() < 0.25:
        return _hutch(rng, assembly)
    return build(rng, assembly)
