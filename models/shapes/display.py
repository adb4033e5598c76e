"""Displays: monitors on stands, TVs on feet or a pedestal, CRTs and all-in-ones.

``build(rng, assembly)`` adds the parts of one object and returns its variant."""

from __future__ import annotations

from models.shapes.builder import Assembly, pick, uniform
from models.shapes.materials import GLASS, jitter, metal_rgb, shaded
from models.shapes.primitives import bar, box, cyl, hull_pts, rbox, sphere


def _stand(rng, assembly: Assembly, T, Wp, back_x, kind, stand_col, y0, yc):
    """The stand of a kind: monitor foot and neck (disc, rect, V), TV feet or pedestal, an
    all-in-one's leg; returns the variant."""
    if kind == "monitor":
        neck_w = uniform(rng, 0.06, 0.16)
        fh = uniform(rng, 0.02, 0.04)
        fx = uniform(rng, -0.35, -0.15)
        top_y = yc + uniform(rng, -0.1, 0.15)
        if rng.random() < 0.5:
            assembly.add(bar((back_x - 0.02, top_y, 0), (fx, fh, 0), neck_w, 0.035), stand_col)
        else:
            assembly.add(
                box((back_x - 0.03, (top_y + fh) / 2 - 0.005, 0), (0.04, top_y - fh + 0.01, neck_w)),
                stand_col,
            )
            fx = back_x - 0.03
        assembly.add(box((back_x + 0.015, top_y, 0), (0.07, 0.12, neck_w)), stand_col)
        foot = pick(rng, ["disc", "rect", "v"])
        if foot == "disc":
            assembly.add(cyl((fx + 0.05, 0, 0), (fx + 0.05, fh, 0), uniform(rng, 0.22, 0.35), seg=40), stand_col)
        elif foot == "rect":
            assembly.add(
                rbox((fx + 0.08, fh / 2, 0), (uniform(rng, 0.35, 0.5), fh, uniform(rng, 0.5, 0.8)), 0.05),
                stand_col,
            )
        else:
            for sz in (-1, 1):
                assembly.add(
                    bar(
                        (fx, fh / 2, 0),
                        (fx + uniform(rng, 0.3, 0.45), fh / 2, sz * uniform(rng, 0.25, 0.4)),
                        0.05,
                        fh,
                    ),
                    stand_col,
                )
        variant = f"monitor/{foot}"
    elif kind == "tv_feet":
        zf = Wp / 2 - uniform(rng, 0.05, 0.35)
        for sz in (-1, 1):
            z = sz * zf
            yb = y0 + 0.02
            for dx in (-1, 1):
                assembly.add(
                    bar(
                        (0, yb + 0.05, z),
                        (dx * uniform(rng, 0.15, 0.25), 0.01, z + sz * 0.04),
                        0.03,
                        0.02,
                    ),
                    stand_col,
                )
        variant = "tv_feet"
    elif kind == "tv_pedestal":
        assembly.add(
            box((-T / 2 - 0.01, y0 / 2 + 0.15 / 2, 0), (0.04, y0 + 0.15, uniform(rng, 0.08, 0.2))),
            stand_col,
        )
        assembly.add(rbox((0.0, 0.015, 0), (uniform(rng, 0.3, 0.45), 0.03, uniform(rng, 0.5, 0.9)), 0.04), stand_col)
        variant = "tv_pedestal"
    elif kind == "allinone":
        fx = uniform(rng, -0.35, -0.25)
        assembly.add(bar((back_x + 0.04, yc, 0), (fx, 0.02, 0), uniform(rng, 0.2, 0.35), 0.025), stand_col)
        assembly.add(rbox((fx + 0.12, 0.01, 0), (0.32, 0.02, uniform(rng, 0.3, 0.45)), 0.05), stand_col)
        variant = "allinone"
    else:
        variant = "crt"
    return variant


