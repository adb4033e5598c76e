"""Telephones: smartphones, desk phones and feature phones.

``build(rng, assembly)`` adds the parts of one object and returns its variant."""

from __future__ import annotations

import numpy as np

from models.shapes.builder import Assembly, pick, uniform
from models.shapes.materials import DARK, GLASS, jitter, metal_rgb, plastic_rgb, shaded
from models.shapes.primitives import (
    box,
    capsule,
    cyl,
    extrude,
    hull_pts,
    rbox,
    rot_z,
    rrect,
    softbox,
    torus,
    transformed,
    tube,
)


def _smartphone_face(rng, assembly: Assembly, H, T, Wd, bez, body, rc, xf):
    """A smartphone's screen, earpiece, home button, camera bump and side buttons on its slab."""
    top_b, bot_b = bez + uniform(rng, 0.0, 0.2), bez + uniform(rng, 0.0, 0.2)
    sh = H - top_b - bot_b
    scr = extrude(
        rrect(Wd - 2 * bez, sh, max(rc - bez, 0.01)).translate((0, bot_b + sh / 2)),
        "zy",
        xf - 0.006,
        xf + 0.01,
    )
    assembly.cut(scr, GLASS)
    if top_b > 0.08:
        assembly.cut(rbox((xf, H - top_b / 2, 0), (0.01, 0.018, Wd * 0.2), 0.008, "x"), DARK)
    if bot_b > 0.12 and rng.random() < 0.6:
        assembly.cut(
            cyl(
                (xf - 0.006, bot_b / 2, 0),
                (xf + 0.01, bot_b / 2, 0),
                min(bot_b * 0.3, 0.07),
                seg=24,
            ),
            shaded(body, 0.8),
        )
    # camera bump on the back
    ncam = int(rng.integers(1, 4))
    cb = uniform(rng, 0.15, 0.3)
    cz = Wd / 2 - cb / 2 - uniform(rng, 0.05, 0.1)
    cy = H - cb / 2 - uniform(rng, 0.05, 0.1)
    assembly.add(rbox((-xf, cy, cz), (0.04, cb, cb), cb / 4, "x"), shaded(body, 0.85))
    for i in range(ncam):
        yy = cy + (cb * 0.25) * (1 - i) if ncam > 1 else cy
        assembly.add(cyl((-xf - 0.015, yy, cz), (-xf - 0.032, yy, cz), cb * 0.17, seg=16), GLASS)
    for y, zs in ((H * 0.7, 1), (H * 0.6, 1), (H * 0.7, -1)):
        assembly.add(
            rbox((0, y, zs * Wd / 2), (T * 0.4, uniform(rng, 0.08, 0.16), 0.03), 0.01, "z"),
            shaded(body, 0.9),
        )


