"""Lamps: desk, table, floor, arc and pendant lamps; cone, dome, drum and torchiere shades; from the
first extension gooseneck and wire-cage lamps, from the second chandeliers, banker lamps and thin
pole floor lamps, from the third tree, globe and track lamps.

``build(rng, assembly)`` adds the parts of one object and returns its variant."""

from __future__ import annotations

import numpy as np

from models.shapes.builder import Assembly, pick, sometimes, uniform
from models.shapes.materials import DARK, fabric_rgb, jitter, metal_rgb, plastic_rgb, shaded, wood_rgb
from models.shapes.primitives import (
    Vec,
    box,
    cyl,
    cyl_axis,
    ellipsoid,
    rbox,
    revolve,
    rot_z,
    sphere,
    torus,
    transformed,
    tube,
    vec,
)


def _shade_shell(kind: str, rb: float, rt: float, h: float, t: float) -> list[tuple[float, float]]:
    """(radius, height) band of a lamp shade of thickness t; y from 0 (bottom) to h."""
    if kind == "dome":
        ph = np.linspace(0, np.pi / 2 * 0.95, 12)
        outer = [(rb * np.sin(a), h * np.cos(a)) for a in ph]
        inner = [(max(rb - t, 0.0) * np.sin(a), (h - t) * np.cos(a)) for a in ph[::-1]]
        return [(0.0, h)] + outer[1:] + inner[:-1] + [(0.0, h - t)]
    return [(rb - t, 0.0), (rb, 0.0), (rt, h), (rt - t, h)]


def _add_shade(rng, assembly: Assembly, c: Vec, kind: str, rb, rt, h, t, col, spoke_col, spokes=True):
    """Lamp shade (a shell of thickness t) with its bottom rim at c; spokes to a socket."""
    c = vec(c)
    prof = _shade_shell(kind, rb, rt, h, t)
    m = revolve(prof, "y", (0, 0, 0), 40)
    assembly.add(m.translate(tuple(c)), col)
    if kind != "dome" and spokes:
        yspk = c[1] + h - 0.02
        rs = rt - t / 2
        for i in range(3):
            a = 2 * np.pi * i / 3 + 0.5
            assembly.add(
                cyl(
                    (c[0], yspk, c[2]),
                    (c[0] + rs * np.cos(a), yspk, c[2] + rs * np.sin(a)),
                    0.01,
                    seg=8,
                ),
                spoke_col,
            )
        assembly.add(cyl((c[0], yspk - 0.05, c[2]), (c[0], yspk + 0.02, c[2]), 0.025, seg=12), spoke_col)
        assembly.add(sphere((c[0], yspk - 0.08, c[2]), 0.045, 14), (250, 248, 235))


def _arc_lamp(rng, assembly: Assembly, metal, shade_col, t):
    """Arc floor lamp: a weighted base, a curved tube and a hanging shade; returns the variant."""
    bcol = metal_rgb(rng, [1, 2, 4]) if rng.random() < 0.5 else jitter(rng, (235, 235, 230), 10)
    bs = uniform(rng, 0.25, 0.4)
    bx = -uniform(rng, 0.5, 0.8)
    if rng.random() < 0.5:
        assembly.add(box((bx, 0.06, 0), (bs, 0.12, bs * 0.7)), bcol)
    else:
        assembly.add(cyl((bx, 0, 0), (bx, 0.08, 0), bs * 0.6, seg=32), bcol)
    top = uniform(rng, 1.6, 2.0)
    reach = uniform(rng, 1.1, 1.5)
    pts = []
    for tt in np.linspace(0, 1, 14):
        ang = np.pi / 2 * tt * 1.15
        y = 0.05 + (top - 0.05) * np.sin(ang) / np.sin(np.pi / 2 * 1.15)
        pts.append((bx + reach * (1 - np.cos(ang)) * 0.9, y, 0.0))
    pts = [np.array(p) for p in pts]
    assembly.add(tube(pts, uniform(rng, 0.014, 0.02), 10), metal)
    end = pts[-1]
    hr = uniform(rng, 0.18, 0.3)
    _add_shade(rng, assembly, end - (0, hr * 0.75 + 0.02, 0), "dome", hr, hr, hr * 0.75, t, shade_col, metal)
    assembly.add(cyl(end - (0, 0.05, 0), end + (0, 0.01, 0), 0.025, seg=12), metal)


