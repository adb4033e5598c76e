"""Benches: legs, panel ends or frames; solid or slatted seats, with or without a back; from the
first extension A-frame and rod benches, from the second upholstered, beam-seating and garden benches.

``build(rng, assembly)`` adds the parts of one object and returns its variant."""

from __future__ import annotations

import numpy as np

from models.shapes.builder import Assembly, pick, sometimes, uniform
from models.shapes.materials import fabric_rgb, metal_rgb, plastic_rgb, shaded, wood_rgb
from models.shapes.parts import splayed_legs
from models.shapes.primitives import bar, box, cyl, cyl_axis, rbox, rot_z, softbox, sq_post, tube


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
    return sometimes(rng, assembly, 0.35, [_aframe_bench, _rod_bench], build)


def _upholstered_bench(rng, assembly: Assembly) -> str:
    """An upholstered (ottoman or end-of-bed) bench: a padded seat block on four or six short
    thin legs, or on a box plinth (a storage bench), sometimes a second padded layer on top."""
    L, D, H = uniform(rng, 0.8, 1.6), uniform(rng, 0.35, 0.5), uniform(rng, 0.4, 0.5)
    fab = fabric_rgb(rng)
    base = pick(rng, ["legs", "plinth"], [0.6, 0.4])
    pad = uniform(rng, 0.08, 0.18)
    rr = uniform(rng, 0.015, 0.04)
    y0 = H - pad
    assembly.add(softbox((0, y0 + pad / 2, 0), (D, pad, L), rr), fab)
    if base == "legs":
        leg_col = wood_rgb(rng) if rng.random() < 0.7 else metal_rgb(rng)
        lt = uniform(rng, 0.025, 0.045)
        taper = uniform(rng, 0.5, 0.9) if rng.random() < 0.6 else 1.0
        zs = (-1, 0, 1) if (L > 1.25 and rng.random() < 0.6) else (-1, 1)
        xl, zl = D / 2 - lt / 2 - uniform(rng, 0.01, 0.04), L / 2 - lt / 2 - uniform(rng, 0.01, 0.05)
        tops = [(sx * xl, y0 + 0.01, sz * zl) for sx in (-1, 1) for sz in zs]
        splayed_legs(rng, assembly, tops, 0.0, lt, leg_col, rng.random() < 0.5, taper, uniform(rng, 0.0, 0.04))
    else:
        box_col = wood_rgb(rng) if rng.random() < 0.6 else shaded(fab, uniform(rng, 0.6, 0.85))
        inset = uniform(rng, 0.0, 0.03)
        assembly.add(box((0, y0 / 2 + 0.005, 0), (D - 2 * inset, y0 + 0.01, L - 2 * inset)), box_col)
        if rng.random() < 0.5:  # a drawer or lid line on the front
            assembly.cut(box((D / 2 - inset, y0 * 0.55, 0), (0.016, 0.008, L * 0.9)), shaded(box_col, 0.5))
    variant = f"upholstered/{base}"
    if rng.random() < 0.3:  # a thinner cushion on top, a little smaller
        ct = uniform(rng, 0.04, 0.07)
        assembly.add(softbox((0, H + ct / 2 - 0.005, 0), (D * 0.94, ct, L * 0.96), min(ct / 2 - 0.004, 0.03)), fab)
        variant += "/cushion"
    return variant


def _beam_bench(rng, assembly: Assembly) -> str:
    """Beam seating (waiting rooms, stations): two to four separate moulded seats, each a seat
    plate and a tilted back plate, on a horizontal beam carried by two inverted-T legs,
    sometimes with thin arm rests between the seats."""
    n = int(rng.integers(2, 5))
    sw = uniform(rng, 0.42, 0.55)
    gap = uniform(rng, 0.04, 0.12)
    L = n * sw + (n - 1) * gap
    D, H = uniform(rng, 0.4, 0.5), uniform(rng, 0.42, 0.48)
    metal = metal_rgb(rng)
    seat_col = plastic_rgb(rng) if rng.random() < 0.6 else metal_rgb(rng)
    t = uniform(rng, 0.015, 0.03)  # the seats are thin plates
    bw = uniform(rng, 0.05, 0.09)  # the beam's square section
    yb = H - t - uniform(rng, 0.03, 0.07) - bw / 2
    assembly.add(box((-D * 0.1, yb, 0), (bw, bw, L + gap + uniform(rng, 0.02, 0.1))), metal)  # past the end arms
    hb, tilt = uniform(rng, 0.32, 0.45), uniform(rng, 6, 16)
    zs = [-L / 2 + sw / 2 + i * (sw + gap) for i in range(n)]
    for z in zs:
        assembly.add(rbox((0, H - t / 2, z), (D, t, sw), uniform(rng, 0.01, 0.06)), seat_col)
        assembly.add(box((-D * 0.1, (yb + H - t / 2) / 2, z), (bw * 0.6, H - t / 2 - yb, bw * 0.6)), metal)  # a bracket
        back = rbox((0, hb / 2, 0), (t, hb, sw * 0.95), uniform(rng, 0.01, 0.06), "x")
        assembly.add_all([(back, seat_col)], rot_z(tilt), (-D / 2 + t / 2, H - 0.005, z))
        assembly.add(box((-D / 2 + t * 1.5, H - t / 2 - 0.02, z), (t * 3, 0.06, sw * 0.3)), metal)  # back joint
    lz = [zs[0] - sw / 2 + uniform(rng, 0.05, 0.15) * sw, zs[-1] + sw / 2 - uniform(rng, 0.05, 0.15) * sw]
    lw = uniform(rng, 0.04, 0.07)
    for z in lz:  # inverted T: a post down from the beam onto a foot bar along x
        assembly.add(sq_post((-D * 0.1, 0.03, z), (-D * 0.1, yb, z), lw), metal)
        assembly.add(rbox((-D * 0.05, 0.02, z), (D * uniform(rng, 0.85, 1.05), 0.04, lw * 1.2), 0.01, "z"), metal)
    variant = f"beam/{n}"
    if rng.random() < 0.5:  # arm rests between and beside the seats
        ha, ar = uniform(rng, 0.18, 0.25), uniform(rng, 0.012, 0.02)
        arm_zs = [z - sw / 2 - gap / 2 for z in zs] + [zs[-1] + sw / 2 + gap / 2]
        for z in arm_zs:
            assembly.add(rbox((0.0, H + ha, z), (D * 0.8, 0.03, 0.05), 0.012, "y"), metal)
            assembly.add(cyl((D * 0.3, yb, z), (D * 0.3, H + ha, z), ar, seg=10), metal)
            assembly.add(cyl((D * 0.3, yb, z), (-D * 0.1, yb, z), ar, seg=10), metal)
        variant += "/arms"
    return variant


