"""Tables: dining, coffee, bar and desks; rectangular, round or square tops; legs, pedestal, trestle or panel bases.

``build(rng, assembly)`` adds the parts of one object and returns its variant."""

from __future__ import annotations

import numpy as np

from models.shapes.builder import Assembly, pick, sometimes, uniform
from models.shapes.materials import jitter, metal_rgb, plastic_rgb, shaded, wood_rgb
from models.shapes.parts import splayed_legs
from models.shapes.primitives import bar, box, cyl, rbox, revolve, tube


def _turned_profile(rng, r: float, h: float, n_beads: int) -> list[tuple[float, float]]:
    """(radius, height) profile of a turned column with a few beads, for revolve()."""
    ys = np.linspace(0.0, h, 24)
    rr = np.full_like(ys, r)
    for _ in range(n_beads):
        yc = uniform(rng, 0.15, 0.85) * h
        w = uniform(rng, 0.03, 0.1) * h
        rr += r * uniform(rng, 0.3, 0.9) * np.exp(-(((ys - yc) / w) ** 2))
    pts = [(0.0, 0.0)] + [(float(a), float(b)) for a, b in zip(rr, ys, strict=True)] + [(0.0, h)]
    return pts


def _panel_base(rng, assembly: Assembly, Dx, Lz, leg_col, top_col, yt):
    """Two panel ends (desk style) with a modesty panel or a stretcher; returns the variant."""
    pt = uniform(rng, 0.03, 0.06)
    col = top_col if rng.random() < 0.6 else leg_col
    for sz in (-1, 1):
        assembly.add(box((0, yt / 2, sz * (Lz / 2 - pt / 2 - 0.01)), (Dx * 0.95, yt + 0.01, pt)), col)
    if rng.random() < 0.7:
        assembly.add(box((-Dx / 2 + 0.06, yt * 0.6, 0), (0.02, yt * 0.5, Lz - 0.04)), col)
    if rng.random() < 0.5:  # drawer unit on one side
        uw = uniform(rng, 0.35, 0.5)
        zc = Lz / 2 - pt - uw / 2
        uh = yt * uniform(rng, 0.3, 1.0)
        assembly.add(box((0, yt - uh / 2, zc), (Dx * 0.9, uh, uw)), col)
        n = int(rng.integers(1, 4))
        for i in range(n):
            y = yt - (i + 1) * uh / n
            assembly.cut(box((Dx * 0.45, y, zc), (0.02, 0.012, uw - 0.04)), shaded(col, 0.55))
            assembly.add(
                cyl(
                    (Dx * 0.45, y + uh / n / 2, zc - 0.06),
                    (Dx * 0.45, y + uh / n / 2, zc + 0.06),
                    0.012,
                    seg=10,
                ),
                metal_rgb(rng, [0, 1, 2]),
            )
    variant = "panel"
    return variant


def _trestle_base(rng, assembly: Assembly, Dx, Lz, leg_col, yt):
    """Two trestles (foot, post, top bearer) joined by a long stretcher; returns the variant."""
    zp = Lz / 2 - uniform(rng, 0.12, 0.3)
    pw, pd = uniform(rng, 0.04, 0.08), uniform(rng, 0.06, 0.16)
    fl = Dx * uniform(rng, 0.7, 0.95)
    fh = uniform(rng, 0.04, 0.07)
    for sz in (-1, 1):
        z = sz * zp
        assembly.add(box((0, yt / 2, z), (pd, yt + 0.01, pw)), leg_col)
        assembly.add(rbox((0, fh / 2, z), (fl, fh, pw * 1.2), fh / 2, "z"), leg_col)
        assembly.add(box((0, yt - fh / 2, z), (fl * 0.9, fh, pw)), leg_col)
    ys = uniform(rng, 0.2, 0.55) * yt
    assembly.add(box((0, ys, 0), (uniform(rng, 0.04, 0.08), uniform(rng, 0.05, 0.1), 2 * zp)), leg_col)
    variant = "trestle"
    return variant


