"""Chairs: four legs, pedestal or sled bases; solid, framed, slatted or spindle backs; arms.

``build(rng, assembly)`` adds the parts of one object and returns its variant."""

from __future__ import annotations

import numpy as np

from models.shapes.builder import Assembly, pick, sometimes, uniform
from models.shapes.materials import DARK, RGB, RUBBER, fabric_rgb, metal_rgb, plastic_rgb, shaded, wood_rgb
from models.shapes.parts import splayed_legs
from models.shapes.primitives import (
    Manifold,
    bar,
    box,
    cyl,
    extrude,
    rbox,
    revolve,
    rot_z,
    rrect,
    softbox,
    sphere,
    torus,
    tube,
    vec,
)


def _chair_back(rng, assembly: Assembly, kind, Wb, hb, bt, col_frame, col_panel, x0, y0, tilt):
    """Chair back in a local frame (x thickness, y up from the seat top, z across), placed at
    (x0, y0) and tilted back by `tilt` degrees."""
    parts: list[tuple[Manifold, RGB]] = []
    pw = uniform(rng, 0.03, 0.055)  # post width
    if kind == "solid":
        r = uniform(rng, 0.0, min(0.25, Wb / 2, hb / 2))
        parts.append((rbox((0, hb / 2, 0), (bt, hb, Wb), r, "x"), col_panel))
    elif kind == "frame":
        r = uniform(rng, 0.0, min(0.2, Wb / 2, hb / 2))
        outer = rrect(Wb, hb, r)
        fw = uniform(rng, 0.05, 0.1)
        hole_h = hb - 2 * fw - uniform(rng, 0.0, 0.3) * hb
        inner = rrect(Wb - 2 * fw, max(hole_h, 0.08), max(r - fw, 0.0) + uniform(rng, 0, 0.05))
        hole_h = max(hole_h, 0.08)
        inner = inner.translate((0.0, hb - fw - hole_h / 2))
        panel = extrude(outer.translate((0.0, hb / 2)) - inner, "zy", -bt / 2, bt / 2)
        parts.append((panel, col_panel))
    else:
        zpost = Wb / 2 - pw / 2
        y_start = -0.03
        for sz in (-1, 1):
            parts.append((box((0, (hb + y_start) / 2, sz * zpost), (bt, hb - y_start, pw)), col_frame))
        rail_h = uniform(rng, 0.05, 0.14)
        top_rail = box((0, hb - rail_h / 2, 0), (bt * 0.9, rail_h, Wb - 0.01))
        if kind in ("slats_v", "spindle"):
            parts.append((top_rail, col_frame))
            low = 0.0
            if rng.random() < 0.5:
                lr = uniform(rng, 0.03, 0.06)
                low = uniform(rng, 0.05, 0.18)
                parts.append((box((0, low + lr / 2, 0), (bt * 0.9, lr, Wb - 0.01)), col_frame))
                low += lr / 2
            n = int(rng.integers(3, 8)) if kind == "slats_v" else int(rng.integers(4, 10))
            inner = Wb - 2 * pw
            sw = uniform(rng, 0.03, min(0.09, inner / n * 0.6)) if kind == "slats_v" else 0.0
            for i in range(n):
                z = -inner / 2 + inner * (i + 0.5) / n
                if kind == "slats_v":
                    s = box((0, (low + hb - rail_h / 2) / 2, z), (bt * 0.5, hb - rail_h / 2 - low, sw))
                else:
                    s = cyl((0, low - 0.01, z), (0, hb - rail_h / 2, z), uniform(rng, 0.011, 0.018), seg=10)
                parts.append((s, col_panel if kind == "slats_v" else col_frame))
        else:  # horizontal slats / ladder back
            n = int(rng.integers(2, 6))
            sh = uniform(rng, 0.04, 0.1)
            lo = uniform(rng, 0.15, 0.45) * hb
            for i in range(n):
                y = hb - sh / 2 - (hb - lo - sh) * i / max(n - 1, 1)
                parts.append((box((0, y, 0), (bt * 0.6, sh, Wb - 0.01)), col_panel))
    # hidden tongue into the seat, so the tilted back always joins it
    parts.append(
        (
            box((0, -0.01, 0), (bt * 0.8, 0.04, Wb * 0.6)),
            col_panel if kind == "solid" else col_frame,
        )
    )
    assembly.add_all(parts, rot_z(tilt), (x0, y0, 0.0))