def _garden_bench(rng, assembly: Assembly) -> str:
    """A garden bench: a slatted seat on four square legs, the rear two running up as the back's
    posts, a back of vertical slats between a top rail and a low rail, and arm rests on the
    front legs."""
    L, D, H = uniform(rng, 1.1, 1.8), uniform(rng, 0.45, 0.6), uniform(rng, 0.4, 0.48)
    wood = wood_rgb(rng)
    frame_col = shaded(wood, uniform(rng, 0.75, 0.95)) if rng.random() < 0.7 else metal_rgb(rng)
    t = uniform(rng, 0.025, 0.04)
    lt = uniform(rng, 0.045, 0.07)
    n = int(rng.integers(3, 7))
    gap = uniform(rng, 0.01, 0.03)
    sd = D - lt
    slat = (sd - gap * (n - 1)) / n
    for i in range(n):
        x = -sd / 2 + slat / 2 + i * (slat + gap)
        assembly.add(rbox((x, H - t / 2, 0), (slat, t, L), 0.006, "x"), wood)
    xf, xr, zl = D / 2 - lt / 2, -D / 2 + lt / 2, L / 2 - lt / 2
    hb = uniform(rng, 0.4, 0.55)
    top = H + hb
    for sz in (-1, 1):
        z = sz * zl
        assembly.add(sq_post((xf, 0, z), (xf, H - t / 2, z), lt), frame_col)
        lean = uniform(rng, 0.0, 0.06)  # the rear leg runs up as the back post
        assembly.add(sq_post((xr, 0, z), (xr - lean, top, z), lt), frame_col)
        assembly.add(box((0, H - t - 0.025, z), (D, 0.06, lt * 0.9)), frame_col)  # seat rail along x
    rail_t = uniform(rng, 0.05, 0.08)
    x_top = xr - 0.03
    assembly.add(box((x_top, top - rail_t / 2, 0), (lt, rail_t, L)), frame_col)
    assembly.add(box((xr - 0.01, H + 0.06, 0), (lt * 0.8, 0.05, L)), frame_col)
    m = int(rng.integers(5, 14))
    vw = uniform(rng, 0.025, 0.05)
    for z in np.linspace(-zl + 0.08, zl - 0.08, m):  # vertical back slats
        assembly.add(box((xr - 0.015, (H + 0.08 + top - rail_t) / 2, z), (0.018, top - rail_t - H - 0.06, vw)), wood)
    ha = uniform(rng, 0.2, 0.28)
    for sz in (-1, 1):  # arm rests: a post up from the front leg and a board back to the back post
        z = sz * zl
        assembly.add(sq_post((xf, H - t, z), (xf, H + ha, z), lt * 0.8), frame_col)
        assembly.add(rbox(((xf + xr) / 2 + 0.03, H + ha, z), (D + 0.06, 0.03, lt * 1.3), 0.01, "y"), frame_col)
    stretcher = rng.random() < 0.6
    if stretcher:  # a low stretcher between the front legs
        assembly.add(box((xf, uniform(rng, 0.08, 0.16), 0), (0.03, 0.05, 2 * zl)), frame_col)
    return f"garden/{n}" + ("/stretcher" if stretcher else "")


def build_extended_2(rng, assembly: Assembly) -> str:
    """Seeds from SECOND_EXTENDED_SEED on: now and then (35 %) an upholstered bench, beam seating
    or a garden bench, else :func:`build_extended`."""
    return sometimes(rng, assembly, 0.35, [_upholstered_bench, _beam_bench, _garden_bench], build_extended)