def _pedestal_base(rng, assembly: Assembly, Dx, Lz, leg_col, yt):
    """One or two columns (turned or plain) on discs or cross feet; returns the variant."""
    r = uniform(rng, 0.04, 0.09)
    fh = uniform(rng, 0.03, 0.06)
    assembly.add(
        revolve(_turned_profile(rng, r, yt + 0.01, int(rng.integers(0, 4))), "y", seg=28),
        leg_col,
    )
    if rng.random() < 0.5:
        rf = min(uniform(rng, 0.25, 0.42) * (Lz / 1.2), 0.45 * Dx)
        assembly.add(
            revolve([(0, 0), (rf, 0), (rf, fh * 0.5), (r * 1.5, fh * 2), (0, fh * 2)], "y", seg=48),
            leg_col,
        )
    else:
        n = int(rng.choice([3, 4, 4, 5]))
        Ra = min(uniform(rng, 0.3, 0.45) * (Lz / 1.2), 0.45 * Dx)
        for i in range(n):
            a = 2 * np.pi * i / n + np.pi / 4
            d = np.array([np.cos(a), 0.0, np.sin(a)])
            assembly.add(bar((0, fh * 2, 0), d * Ra + (0, fh / 2, 0), uniform(rng, 0.04, 0.07), fh), leg_col)
    variant = "pedestal"
    return variant


def _leg_base(rng, assembly: Assembly, Dx, H, Lz, leg_col, shape, top_col, wood, yt):
    """Four (or six) legs, splayed or tapered, round or square, with an apron and stretchers; returns the variant."""
    lt = uniform(rng, 0.035, 0.08) if leg_col == wood else uniform(rng, 0.025, 0.05)
    round_ = rng.random() < 0.5
    taper = uniform(rng, 0.5, 0.9) if rng.random() < 0.5 else 1.0
    splay = uniform(rng, 0.01, 0.05) if rng.random() < 0.25 else 0.0
    if shape == "round":
        q = Lz / 2 * uniform(rng, 0.45, 0.62)
        xl = zl = q
    else:
        inset = uniform(rng, 0.02, 0.12)
        xl, zl = Dx / 2 - lt / 2 - inset, Lz / 2 - lt / 2 - inset
    tops = [(sx * xl, yt + 0.005, sz * zl) for sx in (-1, 1) for sz in (-1, 1)]
    splayed_legs(rng, assembly, tops, 0.0, lt, leg_col, round_, taper, splay)
    if rng.random() < 0.75:  # apron
        ah = uniform(rng, 0.05, 0.12)
        at = uniform(rng, 0.02, 0.03)
        yA = yt - ah / 2 + 0.002
        assembly.add(box((xl, yA, 0), (at, ah, 2 * zl)), leg_col)
        assembly.add(box((-xl, yA, 0), (at, ah, 2 * zl)), leg_col)
        assembly.add(box((0, yA, zl), (2 * xl, ah, at)), leg_col)
        assembly.add(box((0, yA, -zl), (2 * xl, ah, at)), leg_col)
    low = rng.random()
    ylow = uniform(rng, 0.1, 0.3) * H
    if low < 0.22 and splay == 0:
        assembly.add(
            box((0, ylow, 0), (2 * xl + lt * 0.8, uniform(rng, 0.02, 0.035), 2 * zl + lt * 0.8)),
            top_col,
        )
    elif low < 0.45 and splay == 0:
        sr = uniform(rng, 0.011, 0.02)
        for sz in (-1, 1):
            assembly.add(cyl((-xl, ylow, sz * zl), (xl, ylow, sz * zl), sr, seg=10), leg_col)
        assembly.add(cyl((0, ylow, -zl), (0, ylow, zl), sr, seg=10), leg_col)
    variant = "legs"
    return variant