def _desk_lamp(rng, assembly: Assembly, metal, shade_col, t):
    """Desk lamp: a base, two jointed arms and a shade at the end; returns the variant."""
    bcol = metal if rng.random() < 0.6 else plastic_rgb(rng)
    br, bh = uniform(rng, 0.18, 0.28), uniform(rng, 0.03, 0.06)
    if rng.random() < 0.6:
        assembly.add(revolve([(0, 0), (br, 0), (br * 0.95, bh), (0, bh)], "y", (-0.3, 0, 0), 36), bcol)
    else:
        assembly.add(rbox((-0.3, bh / 2, 0), (br * 1.8, bh, br * 1.6), 0.04), bcol)
    p0 = np.array([-0.3, bh, 0.0])
    a1, l1 = np.radians(uniform(rng, -25, 20)), uniform(rng, 0.5, 0.8)
    p1 = p0 + l1 * np.array([np.sin(a1), np.cos(a1), 0.0])
    a2, l2 = np.radians(uniform(rng, 50, 100)), uniform(rng, 0.45, 0.75)
    p2 = p1 + l2 * np.array([np.sin(a2), np.cos(a2), 0.0])
    ar = uniform(rng, 0.012, 0.02)
    twin = rng.random() < 0.5
    for a, b in ((p0, p1), (p1, p2)):
        if twin:
            for sz in (-1, 1):
                assembly.add(cyl(a + (0, 0, sz * 0.025), b + (0, 0, sz * 0.025), ar * 0.8, seg=10), metal)
        else:
            assembly.add(cyl(a, b, ar, seg=10), metal)
    for p in (p0 + (0, 0.02, 0), p1):
        assembly.add(cyl_axis(p, "z", 0.09 if twin else 0.06, 0.03, seg=16), bcol)
    assembly.add(cyl_axis(p2, "z", 0.09 if twin else 0.06, 0.025, seg=16), bcol)
    hk = pick(rng, ["cone", "dome"])
    hr = uniform(rng, 0.12, 0.2)
    hh = uniform(rng, 0.15, 0.25)
    tilt = uniform(rng, 10, 50)
    prof = _shade_shell(hk, hr, hr * 0.35, hh, t)
    head = revolve(prof, "y", (0, 0, 0), 32)
    if hk == "cone":
        head = head + cyl((0, hh - 0.01, 0), (0, hh + 0.04, 0), hr * 0.35, seg=20)
    head = head.translate((0, -hh + 0.012, 0))
    assembly.add(transformed(head, rot_z(tilt), p2), shade_col)
    assembly.add(transformed(sphere((0, -hh * 0.45, 0), 0.04, 12), rot_z(tilt), p2), (250, 248, 235))
    assembly.add(transformed(cyl((0, -hh * 0.45, 0), (0, 0.0, 0), 0.02, seg=10), rot_z(tilt), p2), metal)
    return hk