def _sled_base(rng, assembly: Assembly, D, W, leg_col, ys):
    """Two bent tubes (sled / cantilever base) under a seat at height ys, joined by two cross tubes."""
    tr = uniform(rng, 0.012, 0.02)
    zl = W / 2 - uniform(rng, 0.02, 0.08)
    xf, xr = D / 2 - uniform(rng, 0.03, 0.12), -D / 2 + uniform(rng, 0.03, 0.12)
    for sz in (-1, 1):
        z = sz * zl
        pts = [
            (xf, ys + 0.01, z),
            (xf + uniform(rng, 0, 0.08), tr, z),
            (xr - 0.03, tr, z),
            (xr, ys + 0.01, z),
        ]
        assembly.add(tube(pts, tr, 10), leg_col)
    assembly.add(cyl((xr, ys - 0.02, -zl), (xr, ys - 0.02, zl), tr, seg=10), leg_col)
    assembly.add(cyl((xf, ys - 0.02, -zl), (xf, ys - 0.02, zl), tr, seg=10), leg_col)


def _pedestal_base(rng, assembly: Assembly, leg_col, ys):
    """A swivel column on five (castored or gliding) arms or on a disc, under a seat at height ys."""
    r = uniform(rng, 0.025, 0.045)
    hub_y = uniform(rng, 0.08, 0.13)
    assembly.add(cyl((0, hub_y, 0), (0, ys + 0.01, 0), r, seg=18), leg_col)
    assembly.add(cyl((0, hub_y, 0), (0, hub_y + uniform(rng, 0.15, 0.3), 0), r * 1.6, seg=18), leg_col)
    assembly.add(box((0, ys - 0.02, 0), (0.25, 0.05, 0.22)), DARK)
    if rng.random() < 0.75:
        n = 5
        Ra = uniform(rng, 0.32, 0.45)
        aw = uniform(rng, 0.035, 0.055)
        wheels = rng.random() < 0.8
        ph = uniform(rng, 0, 72)
        assembly.add(cyl((0, hub_y - 0.03, 0), (0, hub_y + 0.04, 0), r * 1.9, seg=18), leg_col)
        for i in range(n):
            a = np.radians(ph + 360 * i / n)
            d = np.array([np.cos(a), 0, np.sin(a)])
            end = d * Ra + np.array([0, 0.07 if wheels else 0.03, 0])
            assembly.add(bar((0, hub_y, 0), end, aw, aw * 0.8), leg_col)
            if wheels:
                assembly.add(cyl(end, end - (0, 0.035, 0), 0.012, seg=8), DARK)
                wr = 0.03
                c = end * (1, 0, 1) + (0, wr, 0) + d * 0.01
                e = np.array([-np.sin(a), 0.0, np.cos(a)]) * 0.0175
                assembly.add(cyl(c - e, c + e, wr, seg=14), RUBBER)
            else:
                assembly.add(sphere(end * (1, 0, 1) + (0, 0.02, 0), 0.025, 10), DARK)
    else:
        Rd = uniform(rng, 0.25, 0.38)
        prof = [
            (0, 0),
            (Rd, 0),
            (Rd * 0.92, 0.03),
            (r * 1.8, hub_y * 0.6),
            (r * 1.8, hub_y + 0.03),
            (0, hub_y + 0.03),
        ]
        assembly.add(revolve(prof, "y", seg=40), leg_col)