def build(rng, assembly: Assembly) -> str:
    use = pick(rng, ["dining", "coffee", "desk", "bar"], [0.5, 0.2, 0.2, 0.1])
    shape = pick(rng, ["rect", "round", "square"], [0.6, 0.25, 0.15])
    base = pick(rng, ["legs", "pedestal", "trestle", "panel"], [0.55, 0.2, 0.12, 0.13])
    if shape == "rect":
        Lz = uniform(rng, 1.3, 2.2)
        Dx = Lz * uniform(rng, 0.4, 0.7)
    else:
        Lz = Dx = uniform(rng, 0.9, 1.6)
    if shape != "rect" and base in ("trestle", "panel"):
        base = "legs"
    if shape == "rect" and base == "pedestal" and rng.random() < 0.6:
        base = "legs"
    if use == "desk":
        shape = "rect"
        base = pick(rng, ["legs", "panel"])
        Lz, Dx = uniform(rng, 1.4, 2.0), uniform(rng, 0.6, 0.85)
    H = {
        "dining": uniform(rng, 0.7, 0.8),
        "coffee": uniform(rng, 0.32, 0.48),
        "desk": uniform(rng, 0.7, 0.78),
        "bar": uniform(rng, 0.95, 1.1),
    }[use] * (1.3 if shape != "rect" else 1.0)
    tt = uniform(rng, 0.025, 0.07)
    wood = wood_rgb(rng)
    glass = rng.random() < 0.12
    top_col = jitter(rng, (178, 205, 205), 6) if glass else (wood if rng.random() < 0.7 else plastic_rgb(rng))
    leg_col = wood if (rng.random() < 0.55 and not glass) else metal_rgb(rng)
    yt = H - tt
    if shape == "round":
        assembly.add(cyl((0, yt, 0), (0, H, 0), Lz / 2, seg=64), top_col)
    else:
        assembly.add(rbox((0, yt + tt / 2, 0), (Dx, tt, Lz), uniform(rng, 0.0, 0.15)), top_col)
    if base == "legs":
        variant = _leg_base(rng, assembly, Dx, H, Lz, leg_col, shape, top_col, wood, yt)
    elif base == "pedestal":
        variant = _pedestal_base(rng, assembly, Dx, Lz, leg_col, yt)
    elif base == "trestle":
        variant = _trestle_base(rng, assembly, Dx, Lz, leg_col, yt)
    else:  # panel ends (desk style)
        variant = _panel_base(rng, assembly, Dx, Lz, leg_col, top_col, yt)
    return f"{use}/{shape}/{variant}"


def _hairpin_legs(rng, assembly: Assembly, Dx, Lz, yt, col) -> None:
    """Four hairpin legs: each a thin rod bent in a V from two points under the top to the floor."""
    r = uniform(rng, 0.009, 0.014)
    spread = uniform(rng, 0.1, 0.22)
    inset = uniform(rng, 0.06, 0.15)
    for sx in (-1, 1):
        for sz in (-1, 1):
            x, z = sx * (Dx / 2 - inset), sz * (Lz / 2 - inset)
            foot = (x + sx * uniform(rng, 0.0, 0.05), r, z)
            a, b = (x, yt + 0.005, z - sz * spread / 2), (x, yt + 0.005, z + sz * spread / 2)
            assembly.add(tube([a, foot, b], r, 10), col)


def _x_base(rng, assembly: Assembly, Dx, Lz, yt, col) -> None:
    """Two X frames (crossed bars in the x-y plane) near the ends, joined by a stretcher."""
    w = uniform(rng, 0.03, 0.06)
    inset = uniform(rng, 0.1, 0.25) * Lz
    half = Dx / 2 * uniform(rng, 0.6, 0.9)
    for sz in (-1, 1):
        z = sz * (Lz / 2 - inset)
        for sx in (-1, 1):
            assembly.add(bar((-sx * half, 0.0, z), (sx * half, yt + 0.01, z), w, w * uniform(rng, 0.6, 1.0)), col)
    y = (yt + 0.01) / 2  # where the bars of each X cross
    assembly.add(bar((0, y, -(Lz / 2 - inset)), (0, y, Lz / 2 - inset), w * 0.8), col)