def _screen_body(rng, assembly: Assembly, Hp, T, Wp, body, bz, chin, kind, yc):
    """The housing: a CRT tube body behind its bezel, or a flat panel of thickness T with its back."""
    if kind == "crt":
        Dd = Wp * uniform(rng, 0.6, 0.9)
        front = [(T / 2, sy * (Hp / 2 + bz), sz * (Wp / 2 + bz)) for sy in (-1, 1) for sz in (-1, 1)]
        back = [(T / 2 - Dd, sy * Hp / 2 * 0.6, sz * Wp / 2 * 0.55) for sy in (-1, 1) for sz in (-1, 1)]
        assembly.add(
            hull_pts(front + [(T / 2 - 0.1, p[1], p[2]) for p in front] + back).translate((0, yc, 0)),
            body,
        )
        assembly.add(box((-Dd * 0.35, 0.03 + 0.005, 0), (Dd * 0.5, 0.06, Wp * 0.4)), body)
        xa, xb_ = T / 2 - 0.1, T / 2 - Dd
        ya, yb_ = Hp / 2 + bz, Hp / 2 * 0.6
        vent = shaded(body, 0.6)
        for k in range(int(rng.integers(3, 7))):  # cooling slots on the sloped top
            x = xa + (xb_ - xa) * (0.45 + 0.07 * k)
            y = yc + ya + (yb_ - ya) * (x - xa) / (xb_ - xa)
            assembly.cut(box((x, y, 0), (0.025, 0.04, Wp * 0.45)), vent)
        for k in range(int(rng.integers(2, 5)) if bz > 0.04 else 0):  # buttons on the bezel
            y = yc - Hp / 2 - bz / 2
            z = -Wp / 2 + 0.06 + 0.06 * k
            assembly.add(cyl((T / 2 - 0.01, y, z), (T / 2 + 0.012, y, z), 0.014, seg=12), vent)
        assembly.add(box((-Dd * 0.3, yc / 2, 0), (Dd * 0.3, yc, Wp * 0.3)), body)  # swivel neck into the tube
    else:
        r = uniform(rng, 0.0, 0.04)
        assembly.add(rbox((0, yc, 0), (T, Hp + 2 * bz + chin, Wp + 2 * bz), r, "x"), body)
        if rng.random() < 0.7:
            hb = uniform(rng, 0.02, 0.07)
            assembly.add(
                rbox(
                    (-T / 2 - hb / 2 + 0.005, yc, 0),
                    (hb, Hp * uniform(rng, 0.4, 0.7), Wp * uniform(rng, 0.4, 0.7)),
                    0.03,
                    "x",
                ),
                body,
            )


def build(rng, assembly: Assembly) -> str:
    kind = pick(
        rng,
        ["monitor", "tv_feet", "tv_pedestal", "crt", "allinone"],
        [0.38, 0.17, 0.15, 0.12, 0.18],
    )
    body = pick(
        rng,
        [jitter(rng, (25, 25, 28), 5), jitter(rng, (235, 235, 235), 5), metal_rgb(rng, [0, 3])],
        [0.6, 0.2, 0.2],
    )
    stand_col = body if rng.random() < 0.6 else metal_rgb(rng, [0, 1, 2, 3])
    aspect = pick(rng, [16 / 9, 16 / 10, 4 / 3, 21 / 9], [0.5, 0.25, 0.15, 0.1])
    if kind == "crt":
        aspect = 4 / 3
    Wp = uniform(rng, 1.4, 1.9)
    Hp = Wp / aspect
    T = uniform(rng, 0.03, 0.07)
    bz = uniform(rng, 0.015, 0.06)
    chin = uniform(rng, 0.12, 0.22) if kind == "allinone" else uniform(rng, 0.0, 0.05)
    y0 = {
        "monitor": uniform(rng, 0.12, 0.35),
        "tv_feet": uniform(rng, 0.05, 0.15),
        "tv_pedestal": uniform(rng, 0.08, 0.2),
        "crt": 0.05,
        "allinone": uniform(rng, 0.12, 0.25),
    }[kind]
    yc = y0 + (Hp + chin) / 2
    _screen_body(rng, assembly, Hp, T, Wp, body, bz, chin, kind, yc)
    ysc = y0 + chin + Hp / 2
    depth = uniform(rng, 0.006, 0.012)
    assembly.cut(box((T / 2, ysc, 0), (2 * depth, Hp, Wp)), GLASS)
    if kind == "allinone" or rng.random() < 0.3:
        assembly.add(sphere((T / 2 - 0.002, y0 + chin / 2 + 0.01, 0), 0.012, 8), shaded(body, 1.3))
    back_x = -T / 2 - 0.03
    variant = _stand(rng, assembly, T, Wp, back_x, kind, stand_col, y0, yc)
    return variant