def _four_legs(rng, assembly: Assembly, D, W, leg_col, wood, ys):
    """Four (optionally splayed, tapered) legs with stretchers and an apron under a seat at height ys."""
    lt = uniform(rng, 0.035, 0.07)
    round_ = rng.random() < 0.5
    taper = uniform(rng, 0.55, 0.9) if rng.random() < 0.5 else 1.0
    inset = uniform(rng, 0.0, 0.07)
    splay = uniform(rng, 0.01, 0.07) if rng.random() < 0.3 else 0.0
    xl, zl = D / 2 - lt / 2 - inset, W / 2 - lt / 2 - inset
    tops = [(sx * xl, ys + 0.005, sz * zl) for sx in (-1, 1) for sz in (-1, 1)]
    bots = splayed_legs(rng, assembly, tops, 0.0, lt, leg_col, round_, taper, splay)
    st = pick(rng, [None, "H", "box", "side"], [0.35, 0.2, 0.3, 0.15])
    if st is not None:
        f = uniform(rng, 0.15, 0.4)
        y = f * ys
        mid = [(vec(b) * (1 - f) + vec(p) * f) for b, p in zip(bots, tops, strict=True)]
        sr = uniform(rng, 0.011, 0.018)
        fb = {(int(np.sign(p[0])), int(np.sign(p[2]))): p for p in mid}
        for p in fb.values():
            p[1] = y
        pairs = []
        if st in ("box", "side"):
            pairs += [(fb[(-1, -1)], fb[(1, -1)]), (fb[(-1, 1)], fb[(1, 1)])]
        if st == "box":
            pairs += [(fb[(1, -1)], fb[(1, 1)]), (fb[(-1, -1)], fb[(-1, 1)])]
        if st == "H":
            a = (fb[(-1, -1)] + fb[(1, -1)]) / 2
            b = (fb[(-1, 1)] + fb[(1, 1)]) / 2
            pairs += [(fb[(-1, -1)], fb[(1, -1)]), (fb[(-1, 1)], fb[(1, 1)]), (a, b)]
        for a, b in pairs:
            assembly.add(cyl(a, b, sr, seg=10), leg_col)
    if leg_col == wood and rng.random() < 0.6:
        ah = uniform(rng, 0.04, 0.09)
        at = 0.022
        yA = ys - ah / 2 + 0.002
        assembly.add(box((xl, yA, 0), (at, ah, 2 * zl)), leg_col)
        assembly.add(box((-xl, yA, 0), (at, ah, 2 * zl)), leg_col)
        assembly.add(box((0, yA, zl), (2 * xl, ah, at)), leg_col)
        assembly.add(box((0, yA, -zl), (2 * xl, ah, at)), leg_col)


def _arm_rests(rng, assembly: Assembly, D, H, W, leg_col, seat_col, t, tilt, upholstered, x0):
    """Two arm rests on posts, from the back (x0, tilted by tilt degrees) to near the seat front."""
    ha = uniform(rng, 0.18, 0.3)
    aw = uniform(rng, 0.045, 0.08)
    ath = uniform(rng, 0.025, 0.045)
    xa1 = D / 2 - uniform(rng, 0.02, 0.15)
    xa0 = x0 - np.tan(np.radians(tilt)) * ha - 0.01
    za = W / 2 - aw / 2 + uniform(rng, 0.0, 0.01)
    zsup = min(za, W / 2 - 0.035)
    arm_col = seat_col if (upholstered and rng.random() < 0.5) else leg_col
    for sz in (-1, 1):
        assembly.add(rbox(((xa0 + xa1) / 2, H + ha, sz * za), (xa1 - xa0, ath, aw), aw / 2.5), arm_col)
        xs = xa1 - uniform(rng, 0.04, 0.15)
        assembly.add(
            cyl(
                (xs, H - t / 2, sz * zsup),
                (xs, H + ha, sz * zsup),
                uniform(rng, 0.013, 0.02),
                seg=12,
            ),
            leg_col,
        )
        xb = x0 + 0.04
        assembly.add(cyl((xb, H - t / 2, sz * zsup), (xb, H + ha, sz * zsup), 0.015, seg=10), leg_col)