def build(rng, assembly: Assembly) -> str:
    kind = pick(rng, ["table", "floor", "desk", "arc", "pendant"], [0.34, 0.2, 0.22, 0.12, 0.12])
    metal = metal_rgb(rng)
    shade_col = pick(rng, [jitter(rng, (240, 232, 210), 8), fabric_rgb(rng), metal, plastic_rgb(rng)])
    sk = pick(rng, ["cone", "drum", "dome"])
    t = uniform(rng, 0.02, 0.026)
    if kind in ("table", "floor"):
        H = uniform(rng, 0.9, 1.3) if kind == "table" else uniform(rng, 1.7, 2.1)
        btype = pick(
            rng,
            ["disc", "square", "vase", "tripod"],
            [0.4, 0.2, 0.3 if kind == "table" else 0.0, 0.1],
        )
        base_col = (
            metal
            if rng.random() < 0.5
            else pick(rng, [wood_rgb(rng), plastic_rgb(rng), jitter(rng, (200, 200, 190), 20)])
        )
        rb = uniform(rng, 0.25, 0.42) if kind == "table" else uniform(rng, 0.22, 0.35)
        if sk == "dome":
            rt, hs = rb, rb * uniform(rng, 0.6, 0.9)
        elif sk == "drum":
            rt, hs = rb * uniform(rng, 0.9, 1.0), uniform(rng, 0.2, 0.4)
        else:
            rt, hs = rb * uniform(rng, 0.5, 0.8), uniform(rng, 0.2, 0.4)
        pr = uniform(rng, 0.012, 0.025)
        if btype == "disc":
            br, bh = uniform(rng, 0.15, 0.3), uniform(rng, 0.025, 0.07)
            assembly.add(
                revolve([(0, 0), (br, 0), (br, bh * 0.6), (br * 0.8, bh), (0, bh)], "y", seg=40),
                base_col,
            )
            y_base = bh
        elif btype == "square":
            bs, bh = uniform(rng, 0.25, 0.45), uniform(rng, 0.03, 0.08)
            assembly.add(rbox((0, bh / 2, 0), (bs, bh, bs), 0.02), base_col)
            y_base = bh
        elif btype == "vase":
            vr, vh = uniform(rng, 0.12, 0.25), uniform(rng, 0.3, 0.55)
            ys = np.linspace(0, vh, 16)
            pk = uniform(rng, 0.3, 0.6)
            rr = vr * (0.45 + 0.55 * np.sin(np.pi * np.clip(ys / vh / (2 * pk) if pk else 0, 0, 1)) ** 0.8)
            rr = np.minimum(rr, vr)
            rr[-1] = max(pr * 2, 0.04)
            prof = [(0.0, 0.0)] + [(float(a), float(b)) for a, b in zip(rr, ys, strict=True)] + [(0.0, vh)]
            assembly.add(revolve(prof, "y", seg=36), base_col)
            y_base = vh
        else:
            y_base = uniform(rng, 0.3, 0.6) * (H - hs)
            for i in range(3):
                a = 2 * np.pi * i / 3
                assembly.add(
                    cyl((0.3 * np.cos(a), 0, 0.3 * np.sin(a)), (0, y_base + 0.02, 0), 0.016, seg=10),
                    base_col,
                )
            assembly.add(sphere((0, y_base, 0), 0.035, 12), base_col)
        ysh = H - hs
        assembly.add(cyl((0, y_base - 0.01, 0), (0, ysh + hs - 0.01, 0), pr, seg=12), metal)
        if kind == "floor" and rng.random() < 0.3:  # torchiere bowl opening up
            _add_shade(
                rng,
                assembly,
                (0, H - hs, 0),
                "cone",
                rb * 0.35,
                rb * 1.1,
                hs * 0.7,
                t,
                shade_col,
                metal,
                False,
            )
            assembly.add(cyl((0, H - hs - 0.02, 0), (0, H - hs + 0.04, 0), rb * 0.35, seg=24), shade_col)
            return f"{kind}/{btype}/torchiere"
        _add_shade(rng, assembly, (0, ysh, 0), sk, rb, rt, hs, t, shade_col, metal)
        if sk == "dome":
            assembly.add(cyl((0, ysh + hs - t - 0.04, 0), (0, ysh + hs - t * 0.5, 0), 0.03, seg=12), metal)
        return f"{kind}/{btype}/{sk}"
    if kind == "desk":
        hk = _desk_lamp(rng, assembly, metal, shade_col, t)
        return f"desk/{hk}"
    if kind == "arc":
        _arc_lamp(rng, assembly, metal, shade_col, t)
        return "arc"
    # pendant
    ct = 2.0
    assembly.add(cyl((0, ct - 0.04, 0), (0, ct, 0), uniform(rng, 0.1, 0.18), seg=32), metal)
    rb = uniform(rng, 0.25, 0.5)
    hs = uniform(rng, 0.2, 0.4) if sk != "dome" else rb * uniform(rng, 0.5, 0.9)
    rt = rb * (uniform(rng, 0.3, 0.7) if sk == "cone" else 1.0)
    ysh = uniform(rng, 0.3, 1.0)
    assembly.add(cyl((0, ysh + hs - 0.05, 0), (0, ct - 0.02, 0), 0.011, seg=8), DARK)
    _add_shade(rng, assembly, (0, ysh, 0), sk, rb, rt, hs, t, shade_col, metal)
    if sk == "dome":
        assembly.add(cyl((0, ysh + hs - t - 0.04, 0), (0, ysh + hs + 0.02, 0), 0.03, seg=12), metal)
    return f"pendant/{sk}"