def build_extended(rng, assembly: Assembly) -> str:
    """Seeds from FIRST_EXTENDED_SEED on: sometimes a table on hairpin legs or on an X base (thin
    tops, round or rectangular), else :func:`build`."""
    assembly.largest_body_only = True  # the classic builder on another random stream can leave a sliver
    if rng.random() >= 0.35:
        return build(rng, assembly)
    use = pick(rng, ["dining", "coffee", "desk"])
    shape = pick(rng, ["rect", "round"], [0.7, 0.3])
    base = pick(rng, ["hairpin", "xbase"])
    Lz = uniform(rng, 1.2, 2.0) if shape == "rect" else uniform(rng, 0.9, 1.4)
    Dx = Lz * uniform(rng, 0.45, 0.7) if shape == "rect" else Lz
    H = {"dining": uniform(rng, 0.7, 0.8), "coffee": uniform(rng, 0.32, 0.48), "desk": uniform(rng, 0.7, 0.78)}[use]
    tt = uniform(rng, 0.02, 0.05)
    top_col = wood_rgb(rng) if rng.random() < 0.7 else plastic_rgb(rng)
    leg_col = metal_rgb(rng) if rng.random() < 0.8 else wood_rgb(rng)
    yt = H - tt
    if shape == "round":
        assembly.add(cyl((0, yt, 0), (0, H, 0), Lz / 2, seg=64), top_col)
        Dx = Lz = Lz * 0.72  # legs inside the disc
    else:
        assembly.add(rbox((0, yt + tt / 2, 0), (Dx, tt, Lz), uniform(rng, 0.0, 0.1)), top_col)
    if base == "hairpin":
        _hairpin_legs(rng, assembly, Dx, Lz, yt, leg_col)
    else:
        _x_base(rng, assembly, Dx, Lz, yt, leg_col)
    return f"{use}/{shape}/{base}"


def _side_table(rng, assembly: Assembly) -> str:
    """A side table or nightstand: a small square or round top, a drawer box or an open box under
    it, on four thin straight or tapered legs, sometimes with a lower shelf."""
    shape = pick(rng, ["square", "round"], [0.65, 0.35])
    Lz = uniform(rng, 0.4, 0.65)
    Dx = Lz * uniform(rng, 0.8, 1.0) if shape == "square" else Lz
    H = uniform(rng, 0.45, 0.7)
    tt = uniform(rng, 0.02, 0.04)
    wood = wood_rgb(rng)
    top_col = wood if rng.random() < 0.7 else plastic_rgb(rng)
    leg_col = wood if rng.random() < 0.6 else metal_rgb(rng)
    yt = H - tt
    if shape == "round":
        assembly.add(cyl((0, yt, 0), (0, H, 0), Lz / 2, seg=48), top_col)
        Dx = Lz = Lz * 0.72  # the box and the legs inside the disc
    else:
        assembly.add(rbox((0, yt + tt / 2, 0), (Dx, tt, Lz), uniform(rng, 0.0, 0.04)), top_col)
    lt = uniform(rng, 0.022, 0.045)
    inset = uniform(rng, 0.0, 0.03)
    xl, zl = Dx / 2 - lt / 2 - inset, Lz / 2 - lt / 2 - inset
    tops = [(sx * xl, yt + 0.005, sz * zl) for sx in (-1, 1) for sz in (-1, 1)]
    taper = uniform(rng, 0.5, 0.85) if rng.random() < 0.5 else 1.0
    splayed_legs(rng, assembly, tops, 0.0, lt, leg_col, rng.random() < 0.5, taper, 0.0)
    kind = pick(rng, ["drawer", "open"], [0.6, 0.4])
    bh = uniform(rng, 0.1, 0.22)
    box_col = top_col if rng.random() < 0.7 else leg_col
    assembly.add(box((0, yt - bh / 2 + 0.002, 0), (2 * xl, bh, 2 * zl)), box_col)
    if kind == "drawer":  # a drawer front groove and a knob on the +X face
        fy = yt - bh / 2
        assembly.cut(box((xl, fy + bh * 0.35, 0), (0.02, 0.008, 2 * zl - 0.04)), shaded(box_col, 0.5))
        assembly.add(cyl((xl, fy, 0), (xl + 0.03, fy, 0), 0.012, seg=10), metal_rgb(rng, [0, 1, 2]))
    else:  # an open box: a cubby facing +X
        m = uniform(rng, 0.015, 0.025)
        assembly.cut(box((m, yt - bh / 2 + 0.002, 0), (2 * xl, bh - 2 * m, 2 * zl - 2 * m)), shaded(box_col, 0.7))
    if rng.random() < 0.45:  # a lower shelf between the legs
        ys = uniform(rng, 0.08, 0.2) * H
        assembly.add(box((0, ys, 0), (2 * xl + lt * 0.8, uniform(rng, 0.015, 0.025), 2 * zl + lt * 0.8)), box_col)
    return f"side/{shape}/{kind}"