def build(rng, assembly: Assembly) -> str:
    W = uniform(rng, 0.85, 1.1)
    D = uniform(rng, 0.8, 1.05)
    H = uniform(rng, 0.8, 1.0)
    t = uniform(rng, 0.04, 0.11)
    base = pick(rng, ["legs", "pedestal", "sled"], [0.65, 0.23, 0.12])
    wood = wood_rgb(rng)
    if base == "legs":
        leg_col = wood if rng.random() < 0.65 else metal_rgb(rng)
    else:
        leg_col = metal_rgb(rng, [0, 1, 2, 3])
    upholstered = rng.random() < (0.85 if base == "pedestal" else 0.45)
    if upholstered:
        seat_col = fabric_rgb(rng)
    else:
        seat_col = wood if (leg_col == wood or rng.random() < 0.5) else plastic_rgb(rng)
    ys = H - t
    if upholstered:
        assembly.add(softbox((0, H - t / 2, 0), (D, t, W), min(t / 2 - 0.004, 0.05)), seat_col)
    else:
        assembly.add(rbox((0, H - t / 2, 0), (D, t, W), uniform(rng, 0.0, 0.12)), seat_col)

    if base == "legs":
        _four_legs(rng, assembly, D, W, leg_col, wood, ys)
    elif base == "pedestal":
        _pedestal_base(rng, assembly, leg_col, ys)
    else:  # sled / cantilever tubes
        _sled_base(rng, assembly, D, W, leg_col, ys)

    kind = pick(rng, ["solid", "slats_v", "slats_h", "spindle", "frame"], [0.35, 0.17, 0.17, 0.13, 0.18])
    if base == "pedestal" and kind in ("spindle", "slats_v"):
        kind = "solid"
    Wb = W * uniform(rng, 0.8, 1.0)
    hb = uniform(rng, 0.6, 1.15)
    bt = uniform(rng, 0.03, 0.08) if kind in ("solid", "frame") else uniform(rng, 0.03, 0.05)
    tilt = uniform(rng, 0.0, 16.0)
    gap = uniform(rng, 0.05, 0.2) if (kind == "solid" and rng.random() < 0.3) else 0.0
    col_panel = seat_col if (upholstered or kind in ("solid", "frame")) else wood
    col_frame = leg_col if (kind != "solid") else col_panel
    if upholstered and kind in ("slats_v", "slats_h", "spindle"):
        col_frame = leg_col
        col_panel = seat_col
    x0 = -D / 2 + bt / 2 + uniform(rng, 0.0, 0.03)
    if gap > 0:
        for sz in (-1, 1):
            assembly.add(box((x0, H + gap / 2, sz * Wb * 0.3), (bt * 0.7, gap + 0.04, 0.05)), leg_col)
    _chair_back(rng, assembly, kind, Wb, hb, bt, col_frame, col_panel, x0, H + gap - 0.005, tilt)

    if rng.random() < 0.35:  # arm rests
        _arm_rests(rng, assembly, D, H, W, leg_col, seat_col, t, tilt, upholstered, x0)
    return f"{base}/{kind}"


def _rod_rectangle(assembly: Assembly, corners, r: float, col) -> None:
    """A closed loop of rods of radius r through four corners (3,), with a ball at each corner."""
    for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
        assembly.add(cyl(a, b, r, seg=10), col)
    for c in corners:
        assembly.add(sphere(c, r, 10), col)


def _wire_chair(rng, assembly: Assembly) -> str:
    """A chair of thin round rods (0.022-0.036 thick): seat and back rims filled with a rod grid
    or parallel rods, four splayed rod legs with cross braces, sometimes a thin seat pad."""
    rod_col = metal_rgb(rng) if rng.random() < 0.7 else plastic_rgb(rng)
    r = uniform(rng, 0.011, 0.018)
    W, D, H = uniform(rng, 0.8, 1.05), uniform(rng, 0.75, 1.0), uniform(rng, 0.8, 1.0)
    pattern = pick(rng, ["grid", "rods"])
    step = uniform(rng, 0.06, 0.13)
    seat = [vec((D / 2, H, W / 2)), vec((-D / 2, H, W / 2)), vec((-D / 2, H, -W / 2)), vec((D / 2, H, -W / 2))]
    _rod_rectangle(assembly, seat, r, rod_col)
    for z in np.arange(-W / 2 + step, W / 2 - step / 2, step):  # rods front to back
        assembly.add(cyl((-D / 2, H, z), (D / 2, H, z), r * 0.8, seg=8), rod_col)
    if pattern == "grid":
        for x in np.arange(-D / 2 + step, D / 2 - step / 2, step):
            assembly.add(cyl((x, H, -W / 2), (x, H, W / 2), r * 0.8, seg=8), rod_col)
    hb, tilt = uniform(rng, 0.6, 1.0), uniform(rng, 0.05, 0.25)
    top_w = W / 2 * uniform(rng, 0.75, 1.0)
    back = [vec((-D / 2, H, W / 2)), vec((-D / 2 - tilt, H + hb, top_w)), vec((-D / 2 - tilt, H + hb, -top_w))]
    back.append(vec((-D / 2, H, -W / 2)))
    _rod_rectangle(assembly, back, r, rod_col)
    for f in np.arange(step, 1.0, step / max(hb, 0.3))[:12]:  # rods across the back, bottom to top
        y = H + f * hb
        half = W / 2 + (top_w - W / 2) * f
        assembly.add(cyl((-D / 2 - tilt * f, y, -half), (-D / 2 - tilt * f, y, half), r * 0.8, seg=8), rod_col)
    splay = uniform(rng, 0.0, 0.12)
    leg_col = shaded(rod_col, uniform(rng, 0.6, 0.85))
    mids = {}
    for sx in (-1, 1):  # legs from the seat rim's corners
        for sz in (-1, 1):
            top = vec((sx * D / 2, H, sz * W / 2))
            foot = top * (1 + splay, 0, 1 + splay)
            assembly.add(cyl(foot, top, r * 1.2, seg=10), leg_col)
            mids[(sx, sz)] = (foot + top) / 2
    if rng.random() < 0.7:  # a brace between the front and back leg of each side, at mid height
        for sz in (-1, 1):
            assembly.add(cyl(mids[(-1, sz)], mids[(1, sz)], r, seg=8), rod_col)
    if rng.random() < 0.4:
        pad = uniform(rng, 0.02, 0.04)
        assembly.add(
            softbox((0, H + r * 0.5 + pad / 2, 0), (D * 0.85, pad, W * 0.85), pad / 2 - 0.002), fabric_rgb(rng)
        )
    return f"wire/{pattern}"