def _gooseneck_lamp(rng, assembly: Assembly) -> str:
    """A desk lamp whose neck is a thin flexible tube along a smooth random curve, ending in a
    small shade that looks down and forward."""
    metal = metal_rgb(rng)
    shade_col = pick(rng, [metal, plastic_rgb(rng), jitter(rng, (30, 30, 32), 4)])
    base_r = uniform(rng, 0.18, 0.3)
    assembly.add(cyl((0, 0, 0), (0, uniform(rng, 0.04, 0.08), 0), base_r, base_r * 0.9, seg=32), shaded(metal, 0.6))
    h = uniform(rng, 0.8, 1.4)
    reach = uniform(rng, 0.3, 0.7)
    wiggle = uniform(rng, -0.15, 0.15)
    s = np.linspace(0.0, 1.0, 12)
    pts = np.stack(
        [reach * s**2, 0.03 + h * np.sin(s * np.pi * 0.75) / np.sin(np.pi * 0.75), wiggle * np.sin(s * np.pi)], 1
    )
    assembly.add(tube(pts, uniform(rng, 0.012, 0.02), 8), metal)
    end = pts[-1]
    rb, hs = uniform(rng, 0.08, 0.15), uniform(rng, 0.1, 0.2)
    shade = revolve(_shade_shell("cone", rb, rb * 0.35, hs, 0.02), "y", (0, 0, 0), 32)
    tip = rot_z(uniform(rng, 20, 50))  # the shade hangs from its narrow top end, tipped forward
    assembly.add(transformed(shade.translate((0.0, -hs * 0.95, 0.0)), tip, end), shade_col)
    socket = cyl((0, -hs * 0.4, 0), (0, 0.02, 0), rb * 0.35 * 0.9, seg=16)
    assembly.add(transformed(socket, tip, end), metal)
    assembly.add(sphere(end, 0.03, 12), metal)
    return "desk/gooseneck"


def _cage_lamp(rng, assembly: Assembly) -> str:
    """A table lamp with a wire cage for a shade (rings and meridian rods around a bulb) on a
    stem and a base."""
    metal = metal_rgb(rng)
    base_col = pick(rng, [metal, wood_rgb(rng), plastic_rgb(rng)])
    base_r = uniform(rng, 0.18, 0.32)
    assembly.add(cyl((0, 0, 0), (0, uniform(rng, 0.04, 0.1), 0), base_r, seg=32), base_col)
    stem = uniform(rng, 0.3, 0.9)
    assembly.add(cyl((0, 0.02, 0), (0, stem, 0), uniform(rng, 0.012, 0.025), seg=12), metal)
    R, hc = uniform(rng, 0.2, 0.35), uniform(rng, 0.3, 0.6)
    wire = uniform(rng, 0.009, 0.014)
    bulge = uniform(rng, 0.0, 0.4)
    rings = int(rng.integers(3, 6))
    ys = np.linspace(0, hc, rings)
    radii = R * (1 + bulge * np.sin(np.pi * ys / hc))
    for y, r in zip(ys, radii, strict=True):
        assembly.add(torus((0, stem + y, 0), r, wire, "y", seg=40, seg_r=6), metal)
    meridians = int(rng.integers(4, 9))
    for i in range(meridians):
        a = 2 * np.pi * i / meridians
        d = np.array([np.cos(a), 0.0, np.sin(a)])
        pts = [d * r + (0, stem + y, 0) for y, r in zip(ys, radii, strict=True)]
        assembly.add(tube(pts, wire, 6), metal)
    for i in range(3):  # spokes from the stem to the bottom ring
        a = 2 * np.pi * i / 3
        assembly.add(cyl((0, stem, 0), (radii[0] * np.cos(a), stem, radii[0] * np.sin(a)), wire, seg=6), metal)
    assembly.add(sphere((0, stem + hc * 0.4, 0), R * 0.35, 16), jitter(rng, (245, 240, 220), 6))
    assembly.add(cyl((0, stem - 0.01, 0), (0, stem + hc * 0.4, 0), 0.02, seg=10), metal)
    return "table/cage"