def build_extended_2(rng, assembly: Assembly) -> str:
    """Seeds from SECOND_EXTENDED_SEED on: a side table or nightstand now and then (25 %), else
    :func:`build_extended`."""
    assembly.largest_body_only = True
    if rng.random() < 0.25:
        return _side_table(rng, assembly)
    return build_extended(rng, assembly)


# ---------------------------------------------------------------------------------------------
# Third extension (seeds >= registry.THIRD_EXTENDED_SEED): tables built of thin slabs, shelves
# and splayed legs; no central column (pedestal tables are the held-out family).


def _waterfall(rng, assembly: Assembly) -> str:
    """A slab table: the top turns down at both ends into side slabs that reach the floor,
    sometimes a shelf between them."""
    use = pick(rng, ["coffee", "console", "dining"], [0.5, 0.25, 0.25])
    H = {"coffee": uniform(rng, 0.35, 0.48), "console": uniform(rng, 0.75, 0.85), "dining": uniform(rng, 0.72, 0.78)}[
        use
    ]
    Lz = {"coffee": uniform(rng, 0.9, 1.4), "console": uniform(rng, 1.0, 1.6), "dining": uniform(rng, 1.4, 2.0)}[use]
    Dx = uniform(rng, 0.3, 0.45) if use == "console" else Lz * uniform(rng, 0.45, 0.65)
    t = uniform(rng, 0.025, 0.06)
    col = pick(rng, [wood_rgb(rng), plastic_rgb(rng), jitter(rng, (228, 228, 222), 6)])
    assembly.add(box((0, H - t / 2, 0), (Dx, t, Lz)), col)
    for sz in (-1, 1):  # each side slab runs up into the top's end
        assembly.add(box((0, (H - t / 2) / 2, sz * (Lz / 2 - t / 2)), (Dx, H - t / 2, t)), col)
    variant = f"waterfall/{use}"
    if use != "dining" and rng.random() < 0.4:  # a shelf would close a dining table's knee room
        ys = uniform(rng, 0.12, 0.35) * H
        assembly.add(box((0, ys, 0), (Dx * uniform(rng, 0.8, 1.0), t * 0.8, Lz - t)), col)
        variant += "/shelf"
    return variant


def _c_table(rng, assembly: Assembly) -> str:
    """A C-shaped side table: a thin base plate, one flat post or two rods at the rear edge,
    and the top cantilevered forward over the base (the C opens towards +X)."""
    shape = pick(rng, ["rect", "round"], [0.6, 0.4])
    H, Lz = uniform(rng, 0.5, 0.65), uniform(rng, 0.4, 0.55)
    Dx = Lz * uniform(rng, 0.75, 1.0) if shape == "rect" else Lz
    t, bt = uniform(rng, 0.02, 0.035), uniform(rng, 0.012, 0.025)
    frame = metal_rgb(rng) if rng.random() < 0.7 else wood_rgb(rng)
    top_col = wood_rgb(rng) if rng.random() < 0.6 else jitter(rng, (178, 205, 205), 6)
    if shape == "round":
        assembly.add(cyl((0, H - t, 0), (0, H, 0), Lz / 2, seg=48), top_col)
        assembly.add(cyl((0, 0, 0), (0, bt, 0), Lz / 2 * uniform(rng, 0.85, 1.0), seg=48), frame)
    else:
        assembly.add(box((0, H - t / 2, 0), (Dx, t, Lz)), top_col)
        assembly.add(box((0, bt / 2, 0), (Dx * uniform(rng, 0.85, 1.0), bt, Lz * uniform(rng, 0.85, 1.0))), frame)
    x_post = -(Dx / 2) * uniform(rng, 0.7, 0.85)
    if rng.random() < 0.5:
        w = uniform(rng, 0.05, 0.12)
        assembly.add(box((x_post, H / 2, 0), (uniform(rng, 0.012, 0.02), H - 0.002, w)), frame)
        return f"ctable/{shape}/post"
    r = uniform(rng, 0.009, 0.015)
    for sz in (-1, 1):
        z = sz * Lz * uniform(rng, 0.25, 0.3)
        assembly.add(cyl((x_post, 0.001, z), (x_post, H - 0.001, z), r, seg=10), frame)
    return f"ctable/{shape}/rods"