def _stool(rng, assembly: Assembly) -> str:
    """A stool: a round or square seat on three or four splayed legs with a footrest ring, a
    bar stool or a low one, sometimes with a low back on two rods."""
    legs = int(pick(rng, [3, 4]))
    leg_col = metal_rgb(rng) if rng.random() < 0.5 else wood_rgb(rng)
    seat_col = wood_rgb(rng) if rng.random() < 0.5 else fabric_rgb(rng)
    R = uniform(rng, 0.25, 0.38)
    H = uniform(rng, 0.9, 1.5) if rng.random() < 0.6 else uniform(rng, 0.45, 0.7)
    t = uniform(rng, 0.04, 0.09)
    if rng.random() < 0.6:
        assembly.add(cyl((0, H - t, 0), (0, H, 0), R, R * uniform(rng, 0.9, 1.0), seg=40), seat_col)
    else:
        assembly.add(rbox((0, H - t / 2, 0), (2 * R, t, 2 * R), uniform(rng, 0.02, 0.1)), seat_col)
    lt = uniform(rng, 0.022, 0.05)
    splay = uniform(rng, 0.1, 0.3)
    phase = uniform(rng, 0, 2 * np.pi)
    tops, feet = [], []
    for i in range(legs):
        a = phase + 2 * np.pi * i / legs
        d = np.array([np.cos(a), 0.0, np.sin(a)])
        tops.append(d * R * 0.7 + (0, H - t + 0.01, 0))
        feet.append(d * R * (0.7 + splay * H))
        assembly.add(cyl(feet[-1], tops[-1], lt / 2, seg=12), leg_col)
    y_ring = H * uniform(rng, 0.25, 0.4)
    f = y_ring / (H - t)
    ring_r = R * (0.7 + splay * H * (1 - f))
    assembly.add(torus((0, y_ring, 0), ring_r, uniform(rng, 0.01, 0.018), "y", seg=40, seg_r=8), leg_col)
    if rng.random() < 0.3:  # a low back on two rods at -X
        hb = uniform(rng, 0.15, 0.3)
        for sz in (-1, 1):
            assembly.add(
                cyl((-R * 0.8, H - t / 2, sz * R * 0.4), (-R * 0.8, H + hb, sz * R * 0.4), 0.012, seg=8), leg_col
            )
        assembly.add(rbox((-R * 0.8, H + hb, 0), (0.03, 0.08, R * 1.2), 0.01, "x"), seat_col)
    return f"stool/{legs}"


def build_extended(rng, assembly: Assembly) -> str:
    """Seeds from FIRST_EXTENDED_SEED on: a wire chair or a stool now and then, else :func:`build`."""
    return sometimes(rng, assembly, 0.35, [_wire_chair, _stool], build)