def build(rng, assembly: Assembly) -> str:
    kind = pick(rng, ["smartphone", "feature", "desk"], [0.55, 0.2, 0.25])
    body = pick(
        rng,
        [
            jitter(rng, (28, 28, 30), 4),
            jitter(rng, (235, 235, 235), 5),
            metal_rgb(rng, [0, 1, 3, 4]),
            plastic_rgb(rng),
        ],
    )
    if kind in ("smartphone", "feature"):
        H = uniform(rng, 1.8, 2.1) if kind == "smartphone" else uniform(rng, 1.6, 2.0)
        Wd = H * (uniform(rng, 0.45, 0.52) if kind == "smartphone" else uniform(rng, 0.42, 0.5))
        T = uniform(rng, 0.07, 0.11) if kind == "smartphone" else uniform(rng, 0.14, 0.22)
        rc = uniform(rng, 0.06, 0.2)
        assembly.add(rbox((0, H / 2, 0), (T, H, Wd), rc, "x"), body)
        xf = T / 2
        bez = uniform(rng, 0.025, 0.07)
        if kind == "smartphone":
            _smartphone_face(rng, assembly, H, T, Wd, bez, body, rc, xf)
            return kind
        # feature phone with keypad
        sy0 = H * 0.55
        assembly.cut(
            box((xf, sy0 + (H - bez - sy0) / 2, 0), (0.016, H - bez - sy0 - 0.05, Wd - 2 * bez)),
            GLASS,
        )
        key_col = pick(rng, [jitter(rng, (200, 200, 205), 5), jitter(rng, (40, 40, 44), 4), plastic_rgb(rng)])
        kw, kh = (Wd - 2 * bez) / 3, (sy0 - 0.35) / 4
        for i in range(4):
            for j in range(3):
                c = (xf, 0.12 + kh * (i + 0.5), -Wd / 2 + bez + kw * (j + 0.5))
                assembly.add(rbox(c, (0.03, kh * 0.75, kw * 0.8), min(kh, kw) * 0.3, "x"), key_col)
        assembly.add(torus((xf, sy0 - 0.12, 0), 0.08, 0.018, "x", 24, 8), key_col)
        assembly.add(cyl((xf - 0.01, sy0 - 0.12, 0), (xf + 0.015, sy0 - 0.12, 0), 0.045, seg=16), key_col)
        if rng.random() < 0.4:
            assembly.add(cyl((0, H - 0.05, Wd / 2 - 0.1), (0, H + 0.25, Wd / 2 - 0.1), 0.03, 0.022, 12), DARK)
        return kind
    # desk phone
    D, Wd = uniform(rng, 0.8, 1.0), uniform(rng, 0.9, 1.2)
    hf, hb = uniform(rng, 0.08, 0.15), uniform(rng, 0.25, 0.4)
    base_pts = []
    for x, h in ((D / 2, hf), (-D / 2, hb)):
        for z in (-Wd / 2, Wd / 2):
            base_pts += [(x, 0.0, z), (x, h, z)]
    assembly.add(hull_pts(base_pts), body)
    slope = np.arctan2(hb - hf, D)

    def on_top(x, z, lift):
        y = hf + (D / 2 - x) / D * (hb - hf)
        return np.array([x, y + lift, z])

    key_col = pick(rng, [jitter(rng, (210, 210, 215), 5), jitter(rng, (40, 40, 44), 4)])
    R = rot_z(np.degrees(slope))
    zk0 = uniform(rng, -0.05, 0.1)
    for i in range(4):
        for j in range(3):
            c = on_top(D / 2 - 0.12 - i * 0.1, zk0 + (j - 1) * 0.11, 0.005)
            assembly.add(softbox(c, (0.07, 0.03, 0.08), 0.01, 8, R), key_col)
    assembly.cut(transformed(box((0, 0, 0), (0.14, 0.03, 0.28)), R, on_top(-0.1, zk0, 0.0)), GLASS)
    # handset along x on a cradle on the -z side
    zh = -Wd / 2 + uniform(rng, 0.14, 0.2)
    hl = D * uniform(rng, 0.85, 1.0)
    hr = uniform(rng, 0.04, 0.055)
    p_front, p_back = on_top(hl / 2 - 0.05, zh, 0.1), on_top(-hl / 2 + 0.05, zh, 0.1)
    for p in (p_front, p_back):
        assembly.add(
            transformed(rbox((0, 0, 0), (0.14, 0.16, 0.16), 0.04, "y"), R, p - (0, 0.05, 0)),
            shaded(body, 0.9),
        )
        assembly.add(softbox(p + (0, 0.035, 0), (0.15, 0.09, 0.17), 0.04, 10, R), body)
    assembly.add(capsule(p_front + (0, 0.06, 0), p_back + (0, 0.06, 0), hr, 12), body)
    # coiled cord from the handset's front end to the base side
    a = p_front + (0.05, 0.0, -0.06)
    b = np.array([D / 2 - 0.1, 0.06, -Wd / 2 - 0.0])
    n = 50
    d = b - a
    e1 = np.cross(d / np.linalg.norm(d), (0, 1, 0))
    e1 /= np.linalg.norm(e1) + 1e-9
    e2 = np.cross(d / np.linalg.norm(d), e1)
    pts = [a + d * k / n + 0.022 * (np.cos(k * 1.3) * e1 + np.sin(k * 1.3) * e2) for k in range(n + 1)]
    assembly.add(tube(pts, 0.011, 6, joints=True), body)
    return "desk"
