"""Rifles: assault, hunting and sniper rifles (optionally scoped), shotguns.

``build(rng, assembly)`` adds the parts of one object and returns its variant."""

from __future__ import annotations

from models.shapes.builder import Assembly, pick, uniform
from models.shapes.materials import DARK, GLASS, RUBBER, jitter, wood_rgb
from models.shapes.primitives import CrossSection, box, cyl, extrude, rbox, sphere


def _receiver_details(rng, assembly: Assembly, br, hr, kind, metal, stock_col, sw, wr, xm, xr0, xr1, yb, yr):
    """Kind-specific parts along the barrel: magazine, handguard, sights, pump or bolt."""
    if kind == "assault":
        hl = uniform(rng, 0.3, 0.45)
        assembly.add(cyl((xr1 - 0.01, yb, 0), (xr1 + hl, yb, 0), uniform(rng, 0.032, 0.045), seg=8), stock_col)
        if rng.random() < 0.6:
            assembly.add(
                box(
                    (xr1 + hl / 2 - 0.05, yr + hr / 2 + 0.005, 0),
                    (hl + (xr1 - xr0) * 0.8, 0.025, 0.03),
                ),
                metal,
            )
        mag_h, mag_w = uniform(rng, 0.22, 0.32), uniform(rng, 0.07, 0.09)
        mx = xr1 - uniform(rng, 0.1, 0.15)
        cv = uniform(rng, 0.0, 0.15)
        mp = [
            (mx + mag_w / 2, yr),
            (mx - mag_w / 2, yr),
            (mx - mag_w / 2 + cv, yr - hr / 2 - mag_h),
            (mx + mag_w / 2 + cv * 1.3, yr - hr / 2 - mag_h),
        ]
        assembly.add(extrude(mp, "xy", -wr * 0.35, wr * 0.35), metal)
        if rng.random() < 0.5:
            assembly.add(box((xm - 0.12, yb + br + 0.03, 0), (0.02, 0.06, 0.016)), metal)
    elif kind in ("hunting", "sniper"):
        fl = uniform(rng, 0.35, 0.55)
        fp = [
            (xr1 - 0.02, yb + 0.005),
            (xr1 + fl, yb + 0.005),
            (xr1 + fl - 0.04, yb - 0.05),
            (xr1 - 0.02, yr - hr / 2),
        ]
        assembly.add(extrude(fp, "xy", -sw / 2 * 0.9, sw / 2 * 0.9), stock_col)
        mag_h = uniform(rng, 0.06, 0.12)
        assembly.add(box((xr1 - 0.12, yr - hr / 2 - mag_h / 2 + 0.01, 0), (0.1, mag_h, wr * 0.7)), metal)
        if kind == "sniper" and rng.random() < 0.7:  # bipod
            bx = xr1 + fl - 0.06
            for sz in (-1, 1):
                assembly.add(
                    cyl(
                        (bx, yb - 0.04, 0),
                        (bx + 0.06, yb - uniform(rng, 0.25, 0.35), sz * 0.1),
                        0.01,
                        seg=8,
                    ),
                    metal,
                )
    else:  # shotgun: pump and tube magazine
        assembly.add(
            cyl((xr1 - 0.02, yb - br - 0.025, 0), (xm - 0.08, yb - br - 0.025, 0), 0.02, seg=12),
            metal,
        )
        pl = uniform(rng, 0.2, 0.3)
        px = xr1 + uniform(rng, 0.1, 0.2)
        assembly.add(cyl((px, yb - br - 0.025, 0), (px + pl, yb - br - 0.025, 0), 0.04, seg=12), stock_col)
        assembly.add(sphere((xm - 0.02, yb + br, 0), 0.012, 8), (200, 200, 200))


def _stock_profile(rng, drop, grip_in_stock, hb, hr, xb, xr0, yr, ys_top):
    """Side profile (x, y) of the stock (one piece with the grip, or with a separate pistol grip) and its colour."""
    if grip_in_stock:
        prof = [
            (xr0 + 0.03, ys_top - 0.01),
            (xb + 0.05, ys_top - drop),
            (xb, ys_top - drop + 0.005),
            (xb, ys_top - drop - hb),
            (xr0 - 0.22, yr - hr / 2 - 0.08),
            (xr0 - 0.05, yr - hr / 2 - 0.1),
            (xr0 + 0.04, yr - hr / 2),
        ]
    else:
        prof = [
            (xr0 + 0.03, ys_top - 0.01),
            (xb + 0.02, ys_top - drop * 0.5),
            (xb, ys_top - drop * 0.5),
            (xb, ys_top - drop * 0.5 - hb),
            (xb + 0.08, ys_top - drop * 0.5 - hb),
            (xr0 - 0.02, yr - hr * 0.35),
            (xr0 + 0.03, yr - hr * 0.35),
        ]
        if rng.random() < 0.5:  # skeleton stock
            hole = [
                (xb + 0.07, ys_top - drop * 0.5 - 0.04),
                (xr0 - 0.08, ys_top - 0.045),
                (xr0 - 0.1, yr - hr * 0.1),
                (xb + 0.07, ys_top - drop * 0.5 - hb + 0.05),
            ]
            prof = [prof, hole]
    return prof