def _shell_profile(D: float, H: float, hb: float, tilt_deg: float, rb: float, th: float) -> np.ndarray:
    """Side view (x forward, y up) of a moulded seat-and-back shell: a polygon ((n, 2) points)
    of thickness th around a centre line that runs from a curled front lip over the seat at
    height H, bends up with radius rb at the rear and rises hb, leaning back by tilt_deg."""
    xb = -D / 2 + rb
    line = [(D / 2 + 0.02, H - 0.045), (D / 2 - 0.02, H - 0.005)]
    line += [(x, H) for x in np.linspace(D / 2 - 0.07, xb, 6)]
    t = np.radians(tilt_deg)
    theta = np.linspace(-np.pi / 2, -np.pi + t, 9)[1:]
    line += [(xb + rb * np.cos(a), H + rb + rb * np.sin(a)) for a in theta]
    top = np.array(line[-1]) + hb * np.array([-np.sin(t), np.cos(t)])
    line.append(tuple(top))
    pts = np.asarray(line, dtype=np.float64)
    tangent = np.gradient(pts, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
    return np.concatenate([pts + normal * th / 2, (pts - normal * th / 2)[::-1]])


def _shell_chair(rng, assembly: Assembly) -> str:
    """A moulded shell chair: one thin (0.02-0.035) curved seat-and-back plate, its back narrowed
    towards the top, on four thin splayed rods, an Eiffel rod base or a tulip column."""
    W, D, H = uniform(rng, 0.8, 1.0), uniform(rng, 0.75, 0.95), uniform(rng, 0.8, 0.95)
    th = uniform(rng, 0.02, 0.035)
    hb, tilt, rb = uniform(rng, 0.5, 0.85), uniform(rng, 5.0, 20.0), uniform(rng, 0.1, 0.25)
    shell_col = plastic_rgb(rng) if rng.random() < 0.7 else wood_rgb(rng)
    side = extrude(_shell_profile(D, H, hb, tilt, rb, th), "xy", -W / 2, W / 2)
    top_w = W * uniform(rng, 0.6, 0.95)
    top_y = H + rb + hb
    plan = np.array([(-W / 2, -1.0), (W / 2, -1.0), (W / 2, H), (top_w / 2, top_y), (-top_w / 2, top_y), (-W / 2, H)])
    assembly.add(side ^ extrude(plan, "zy", -2.0, 2.0), shell_col)
    leg_col = metal_rgb(rng) if rng.random() < 0.6 else wood_rgb(rng)
    # no sled base: sled chairs are the chairs' held-out family, and no near relative of theirs
    # may be trained on
    base = pick(rng, ["rods", "eiffel", "tulip"], [0.45, 0.3, 0.25])
    ys = H - th / 2
    if base == "tulip":  # one column flaring into a round foot
        r, rf = uniform(rng, 0.03, 0.05), uniform(rng, 0.26, 0.36)
        profile = [(0, 0), (rf, 0), (rf * 0.95, 0.02), (r * 2.2, 0.09), (r, 0.2), (r, ys + 0.01), (0, ys + 0.01)]
        assembly.add(revolve(profile, "y", seg=40), leg_col)
        return "shell/tulip"
    bracket_y = ys - 0.012
    assembly.add(box((0.0, bracket_y, 0.0), (D * 0.55, 0.03, W * 0.55)), DARK if base == "eiffel" else leg_col)
    r = uniform(rng, 0.01, 0.02)
    splay = uniform(rng, 0.05, 0.15)
    tops = [vec((sx * D * 0.25, bracket_y, sz * W * 0.25)) for sx in (-1, 1) for sz in (-1, 1)]
    feet = [vec((p[0] * (1.6 + splay * 4), 0.0, p[2] * (1.6 + splay * 4))) for p in tops]
    for a, b in zip(feet, tops, strict=True):
        assembly.add(cyl(a, b, r, seg=10), leg_col)
    if base == "eiffel":  # crossed rods between neighbouring legs, joined at a ring height
        f = uniform(rng, 0.3, 0.5)
        mids = [a * (1 - f) + b * f for a, b in zip(feet, tops, strict=True)]
        for i, j in ((0, 1), (2, 3), (0, 2), (1, 3)):
            assembly.add(cyl(feet[i] * 0.98 + tops[i] * 0.02, tops[j], r * 0.7, seg=8), leg_col)
            assembly.add(cyl(mids[i], mids[j], r * 0.7, seg=8), leg_col)
    return f"shell/{base}"


def _rocking_chair(rng, assembly: Assembly) -> str:
    """A rocking chair: a seat on four round legs that stand on two curved runners (rockers)
    longer than the seat, a tall tilted back (spindles, slats, frame or solid), often arm rests."""
    W, D, H = uniform(rng, 0.8, 1.0), uniform(rng, 0.8, 1.0), uniform(rng, 0.75, 0.95)
    t = uniform(rng, 0.04, 0.08)
    wood = wood_rgb(rng)
    leg_col = wood if rng.random() < 0.8 else metal_rgb(rng)
    upholstered = rng.random() < 0.35
    seat_col = fabric_rgb(rng) if upholstered else wood
    if upholstered:
        assembly.add(softbox((0, H - t / 2, 0), (D, t, W), min(t / 2 - 0.004, 0.04)), seat_col)
    else:
        assembly.add(rbox((0, H - t / 2, 0), (D, t, W), uniform(rng, 0.0, 0.1)), seat_col)
    L = D * uniform(rng, 1.35, 1.8)  # runner length along x
    R = uniform(rng, 1.4, 3.0)  # runner radius: the rocking curve
    rh, rw = uniform(rng, 0.035, 0.06), uniform(rng, 0.025, 0.045)
    lt = uniform(rng, 0.035, 0.055)
    xl, zl = D / 2 - lt / 2 - 0.02, W / 2 - lt / 2 - 0.02
    x = np.linspace(-L / 2, L / 2, 25)
    x_mid = uniform(rng, -0.1, 0.05)  # the lowest point: the chair leans a little back at rest
    lower = R - np.sqrt(R**2 - (x - x_mid) ** 2)
    band = np.concatenate([np.stack([x, lower], 1), np.stack([x, lower + rh], 1)[::-1]])
    for sz in (-1, 1):
        assembly.add(extrude(band, "xy", sz * zl - rw / 2, sz * zl + rw / 2), leg_col)
    for sx in (-1, 1):
        foot_y = R - np.sqrt(R**2 - (sx * xl - x_mid) ** 2) + rh * 0.5
        for sz in (-1, 1):
            assembly.add(cyl((sx * xl, foot_y, sz * zl), (sx * xl, H - t + 0.005, sz * zl), lt / 2, seg=12), leg_col)
    if rng.random() < 0.6:  # side stretchers between front and back legs
        ys = H * uniform(rng, 0.3, 0.5)
        for sz in (-1, 1):
            assembly.add(cyl((-xl, ys, sz * zl), (xl, ys, sz * zl), 0.014, seg=8), leg_col)
    kind = pick(rng, ["spindle", "slats_v", "slats_h", "frame", "solid"], [0.3, 0.25, 0.15, 0.15, 0.15])
    Wb, hb = W * uniform(rng, 0.85, 1.0), uniform(rng, 0.8, 1.25)
    bt = uniform(rng, 0.03, 0.05)
    tilt = uniform(rng, 8.0, 22.0)
    col_panel = seat_col if kind in ("solid", "frame") else wood
    x0 = -D / 2 + bt / 2 + 0.01
    _chair_back(rng, assembly, kind, Wb, hb, bt, leg_col, col_panel, x0, H - 0.005, tilt)
    if rng.random() < 0.6:
        _arm_rests(rng, assembly, D, H, W, leg_col, seat_col, t, tilt, upholstered, x0)
    return f"rocking/{kind}"


def _block_stool(rng, assembly: Assembly) -> str:
    """A backless stool of straight square or round legs (slightly splayed or not) under a
    square or oblong seat, joined by stretchers on one or two levels: a bar, kitchen or low stool."""
    W = uniform(rng, 0.35, 0.6)
    D = W * uniform(rng, 0.8, 1.25)
    H = uniform(rng, 0.45, 0.85) if rng.random() < 0.6 else uniform(rng, 0.85, 1.2)
    t = uniform(rng, 0.03, 0.07)
    col = wood_rgb(rng) if rng.random() < 0.7 else metal_rgb(rng)
    seat_col = col if rng.random() < 0.6 else (fabric_rgb(rng) if rng.random() < 0.5 else plastic_rgb(rng))
    over = uniform(rng, 0.0, 0.05)
    assembly.add(rbox((0, H - t / 2, 0), (D + 2 * over, t, W + 2 * over), uniform(rng, 0.0, 0.04)), seat_col)
    lt = uniform(rng, 0.03, 0.055)
    splay = uniform(rng, 0.02, 0.08) if rng.random() < 0.5 else 0.0
    xl, zl = D / 2 - lt / 2, W / 2 - lt / 2
    tops = [(sx * xl, H - t + 0.005, sz * zl) for sx in (-1, 1) for sz in (-1, 1)]
    bots = splayed_legs(rng, assembly, tops, 0.0, lt, col, rng.random() < 0.4, 1.0, splay)
    fb = {(int(np.sign(p[0])), int(np.sign(p[2]))): (vec(b), vec(p)) for b, p in zip(bots, tops, strict=True)}
    levels = [uniform(rng, 0.15, 0.35)] + ([uniform(rng, 0.55, 0.75)] if rng.random() < 0.5 else [])
    sw = uniform(rng, 0.02, 0.035)
    for k, f in enumerate(levels):  # stretchers all round, staggered in height on two sides
        at = {key: b * (1 - f) + p * f for key, (b, p) in fb.items()}
        dy = np.array([0.0, 0.04 if k == 0 else 0.0, 0.0])
        for a, b in (((-1, -1), (1, -1)), ((-1, 1), (1, 1))):
            assembly.add(bar(at[a], at[b], sw, sw), col)
        for a, b in (((1, -1), (1, 1)), ((-1, -1), (-1, 1))):
            assembly.add(bar(at[a] + dy, at[b] + dy, sw, sw), col)
    return "stool/block"


def _club_armchair(rng, assembly: Assembly) -> str:
    """An upholstered armchair: a deep base, a seat cushion, thick arms that reach the base and
    a back, all soft boxes; on short legs or a skirt to the floor; a wing chair's back is taller,
    with side wings at its top."""
    W, D = uniform(rng, 0.8, 1.1), uniform(rng, 0.8, 1.0)
    fab = fabric_rgb(rng)
    cush = shaded(fab, uniform(rng, 0.88, 1.08))
    wing = rng.random() < 0.35
    legs = rng.random() < 0.7
    y0 = uniform(rng, 0.06, 0.16) if legs else 0.0
    bh, ch = uniform(rng, 0.15, 0.28), uniform(rng, 0.08, 0.15)
    aw, ha = uniform(rng, 0.1, 0.22), uniform(rng, 0.55, 0.7)
    hb = uniform(rng, 1.0, 1.25) if wing else uniform(rng, 0.75, 0.95)
    bt, rr = uniform(rng, 0.12, 0.22), uniform(rng, 0.02, 0.05)
    assembly.add(softbox((0, y0 + bh / 2, 0), (D, bh, W), rr), fab)
    if legs:
        leg_col = wood_rgb(rng) if rng.random() < 0.7 else metal_rgb(rng)
        lt = uniform(rng, 0.03, 0.05)
        splay = uniform(rng, 0.0, 0.04)
        tops = [(sx * (D / 2 - 0.07), y0 + 0.01, sz * (W / 2 - 0.07)) for sx in (-1, 1) for sz in (-1, 1)]
        splayed_legs(rng, assembly, tops, 0.0, lt, leg_col, rng.random() < 0.6, uniform(rng, 0.6, 1.0), splay)
    else:
        assembly.add(box((0, 0.02, 0), (D - 0.04, 0.05, W - 0.04)), DARK)
    assembly.add(softbox((-D / 2 + bt / 2, (y0 + hb) / 2, 0), (bt, hb - y0, W), rr * 2), fab)
    for sz in (-1, 1):
        z = sz * (W / 2 - aw / 2)
        assembly.add(softbox((0.02, (y0 + ha) / 2, z), (D + 0.04, ha - y0, aw), min(rr * 2, aw / 3)), fab)
        if wing:
            wd, wh = uniform(rng, 0.2, 0.35), uniform(rng, 0.3, 0.45)
            c = (-D / 2 + bt + wd / 2 - 0.03, hb - wh / 2 - 0.02, sz * (W / 2 - 0.04))
            assembly.add(softbox(c, (wd, wh, 0.08), 0.035), fab)
    seat_d, seat_w = D - bt + 0.02, W - 2 * aw + 0.02
    yc = y0 + bh + ch / 2 - 0.01
    assembly.add(softbox((D / 2 - seat_d / 2, yc, 0), (seat_d, ch, seat_w), min(ch / 2 - 0.005, 0.05)), cush)
    if rng.random() < 0.6:  # a back cushion
        bch, bct = hb - (y0 + bh + ch) - uniform(rng, 0.05, 0.12), uniform(rng, 0.08, 0.15)
        c = (-D / 2 + bt + bct / 2 - 0.02, y0 + bh + ch + bch / 2 - 0.02, 0)
        assembly.add(softbox(c, (bct, bch, seat_w), min(bct / 2 - 0.005, 0.05), R=rot_z(uniform(rng, 4, 12))), cush)
    return f"{'wing' if wing else 'club'}/{'legs' if legs else 'skirt'}"


def build_extended_2(rng, assembly: Assembly) -> str:
    """Seeds from SECOND_EXTENDED_SEED on: a shell chair, a rocking chair, a backless block stool
    or an upholstered club or wing armchair now and then (44 %), else :func:`build_extended`
    (whose wire chairs, stools and classic chairs stay in the mix)."""
    return sometimes(rng, assembly, 0.44, [_shell_chair, _rocking_chair, _block_stool, _club_armchair], build_extended)