def build_extended(rng, assembly: Assembly) -> str:
    """Seeds from FIRST_EXTENDED_SEED on: sometimes a gooseneck or a wire-cage lamp, else :func:`build`."""
    return sometimes(rng, assembly, 0.3, [_gooseneck_lamp, _cage_lamp], build)


def _chandelier(rng, assembly: Assembly) -> str:
    """A chandelier: a ceiling canopy, a stem down to a hub and three to eight thin curved arms
    that dip below the hub and rise to candle cups, each with a small shade or a bare bulb."""
    metal = metal_rgb(rng)
    shade_col = pick(rng, [jitter(rng, (240, 232, 210), 8), fabric_rgb(rng), metal])
    ct = 2.0
    assembly.add(cyl((0, ct - 0.04, 0), (0, ct, 0), uniform(rng, 0.08, 0.15), seg=32), metal)
    yh = ct - uniform(rng, 0.5, 1.1)
    hub_r = uniform(rng, 0.04, 0.08)
    assembly.add(cyl((0, yh, 0), (0, ct - 0.02, 0), uniform(rng, 0.01, 0.02), seg=10), metal)
    assembly.add(sphere((0, yh, 0), hub_r, 16), metal)
    n = int(rng.integers(3, 9))
    R, dip, rise = uniform(rng, 0.35, 0.65), uniform(rng, 0.1, 0.22), uniform(rng, 0.05, 0.25)
    ar = uniform(rng, 0.009, 0.016)
    shaded_cups = rng.random() < 0.6
    s = np.linspace(0.0, 1.0, 10)
    radius, height = R * s, yh - dip * np.sin(np.pi * s) ** 1.5 + rise * s**2
    phase = uniform(rng, 0.0, np.pi)
    for i in range(n):
        a = phase + 2 * np.pi * i / n
        d = np.array([np.cos(a), 0.0, np.sin(a)])
        pts = [d * r + (0.0, y, 0.0) for r, y in zip(radius, height, strict=True)]
        assembly.add(tube(pts, ar, 8), metal)
        end = pts[-1]
        assembly.add(cyl(end - (0, 0.01, 0), end + (0, 0.05, 0), 0.03, 0.035, seg=14), metal)  # candle cup
        if shaded_cups:
            rb, hs = uniform(rng, 0.07, 0.11), uniform(rng, 0.08, 0.13)
            assembly.add(cyl(end + (0, 0.04, 0), end + (0, 0.04 + hs, 0), 0.012, seg=8), (250, 248, 235))
            _add_shade(rng, assembly, end + (0, 0.06, 0), "cone", rb, rb * 0.6, hs, 0.012, shade_col, metal)
        else:
            assembly.add(sphere(end + (0, 0.08, 0), 0.04, 12), (250, 248, 235))  # sunk into the cup
    return f"chandelier/{n}/{'shades' if shaded_cups else 'bulbs'}"


def _banker_lamp(rng, assembly: Assembly) -> str:
    """A banker's lamp: a round or oblong base, a short straight or bent stem and a long
    horizontal half-cylinder shade, open underneath, across the lamp (along z)."""
    metal = metal_rgb(rng, [1, 2, 3])
    shade_col = pick(rng, [jitter(rng, (30, 110, 60), 15), jitter(rng, (240, 232, 210), 8), plastic_rgb(rng)])
    bh = uniform(rng, 0.03, 0.07)
    if rng.random() < 0.5:
        br = uniform(rng, 0.16, 0.26)
        assembly.add(revolve([(0, 0), (br, 0), (br * 0.92, bh), (0, bh)], "y", seg=40), metal)
    else:
        assembly.add(rbox((0, bh / 2, 0), (uniform(rng, 0.2, 0.3), bh, uniform(rng, 0.35, 0.55)), 0.03), metal)
    h = uniform(rng, 0.35, 0.6)
    pr = uniform(rng, 0.01, 0.018)
    xs = uniform(rng, 0.0, 0.15)  # the stem leans the shade forward
    stem = [(0.0, bh - 0.005, 0.0), (0.0, h * 0.6, 0.0), (xs, h, 0.0)]
    assembly.add(tube([np.array(q) for q in stem], pr, 8), metal)
    r, L, t = uniform(rng, 0.08, 0.13), uniform(rng, 0.35, 0.55), uniform(rng, 0.012, 0.02)
    c = (xs, h + r * 0.6, 0.0)
    shell = cyl_axis(c, "z", L, r, seg=32) - cyl_axis(c, "z", L - 2 * t, r - t, seg=32)
    shell = shell - box((xs, c[1] - r, 0.0), (2 * r + 0.02, 2 * r * uniform(rng, 0.7, 0.95), L + 0.02))
    assembly.add(shell, shade_col)
    assembly.add(cyl((xs, h - 0.01, 0), (xs, c[1] + r - t * 0.5, 0), pr * 1.2, seg=10), metal)  # up into the shade
    return "desk/banker"