def build(rng, assembly: Assembly) -> str:
    kind = pick(rng, ["assault", "hunting", "sniper", "shotgun"], [0.32, 0.24, 0.24, 0.2])
    metal = jitter(rng, pick(rng, [(38, 38, 42), (70, 72, 76), (52, 56, 50)]), 4)
    if kind in ("hunting", "shotgun") and rng.random() < 0.75:
        stock_col = wood_rgb(rng)
    else:
        stock_col = jitter(rng, pick(rng, [(35, 35, 38), (150, 130, 95), (80, 90, 60), (60, 62, 66)]), 5)
    xm = 1.0  # muzzle
    xr0, xr1 = -uniform(rng, 0.3, 0.4), uniform(rng, 0.1, 0.25)
    hr = uniform(rng, 0.08, 0.12)
    wr = uniform(rng, 0.05, 0.065)
    yr = 0.0
    assembly.add(rbox(((xr0 + xr1) / 2, yr, 0), (xr1 - xr0, hr, wr), 0.015, "x"), metal)
    br = uniform(rng, 0.014, 0.022) if kind != "shotgun" else uniform(rng, 0.022, 0.03)
    yb = yr + hr * 0.15
    assembly.add(cyl((xr1 - 0.02, yb, 0), (xm, yb, 0), br * 1.15, br, 16), metal)
    if kind in ("assault", "sniper") and rng.random() < 0.8:
        assembly.add(cyl((xm - uniform(rng, 0.06, 0.12), yb, 0), (xm, yb, 0), br * 1.5, seg=16), metal)
        assembly.cut(cyl((xm - 0.04, yb, 0), (xm + 0.02, yb, 0), br * 0.6, seg=12), DARK)
    # stock
    ys_top = yr + hr / 2
    xb = xr0 - uniform(rng, 0.55, 0.75)
    drop = uniform(rng, 0.02, 0.12)
    hb = uniform(rng, 0.16, 0.24)
    grip_in_stock = kind in ("hunting", "shotgun")
    prof = _stock_profile(rng, drop, grip_in_stock, hb, hr, xb, xr0, yr, ys_top)
    sw = wr * uniform(rng, 0.75, 0.95)
    assembly.add(extrude(prof, "xy", -sw / 2, sw / 2), stock_col)
    assembly.add(
        box(
            (xb + 0.012, ys_top - drop * (1 if grip_in_stock else 0.5) - hb / 2, 0),
            (0.025, hb - 0.01, sw + 0.006),
        ),
        RUBBER,
    )
    # pistol grip
    gx = xr0 + uniform(rng, 0.08, 0.14)
    if not grip_in_stock:
        gl = uniform(rng, 0.14, 0.2)
        ang = uniform(rng, 0.06, 0.12)
        gp = [
            (gx + 0.03, yr - hr / 2 + 0.01),
            (gx - 0.05, yr - hr / 2 + 0.01),
            (gx - 0.05 - ang, yr - hr / 2 - gl),
            (gx + 0.03 - ang, yr - hr / 2 - gl),
        ]
        assembly.add(extrude(gp, "xy", -wr * 0.4, wr * 0.4), stock_col)
    # trigger guard + trigger
    tgx = gx + 0.1
    outer = CrossSection.square((0.13, 0.07), True).translate((tgx, yr - hr / 2 - 0.03))
    inner = CrossSection.square((0.09, 0.04), True).translate((tgx, yr - hr / 2 - 0.035))
    assembly.add(extrude(outer - inner, "xy", -0.01, 0.01), metal)
    assembly.add(box((tgx - 0.01, yr - hr / 2 - 0.025, 0), (0.018, 0.05, 0.016)), metal)
    # fore-end / handguard
    _receiver_details(rng, assembly, br, hr, kind, metal, stock_col, sw, wr, xm, xr0, xr1, yb, yr)
    variant = kind
    if kind in ("sniper", "hunting") and rng.random() < 0.8 or (kind == "assault" and rng.random() < 0.3):
        sr = uniform(rng, 0.02, 0.028)
        sl = uniform(rng, 0.35, 0.5)
        ys = yr + hr / 2 + uniform(rng, 0.04, 0.06)
        sx0 = (xr0 + xr1) / 2 - sl / 2
        assembly.add(cyl((sx0, ys, 0), (sx0 + sl, ys, 0), sr, seg=16), DARK)
        assembly.add(cyl((sx0 + sl - 0.02, ys, 0), (sx0 + sl + 0.08, ys, 0), sr, sr * 1.6, 20), DARK)
        assembly.add(cyl((sx0 - 0.05, ys, 0), (sx0 + 0.02, ys, 0), sr * 1.4, sr, 16), DARK)
        assembly.cut(cyl((sx0 + sl + 0.07, ys, 0), (sx0 + sl + 0.1, ys, 0), sr * 1.3, seg=20), GLASS)
        assembly.add(cyl((sx0 + sl / 2, ys, 0), (sx0 + sl / 2, ys + sr + 0.03, 0), 0.015, seg=10), DARK)
        assembly.add(cyl((sx0 + sl / 2, ys, 0), (sx0 + sl / 2, ys, sr + 0.03), 0.015, seg=10), DARK)
        for x in (sx0 + 0.08, sx0 + sl - 0.08):
            assembly.add(box((x, (ys + yr + hr / 2) / 2, 0), (0.03, ys - yr - hr / 2 + 0.02, 0.03)), DARK)
        variant += "/scope"
    return variant
