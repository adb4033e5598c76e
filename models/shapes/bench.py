"""Benches: legs, panel ends or frames; solid or slatted seats, with or without a back.

``build(rng, assembly)`` adds the parts of one object and returns its variant."""

from __future__ import annotations

import numpy as np

from models.shapes.builder import Assembly, pick, uniform
from models.shapes.materials import metal_rgb, plastic_rgb, shaded, wood_rgb
from models.shapes.primitives import bar, box, cyl, cyl_axis, rbox, rot_z, sq_post, tube


def build(rng, assembly: Assembly) -> str:
    L = uniform(rng, 1.5, 2.3)
    D = uniform(rng, 0.38, 0.6)
    H = uniform(rng, 0.42, 0.52)
    t = uniform(rng, 0.035, 0.07)
    wood = wood_rgb(rng)
    metal = metal_rgb(rng, [0, 2, 3, 5])
    seat_col = wood if rng.random() < 0.8 else plastic_rgb(rng)
    support = pick(rng, ["legs", "panels", "frame"], [0.45, 0.3, 0.25])
    sup_col = shaded(wood, uniform(rng, 0.7, 0.9)) if (support != "frame" and rng.random() < 0.6) else metal
    ys = H - t
    slatted = rng.random() < 0.5
    if slatted:
        n = int(rng.integers(3, 7))
        gap = uniform(rng, 0.015, 0.035)
        sw = (D - gap * (n - 1)) / n
        for i in range(n):
            x = -D / 2 + sw / 2 + i * (sw + gap)
            assembly.add(rbox((x, H - t / 2, 0), (sw, t, L), 0.01, "x"), seat_col)
    else:
        assembly.add(rbox((0, H - t / 2, 0), (D, t, L), uniform(rng, 0.0, 0.1)), seat_col)
    n_sup = 3 if (L > 1.9 and rng.random() < 0.6) else 2
    zs = np.linspace(-L / 2 + uniform(rng, 0.05, 0.25), L / 2 - uniform(rng, 0.05, 0.25), n_sup)
    zs[-1] = -zs[0]
    xl = D / 2 - uniform(rng, 0.03, 0.07)
    bw = uniform(rng, 0.035, 0.06)
    for z in zs:
        if slatted or support != "panels":
            assembly.add(box((0, ys - 0.02, z), (D * 0.96, 0.05, bw)), sup_col)  # bearer under the seat
        if support == "legs":
            lt = uniform(rng, 0.04, 0.07)
            for sx in (-1, 1):
                assembly.add(sq_post((sx * (xl - lt / 2), 0, z), (sx * (xl - lt / 2), ys, z), lt), sup_col)
        elif support == "panels":
            pt = uniform(rng, 0.04, 0.08)
            panel = box((0, ys / 2, z), (D * 0.95, ys + 0.01, pt))
            if rng.random() < 0.7:
                rc = D * uniform(rng, 0.25, 0.38)
                panel = panel - cyl_axis((0, 0, z), "z", pt + 0.1, rc, seg=32)
            assembly.add(panel, sup_col)
        else:
            tr = uniform(rng, 0.015, 0.025)
            pts = [(xl, ys, z), (xl + 0.02, tr, z), (-xl - 0.02, tr, z), (-xl, ys, z)]
            assembly.add(tube(pts, tr, 10), sup_col)
    if support == "legs" and rng.random() < 0.5:
        for sx in (-1, 1):
            assembly.add(
                box((sx * (xl - 0.03), uniform(rng, 0.08, 0.18), 0), (0.025, 0.04, zs[-1] - zs[0])),
                sup_col,
            )
    variant = f"{support}/{'slats' if slatted else 'solid'}"
    if rng.random() < 0.5:  # back
        hb = uniform(rng, 0.3, 0.5)
        tilt = uniform(rng, 5, 18)
        parts = []
        pw = uniform(rng, 0.04, 0.06)
        for z in zs:
            parts.append((box((0, hb / 2 - 0.02, z), (0.045, hb + 0.04, pw)), sup_col))
        if rng.random() < 0.6:
            n = int(rng.integers(2, 5))
            sh = uniform(rng, 0.04, 0.09)
            for i in range(n):
                y = hb - sh / 2 - i * (sh + uniform(rng, 0.02, 0.04))
                parts.append((box((0.03, y, 0), (0.025, sh, L - 0.04)), seat_col))
        else:
            bh = hb * uniform(rng, 0.5, 0.8)
            parts.append((box((0.03, hb - bh / 2, 0), (0.03, bh, L - 0.04)), seat_col))
        assembly.add_all(parts, rot_z(tilt), (-D / 2 + 0.03, ys, 0))
        variant += "/back"
        if rng.random() < 0.5:
            ha = uniform(rng, 0.18, 0.28)
            for z in (zs[0], zs[-1]):
                assembly.add(rbox((0.0, H + ha, z), (D * 0.95, 0.03, 0.06), 0.02, "y"), sup_col)
                assembly.add(cyl((D * 0.35, H - 0.02, z), (D * 0.35, H + ha, z), 0.018, seg=10), sup_col)
                assembly.add(cyl((-D * 0.3, H - 0.02, z), (-D * 0.3, H + ha, z), 0.018, seg=10), sup_col)
    return variant