def _pole_lamp(rng, assembly: Assembly) -> str:
    """A minimal floor lamp: one very thin rod or flat bar on a round disc or a square plate,
    a small spot head or an up-facing bowl at the top."""
    metal = metal_rgb(rng)
    base = pick(rng, ["disc", "plate"])
    bh = uniform(rng, 0.015, 0.04)
    if base == "disc":
        assembly.add(cyl((0, 0, 0), (0, bh, 0), uniform(rng, 0.13, 0.22), seg=40), metal)
    else:
        bs = uniform(rng, 0.22, 0.34)
        assembly.add(rbox((0, bh / 2, 0), (bs, bh, bs), 0.01), metal)
    H = uniform(rng, 1.5, 1.9)
    w = uniform(rng, 0.008, 0.016)
    if rng.random() < 0.5:
        assembly.add(cyl((0, bh - 0.005, 0), (0, H, 0), w, seg=10), metal)
        stem = "rod"
    else:
        assembly.add(box((0, (bh + H) / 2, 0), (w * 1.6, H - bh + 0.01, w * 4)), metal)
        stem = "bar"
    if rng.random() < 0.5:  # a spot: a short cylinder tipped forward on a knuckle
        head = cyl((0, 0, 0), (0, -uniform(rng, 0.12, 0.2), 0), uniform(rng, 0.04, 0.07), seg=20)
        assembly.add(transformed(head, rot_z(uniform(rng, 40, 80)), (0, H, 0)), metal)
        assembly.add(sphere((0, H, 0), w * 2.2, 10), metal)
        top = "spot"
    else:  # a torchiere bowl opening up
        rb = uniform(rng, 0.15, 0.25)
        _add_shade(rng, assembly, (0, H - 0.01, 0), "cone", rb * 0.3, rb, rb * 0.5, 0.015, metal, metal, False)
        assembly.add(cyl((0, H - 0.02, 0), (0, H + 0.03, 0), rb * 0.3, seg=24), metal)
        top = "bowl"
    return f"floor/pole/{base}/{stem}/{top}"


def build_extended_2(rng, assembly: Assembly) -> str:
    """Seeds from SECOND_EXTENDED_SEED on: now and then (30 %) a chandelier, a banker lamp or a
    thin pole floor lamp, else :func:`build_extended`."""
    return sometimes(rng, assembly, 0.3, [_chandelier, _banker_lamp, _pole_lamp], build_extended)


# ---------------------------------------------------------------------------------------------
# Third extension (seeds >= registry.THIRD_EXTENDED_SEED): thin-armed floor lamps and globes;
# none on three legs (tripod lamps are the held-out family).


def _tree_lamp(rng, assembly: Assembly) -> str:
    """A tree floor lamp: a disc base, a thin pole and three to five thin arms branching from
    its upper part at staggered heights, each curving out and up to a small shade."""
    metal = metal_rgb(rng)
    shade_col = pick(rng, [jitter(rng, (240, 232, 210), 8), fabric_rgb(rng), metal])
    bh, br = uniform(rng, 0.02, 0.05), uniform(rng, 0.15, 0.24)
    assembly.add(cyl((0, 0, 0), (0, bh, 0), br, seg=40), metal)
    H, pr = uniform(rng, 1.5, 1.9), uniform(rng, 0.012, 0.02)
    assembly.add(cyl((0, bh - 0.005, 0), (0, H, 0), pr, seg=12), metal)
    n = int(rng.integers(3, 6))
    ar, phase = uniform(rng, 0.008, 0.013), uniform(rng, 0.0, 2 * np.pi)
    s = np.linspace(0.0, 1.0, 8)
    for i in range(n):
        a = phase + 2 * np.pi * i / n + uniform(rng, -0.3, 0.3)
        d = np.array([np.cos(a), 0.0, np.sin(a)])
        y0 = H * uniform(rng, 0.6, 0.95)
        reach, lift = uniform(rng, 0.25, 0.45), uniform(rng, 0.05, 0.25)
        pts = [d * (reach * u) + (0.0, y0 + lift * u**2, 0.0) for u in s]
        assembly.add(tube(pts, ar, 8), metal)
        rb, hs = uniform(rng, 0.08, 0.13), uniform(rng, 0.1, 0.16)
        end = pts[-1]
        _add_shade(rng, assembly, end - (0, hs - 0.02, 0), "cone", rb, rb * 0.55, hs, 0.012, shade_col, metal)
    return f"floor/tree/{n}"