def _tiered(rng, assembly: Assembly) -> str:
    """A console or coffee table of two or three equal thin shelves on four thin legs."""
    use = pick(rng, ["console", "coffee"])
    levels = int(rng.integers(2, 4)) if use == "console" else 2
    H = uniform(rng, 0.75, 0.9) if use == "console" else uniform(rng, 0.4, 0.5)
    Lz = uniform(rng, 0.9, 1.5)
    Dx = uniform(rng, 0.3, 0.45) if use == "console" else Lz * uniform(rng, 0.5, 0.7)
    t = uniform(rng, 0.018, 0.035)
    metal = rng.random() < 0.6
    leg_col = metal_rgb(rng) if metal else wood_rgb(rng)
    shelf_col = wood_rgb(rng) if rng.random() < 0.6 else jitter(rng, (178, 205, 205), 6)
    lt = uniform(rng, 0.018, 0.03) if metal else uniform(rng, 0.025, 0.04)
    inset = uniform(rng, 0.0, 0.03)
    xl, zl = Dx / 2 - lt / 2 - inset, Lz / 2 - lt / 2 - inset
    tops = [(sx * xl, H - t + 0.005, sz * zl) for sx in (-1, 1) for sz in (-1, 1)]
    splayed_legs(rng, assembly, tops, 0.0, lt, leg_col, metal or rng.random() < 0.3, 1.0, 0.0)
    assembly.add(box((0, H - t / 2, 0), (Dx, t, Lz)), shelf_col)
    y_low = uniform(rng, 0.08, 0.18) * H
    for k in range(levels - 1):  # the lower shelves, evenly spaced between y_low and the top
        y = y_low + (H - t - y_low) * k / (levels - 1)
        assembly.add(box((0, y, 0), (2 * xl + lt * 0.8, t, 2 * zl + lt * 0.8)), shelf_col)
    return f"tiered/{use}/{levels}"


def _sawhorse(rng, assembly: Assembly) -> str:
    """A plank or door top on two sawhorses: a beam under the top and two pairs of splayed legs
    each, sometimes a brace between the legs of a pair."""
    H, Lz = uniform(rng, 0.72, 0.78), uniform(rng, 1.3, 2.0)
    Dx, t = Lz * uniform(rng, 0.4, 0.55), uniform(rng, 0.03, 0.06)
    top_col, horse_col = wood_rgb(rng), wood_rgb(rng) if rng.random() < 0.6 else metal_rgb(rng)
    yt = H - t
    assembly.add(box((0, yt + t / 2, 0), (Dx, t, Lz)), top_col)
    bh, bw, lw = uniform(rng, 0.05, 0.08), uniform(rng, 0.04, 0.06), uniform(rng, 0.03, 0.045)
    inset, spread = uniform(rng, 0.15, 0.3) * Lz / 2, uniform(rng, 0.12, 0.2)
    braced = rng.random() < 0.5
    for sz in (-1, 1):
        z = sz * (Lz / 2 - inset)
        assembly.add(box((0, yt - bh / 2 + 0.002, z), (Dx * uniform(rng, 0.85, 0.95), bh, bw)), horse_col)
        for sx in (-1, 1):
            x = sx * Dx * 0.38
            feet = []
            for side in (-1, 1):  # the two legs of a pair splay apart along z
                foot = (x + sx * 0.04, 0.0, z + side * spread)
                assembly.add(bar((x, yt - bh / 2, z + side * bw * 0.25), foot, lw, lw * 0.8), horse_col)
                feet.append(foot)
            if braced:  # a brace across the pair at a third of the height
                f = 0.33
                a = (x + sx * 0.04 * (1 - f), yt * f, z - spread * (1 - f))
                b = (x + sx * 0.04 * (1 - f), yt * f, z + spread * (1 - f))
                assembly.add(bar(a, b, lw * 0.7, lw * 0.6), horse_col)
    return "sawhorse" + ("/braced" if braced else "")


def build_extended_3(rng, assembly: Assembly) -> str:
    """Seeds from THIRD_EXTENDED_SEED on: now and then (40 %) a waterfall slab table, a C-shaped
    side table, a tiered console or coffee table, or a top on sawhorses, else
    :func:`build_extended_2`."""
    return sometimes(rng, assembly, 0.4, [_waterfall, _c_table, _tiered, _sawhorse], build_extended_2)