def _aframe_bench(rng, assembly: Assembly) -> str:
    """A picnic-style bench: seat planks on A-frame legs (two crossing slanted bars at each
    end) with a bearer and a stretcher."""
    L, D, H = uniform(rng, 1.4, 2.2), uniform(rng, 0.3, 0.5), uniform(rng, 0.4, 0.5)
    wood = wood_rgb(rng)
    leg_col = shaded(wood, uniform(rng, 0.6, 0.85)) if rng.random() < 0.6 else metal_rgb(rng)
    t = uniform(rng, 0.03, 0.05)
    planks = int(rng.integers(1, 4))
    gap = uniform(rng, 0.01, 0.03)
    pw = (D - gap * (planks - 1)) / planks
    for i in range(planks):
        assembly.add(box((-D / 2 + pw / 2 + i * (pw + gap), H - t / 2, 0), (pw, t, L)), wood)
    w = uniform(rng, 0.035, 0.06)
    spread = uniform(rng, 0.5, 0.8) * D
    inset = uniform(rng, 0.1, 0.3)
    for sz in (-1, 1):
        z = sz * (L / 2 - inset)
        assembly.add(box((0, H - t - 0.02, z), (D * 0.95, 0.045, w)), leg_col)
        for sx in (-1, 1):
            assembly.add(bar((sx * spread, 0.0, z), (-sx * D * 0.3, H - t, z), w, w), leg_col)
    y = (H - t) * spread / (spread + 0.3 * D)  # where the bars of each A cross
    assembly.add(bar((0, y, -(L / 2 - inset)), (0, y, L / 2 - inset), w * 0.8), leg_col)
    return f"aframe/{'slats' if planks > 1 else 'solid'}"


def _rod_bench(rng, assembly: Assembly) -> str:
    """A bench of thin metal rods: U-shaped rod legs under a slatted or solid seat, a rod rail
    under the seat, sometimes a rod back."""
    L, D, H = uniform(rng, 1.3, 2.0), uniform(rng, 0.35, 0.55), uniform(rng, 0.42, 0.5)
    metal = metal_rgb(rng)
    seat_col = wood_rgb(rng) if rng.random() < 0.7 else plastic_rgb(rng)
    r = uniform(rng, 0.011, 0.018)
    t = uniform(rng, 0.025, 0.045)
    slatted = rng.random() < 0.6
    if slatted:
        n = int(rng.integers(3, 7))
        sw = D / n * 0.8
        for i in range(n):
            assembly.add(box((-D / 2 + D / n * (i + 0.5), H - t / 2, 0), (sw, t, L)), seat_col)
    else:
        assembly.add(rbox((0, H - t / 2, 0), (D, t, L), 0.02), seat_col)
    zs = [sz * (L / 2 - uniform(rng, 0.05, 0.2)) for sz in (-1, 1)]
    for z in zs:  # a U of rod under each end, its top on a rail under the seat
        pts = [(D / 2 - 0.03, H - t, z), (D / 2 - 0.03, r, z), (-D / 2 + 0.03, r, z), (-D / 2 + 0.03, H - t, z)]
        assembly.add(tube(pts, r * 1.2, 10), metal)
        assembly.add(cyl((-D / 2, H - t - r * 0.5, z), (D / 2, H - t - r * 0.5, z), r, seg=8), metal)
    variant = f"rods/{'slats' if slatted else 'solid'}"
    if rng.random() < 0.5:  # a back: two posts on the legs' rear corners and rods between them
        hb = uniform(rng, 0.25, 0.45)
        for z in zs:
            assembly.add(cyl((-D / 2 + 0.03, H - t, z), (-D / 2 - 0.05, H + hb, z), r, seg=8), metal)
        for f in np.linspace(0.4, 1.0, int(rng.integers(2, 5))):
            x, y = -D / 2 + 0.03 - 0.08 * f, H - t + (hb + t) * f
            assembly.add(cyl((x, y, zs[0]), (x, y, zs[1]), r, seg=8), metal)
        variant += "/back"
    return variant


def build_extended(rng, assembly: Assembly) -> str:
    """Seeds from FIRST_EXTENDED_SEED on: sometimes an A-frame or a rod bench, else :func:`build`."""
    assembly.largest_body_only = True  # the classic builder on another random stream can leave a sliver
    if rng.random() < 0.35:
        return pick(rng, [_aframe_bench, _rod_bench])(rng, assembly)
    return build(rng, assembly)