def _globe_lamp(rng, assembly: Assembly) -> str:
    """A globe table lamp: a sphere (or a flattened one) of opal glass on a short thin stem and a
    round base, or sitting in a socket cup on the base."""
    metal = metal_rgb(rng)
    glass = jitter(rng, (246, 244, 236), 5)
    bh, br = uniform(rng, 0.03, 0.06), uniform(rng, 0.1, 0.18)
    assembly.add(revolve([(0, 0), (br, 0), (br * 0.9, bh), (0, bh)], "y", seg=40), metal)
    R = uniform(rng, 0.12, 0.22)
    flat = uniform(rng, 0.75, 1.0)
    if rng.random() < 0.5:
        h = uniform(rng, 0.15, 0.4)
        assembly.add(cyl((0, bh - 0.005, 0), (0, h + 0.02, 0), uniform(rng, 0.01, 0.018), seg=10), metal)
        yc, kind = h + R * flat, "stem"
    else:
        cup = uniform(rng, 0.04, 0.07)
        assembly.add(cyl((0, bh - 0.005, 0), (0, bh + cup, 0), R * 0.45, R * 0.55, seg=24), metal)
        yc, kind = bh + cup + R * flat * 0.85, "socket"
    assembly.add(ellipsoid((0, yc, 0), (R, R * flat, R), 48), glass)
    return f"table/globe/{kind}"


def _track_lamp(rng, assembly: Assembly) -> str:
    """A track floor lamp: a thin pole on a disc or plate, a horizontal bar across its top and two
    to four small spots hanging from the bar on short stems, tipped towards the front (+X)."""
    metal = metal_rgb(rng)
    bh = uniform(rng, 0.02, 0.04)
    if rng.random() < 0.5:
        assembly.add(cyl((0, 0, 0), (0, bh, 0), uniform(rng, 0.14, 0.22), seg=40), metal)
    else:
        bs = uniform(rng, 0.24, 0.34)
        assembly.add(rbox((0, bh / 2, 0), (bs, bh, bs), 0.01), metal)
    H, pr = uniform(rng, 1.4, 1.8), uniform(rng, 0.01, 0.018)
    assembly.add(cyl((0, bh - 0.005, 0), (0, H, 0), pr, seg=10), metal)
    n, half = int(rng.integers(2, 5)), uniform(rng, 0.2, 0.4)
    bw = uniform(rng, 0.02, 0.035)
    assembly.add(box((0, H, 0), (bw, bw, 2 * half + 0.04)), metal)
    tilt = uniform(rng, 20, 50)
    for z in np.linspace(-half, half, n):
        stem = uniform(rng, 0.05, 0.1)
        assembly.add(cyl((0, H, z), (0, H - stem, z), 0.007, seg=8), metal)
        head = cyl((0, 0, 0), (0, -uniform(rng, 0.1, 0.16), 0), uniform(rng, 0.035, 0.055), seg=18)
        assembly.add(transformed(head, rot_z(tilt), (0, H - stem, z)), metal)
        assembly.add(sphere((0, H - stem, z), 0.016, 10), metal)
    return f"floor/track/{n}"


def build_extended_3(rng, assembly: Assembly) -> str:
    """Seeds from THIRD_EXTENDED_SEED on: now and then (35 %) a tree floor lamp, a globe table
    lamp or a track floor lamp, else :func:`build_extended_2`."""
    return sometimes(rng, assembly, 0.35, [_tree_lamp, _globe_lamp, _track_lamp], build_extended_2)
