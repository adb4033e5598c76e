"""Sofas and sectionals: base, seat and back cushions, arms, feet.

``build(rng, assembly)`` adds the parts of one object and returns its variant."""

from __future__ import annotations

from models.shapes.builder import Assembly, uniform
from models.shapes.materials import DARK, fabric_rgb, metal_rgb, shaded, wood_rgb
from models.shapes.primitives import box, cyl, cyl_axis, rot_z, softbox, sq_post


def build(rng, assembly: Assembly) -> str:
    L = uniform(rng, 1.5, 2.4)
    D = uniform(rng, 0.8, 1.0)
    fab = fabric_rgb(rng)
    cush = shaded(fab, uniform(rng, 0.88, 1.08))
    leg_col = wood_rgb(rng) if rng.random() < 0.6 else metal_rgb(rng, [0, 1, 2, 4])
    legh = uniform(rng, 0.03, 0.14) if rng.random() < 0.8 else 0.0
    bh = uniform(rng, 0.12, 0.22)
    ch = uniform(rng, 0.1, 0.17)
    y0 = legh
    aw = uniform(rng, 0.08, 0.26)
    ha = uniform(rng, 0.5, 0.72)
    hb = uniform(rng, 0.72, 0.98)
    bt = uniform(rng, 0.12, 0.24)
    round_arm = rng.random() < 0.4
    rr = uniform(rng, 0.01, 0.05)
    assembly.add(softbox((0, y0 + bh / 2, 0), (D, bh, L), rr), fab)
    if legh > 0:
        lt = uniform(rng, 0.03, 0.06)
        for sx in (-1, 1):
            for sz in (-1, 1):
                p = (sx * (D / 2 - 0.06), y0 + 0.01, sz * (L / 2 - 0.06))
                if rng.random() < 0.5:
                    assembly.add(cyl((p[0], 0, p[2]), p, lt / 2 * 0.7, lt / 2, seg=12), leg_col)
                else:
                    assembly.add(sq_post((p[0], 0, p[2]), p, lt * 0.8, lt), leg_col)
    else:
        assembly.add(box((0, 0.015, 0), (D - 0.06, 0.04, L - 0.06)), DARK)
    assembly.add(softbox((-D / 2 + bt / 2, (y0 + hb) / 2, 0), (bt, hb - y0, L), rr * 2), fab)
    chaise = rng.random() < 0.2
    arms = [-1, 1] if not chaise else [-1]
    for sz in arms:
        z = sz * (L / 2 - aw / 2)
        if round_arm:
            hh = ha - aw / 2
            assembly.add(softbox((0, (y0 + hh) / 2, z), (D, hh - y0, aw), rr), fab)
            assembly.add(cyl_axis((0.0, hh, z), "x", D, aw * 0.6, seg=20), fab)
            assembly.add(cyl_axis((-0.0, hh - aw * 0.05, z), "x", D * 0.999, aw * 0.55, seg=20), fab)
        else:
            assembly.add(softbox((0, (y0 + ha) / 2, z), (D, ha - y0, aw), min(rr * 2, aw / 3)), fab)
    inner_l = L - 2 * aw + (aw if chaise else 0.0)
    zc0 = -L / 2 + aw
    n = int(rng.integers(1, 4)) if inner_l < 1.8 else int(rng.integers(2, 4))
    cw = inner_l / n
    seat_d = D - bt
    yc = y0 + bh + ch / 2 - 0.01
    for i in range(n):
        z = zc0 + cw * (i + 0.5)
        assembly.add(
            softbox((D / 2 - seat_d / 2 + 0.01, yc, z), (seat_d, ch, cw), min(ch / 2 - 0.005, 0.05)),
            cush,
        )
    if rng.random() < 0.75:  # back cushions
        bch = hb - (y0 + bh + ch) - uniform(rng, 0.0, 0.06)
        bct = uniform(rng, 0.1, 0.18)
        tilt = uniform(rng, 5, 15)
        for i in range(n):
            z = zc0 + cw * (i + 0.5)
            c = (-D / 2 + bt + bct / 2 - 0.02, y0 + bh + ch + bch / 2 - 0.02, z)
            assembly.add(softbox(c, (bct, bch, cw), min(bct / 2 - 0.005, 0.05), R=rot_z(tilt)), cush)
    variant = "sofa"
    if chaise:
        ext = uniform(rng, 0.5, 0.8)
        wc = inner_l / n if n > 1 else uniform(rng, 0.6, 0.8)
        zc = L / 2 - wc / 2
        xc = D / 2 + ext / 2 - 0.02
        assembly.add(softbox((xc, y0 + bh / 2, zc), (ext + 0.04, bh, wc), rr), fab)
        assembly.add(softbox((xc, yc, zc), (ext, ch, wc), min(ch / 2 - 0.005, 0.05)), cush)
        if legh > 0:
            for sz in (-1, 1):
                p = (D / 2 + ext - 0.06, y0 + 0.01, zc + sz * (wc / 2 - 0.06))
                assembly.add(cyl((p[0], 0, p[2]), p, 0.018, 0.025, seg=12), leg_col)
        variant = "sectional"
    return f"{variant}/{n}"
