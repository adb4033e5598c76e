"""Procedural ShapeNet-like shapes: 13 parametric families mirroring ShapeNet Core (3D-R2N2 set).

``make_shape(category, seed)`` builds one object from primitives (boxes, cylinders, cones,
spheres, tori, extrusions, revolutions, lofts and swept tubes), unions them with manifold3d, and
returns a single watertight, coloured ``trimesh.Trimesh`` in the aligned frame of
:mod:`disn_cli.conventions`: +Y up, the object's front towards +X, normalised into the unit sphere
(max vertex radius exactly 1, area-weighted surface centroid at the origin).

Every part carries a material colour; parts are made "originals" in manifold3d before the
boolean so that each output triangle knows the part it came from (``MeshGL.run_original_id``),
which gives exact per-face colours through unions and cuts.  Cut faces (grooves, recesses, holes)
take the colour of their cutter.

Shapes are built in nominal units where the object spans about 2 (radius about 1), so the
nominal sizes below are close to the normalised ones: thin parts are >= ~0.018 thick nominally,
so they stay >= ~0.01 thick after normalisation and survive a 256^3 grid over [-1.05, 1.05]^3.

Everything is reproducible from (category, seed): the random stream is
``numpy.random.default_rng(SeedSequence([crc32(category), seed mod 2**64]))``.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Sequence

import manifold3d as m3d
import numpy as np
import trimesh

from disn_cli.conventions import normalize_vertices

__all__ = ["CATEGORIES", "SYNSET_IDS", "make_shape"]

CATEGORIES: tuple[str, ...] = (
    "airplane",
    "bench",
    "cabinet",
    "car",
    "chair",
    "display",
    "lamp",
    "loudspeaker",
    "rifle",
    "sofa",
    "table",
    "telephone",
    "watercraft",
)

#: ShapeNet Core synset (WordNet offset) of each category, as in 3D-R2N2's 13-class split.
SYNSET_IDS: dict[str, str] = {
    "airplane": "02691156",
    "bench": "02828884",
    "cabinet": "02933112",
    "car": "02958343",
    "chair": "03001627",
    "display": "03211117",
    "lamp": "03636649",
    "loudspeaker": "03691459",
    "rifle": "04090263",
    "sofa": "04256520",
    "table": "04379243",
    "telephone": "04401088",
    "watercraft": "04530566",
}

M = m3d.Manifold
CS = m3d.CrossSection
_EO = m3d.FillRule.EvenOdd
_ROUND = m3d.JoinType.Round

Vec = Sequence[float] | np.ndarray
RGB = tuple[int, int, int]

# --------------------------------------------------------------------------------------------
# materials


_WOODS: tuple[RGB, ...] = (
    (214, 181, 135),
    (190, 146, 98),
    (160, 112, 70),
    (128, 84, 52),
    (98, 64, 40),
    (72, 48, 32),
    (228, 204, 165),
    (170, 98, 62),
)
_METALS: tuple[RGB, ...] = (
    (176, 178, 184),
    (212, 214, 220),
    (42, 42, 46),
    (112, 114, 120),
    (188, 160, 92),
    (236, 236, 236),
    (150, 104, 76),
)
_PLASTICS: tuple[RGB, ...] = (
    (244, 244, 244),
    (28, 28, 31),
    (108, 110, 115),
    (196, 44, 40),
    (40, 88, 178),
    (232, 192, 52),
    (58, 146, 88),
    (238, 128, 48),
    (168, 198, 220),
)
_PAINTS: tuple[RGB, ...] = (
    (178, 22, 28),
    (24, 56, 140),
    (236, 236, 238),
    (22, 22, 25),
    (168, 172, 178),
    (230, 182, 20),
    (30, 98, 60),
    (98, 20, 34),
    (228, 98, 24),
    (70, 120, 170),
)
GLASS: RGB = (28, 36, 48)
RUBBER: RGB = (26, 26, 28)
DARK: RGB = (45, 45, 48)


def _clip(c) -> RGB:
    c = np.clip(np.round(np.asarray(c, dtype=np.float64)), 0, 255).astype(int)
    return int(c[0]), int(c[1]), int(c[2])


def _jitter(rng: np.random.Generator, rgb: Vec, amount: float = 10.0) -> RGB:
    return _clip(np.asarray(rgb, dtype=np.float64) + rng.uniform(-amount, amount, 3))


def _shade(rgb: Vec, f: float) -> RGB:
    """Darker (f < 1) or lighter (f > 1) version of a colour."""
    c = np.asarray(rgb, dtype=np.float64)
    return _clip(c * f if f <= 1 else c + (255 - c) * (f - 1))


def _hsv(h: float, s: float, v: float) -> RGB:
    i = int(h * 6.0) % 6
    f = h * 6.0 - int(h * 6.0)
    p, q, t = v * (1 - s), v * (1 - f * s), v * (1 - (1 - f) * s)
    r, g, b = [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i]
    return _clip((255 * r, 255 * g, 255 * b))


def _wood(rng) -> RGB:
    return _jitter(rng, _WOODS[rng.integers(len(_WOODS))], 12)


def _metal(rng, kinds: Sequence[int] | None = None) -> RGB:
    kinds = range(len(_METALS)) if kinds is None else kinds
    return _jitter(rng, _METALS[kinds[rng.integers(len(kinds))]], 6)


def _plastic(rng) -> RGB:
    return _jitter(rng, _PLASTICS[rng.integers(len(_PLASTICS))], 8)


def _paint(rng) -> RGB:
    return _jitter(rng, _PAINTS[rng.integers(len(_PAINTS))], 8)


def _fabric(rng) -> RGB:
    if rng.random() < 0.35:  # neutrals: greys, beiges, browns
        return _hsv(rng.uniform(0.05, 0.12), rng.uniform(0.0, 0.3), rng.uniform(0.25, 0.85))
    return _hsv(rng.random(), rng.uniform(0.2, 0.65), rng.uniform(0.3, 0.8))


# --------------------------------------------------------------------------------------------
# geometry helpers (all return manifold3d.Manifold, nominal units)


def _v(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)


def _rx(deg: float) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=np.float64)


def _ry(deg: float) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=np.float64)


def _rz(deg: float) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=np.float64)


def _tf(m: M, R: np.ndarray | None = None, t: Vec = (0.0, 0.0, 0.0)) -> M:
    R = np.eye(3) if R is None else np.asarray(R, dtype=np.float64)
    return m.transform(np.concatenate([R, _v(t)[:, None]], axis=1))


def _frame(d: np.ndarray) -> np.ndarray:
    """Rotation whose third column is the unit vector d."""
    z = d / np.linalg.norm(d)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)


def box(c: Vec, s: Vec, R: np.ndarray | None = None) -> M:
    """Box of size s centred at c, optionally rotated by R about its centre."""
    return _tf(M.cube(tuple(float(x) for x in s), True), R, c)


def box_span(lo: Vec, hi: Vec) -> M:
    lo, hi = _v(lo), _v(hi)
    return box((lo + hi) / 2, np.abs(hi - lo))


def cyl(p0: Vec, p1: Vec, r0: float, r1: float | None = None, seg: int = 16) -> M:
    """Cylinder / cone frustum from p0 (radius r0) to p1 (radius r1)."""
    p0, p1 = _v(p0), _v(p1)
    d = p1 - p0
    L = float(np.linalg.norm(d))
    m = M.cylinder(L, float(r0), float(r0 if r1 is None else r1), int(seg))
    return _tf(m, _frame(d), p0)


def cyl_axis(c: Vec, axis: str, length: float, r: float, r1: float | None = None, seg=16) -> M:
    """Centred cylinder along a coordinate axis ('x', 'y' or 'z')."""
    c = _v(c)
    e = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}[axis]
    return cyl(c - e * length / 2, c + e * length / 2, r, r1, seg)


def sphere(c: Vec, r: float, seg: int = 16) -> M:
    return M.sphere(float(r), int(seg)).translate(tuple(_v(c)))


def ellipsoid(c: Vec, radii: Vec, seg: int = 16, R: np.ndarray | None = None) -> M:
    m = M.sphere(1.0, int(seg)).scale(tuple(_v(radii)))
    return _tf(m, R, c)


def hull_pts(pts) -> M:
    return M.hull_points(np.asarray(pts, dtype=np.float64))


def capsule(p0: Vec, p1: Vec, r: float, seg: int = 12) -> M:
    return M.batch_hull([sphere(p0, r, seg), sphere(p1, r, seg)])


def tube(points, r: float, seg: int = 10, joints: bool = True) -> M:
    """Swept round tube through a polyline: cylinders with spheres at the joints."""
    pts = [_v(p) for p in points]
    parts = [cyl(a, b, r, r, seg) for a, b in zip(pts[:-1], pts[1:], strict=True)]
    if joints:
        parts += [sphere(p, r, seg) for p in pts[1:-1]]
    return M.batch_boolean(parts, m3d.OpType.Add)


def sq_post(p0: Vec, p1: Vec, s0: float, s1: float | None = None) -> M:
    """Axis-aligned square post (tapered if s1 given) from p0 (side s0) to p1 (side s1)."""
    s1 = s0 if s1 is None else s1
    pts = []
    for p, s in ((_v(p0), s0), (_v(p1), s1)):
        for dx in (-s / 2, s / 2):
            for dz in (-s / 2, s / 2):
                pts.append(p + np.array([dx, 0.0, dz]))
    return hull_pts(pts)


def bar(p0: Vec, p1: Vec, w: float, h: float | None = None) -> M:
    """Rectangular beam between two points (w wide, h high; up-vector kept near +Y)."""
    h = w if h is None else h
    p0, p1 = _v(p0), _v(p1)
    d = p1 - p0
    L = float(np.linalg.norm(d))
    x = d / L
    up = np.array([0.0, 1.0, 0.0]) if abs(x[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    z = np.cross(x, up)
    z /= np.linalg.norm(z)
    y = np.cross(z, x)
    R = np.stack([x, y, z], axis=1)
    return box((p0 + p1) / 2, (L, h, w), R)


def _cs(poly) -> CS:
    if isinstance(poly, CS):
        return poly
    return CS(_polys(poly), _EO)


def _polys(poly) -> list[np.ndarray]:
    """A polygon ((n, 2) points) or a list of polygons -> list of (n, 2) float arrays."""
    if isinstance(poly, np.ndarray):
        return [poly.astype(np.float64)] if poly.ndim == 2 else [np.asarray(p, np.float64) for p in poly]
    first = poly[0]
    if np.ndim(first) == 1 and len(first) == 2 and np.isscalar(first[0]):
        return [np.asarray(poly, dtype=np.float64)]
    return [np.asarray(p, dtype=np.float64) for p in poly]


# Extrusion planes: polygon coordinates (u, v) -> world, extrusion along the third axis.
_PLANE_R = {
    "xy": np.eye(3),  # (u, v) = (x, y), along +z
    "xz": np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),  # (u, v) = (x, z), along +y
    "zy": np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]]),  # (u, v) = (z, y), along +x
}


def extrude(poly, plane: str, lo: float, hi: float) -> M:
    """Extrude polygon(s) given in plane coordinates between lo and hi along the normal axis."""
    if isinstance(poly, CS):
        cs = poly
        if plane == "xz":
            cs = cs.mirror((0.0, 1.0))
    else:
        polys = [p.copy() for p in _polys(poly)]
        if plane == "xz":
            for p in polys:
                p[:, 1] *= -1
        cs = _cs(polys)
    m = cs.extrude(float(hi - lo))
    t = {"xy": (0, 0, lo), "xz": (0, lo, 0), "zy": (hi, 0, 0)}[plane]
    return _tf(m, _PLANE_R[plane], t)


# Revolution axes: revolve() makes the profile's y the local z axis.
_REV_R = {
    "z": np.eye(3),
    "y": np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),
    "x": np.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]]),
}


def revolve(profile, axis: str = "y", c: Vec = (0, 0, 0), seg: int = 32) -> M:
    """Solid of revolution of a (radius, height) profile about a coordinate axis through c."""
    m = _cs(profile).revolve(int(seg))
    return _tf(m, _REV_R[axis], c)


def rrect(w: float, h: float, r: float, seg: int = 16) -> CS:
    """Centred w x h rectangle with rounded corners of radius r."""
    r = float(min(r, w / 2 - 1e-4, h / 2 - 1e-4))
    if r <= 1e-4:
        return CS.square((float(w), float(h)), True)
    return CS.square((float(w - 2 * r), float(h - 2 * r)), True).offset(r, _ROUND, 2.0, int(seg))


def rbox(c: Vec, s: Vec, r: float, axis: str = "y", seg: int = 16) -> M:
    """Box with its edges parallel to `axis` rounded with radius r."""
    c, s = _v(c), _v(s)
    if axis == "y":
        m = extrude(rrect(s[0], s[2], r, seg), "xz", -s[1] / 2, s[1] / 2)
    elif axis == "z":
        m = extrude(rrect(s[0], s[1], r, seg), "xy", -s[2] / 2, s[2] / 2)
    else:
        m = extrude(rrect(s[2], s[1], r, seg), "zy", -s[0] / 2, s[0] / 2)
    return m.translate(tuple(c))


def softbox(c: Vec, s: Vec, r: float, seg: int = 12, R: np.ndarray | None = None) -> M:
    """Box with all edges and corners rounded (hull of eight corner spheres)."""
    s = _v(s)
    r = float(min(r, *(s / 2 - 1e-4)))
    h = s / 2 - r
    corners = [sphere((sx * h[0], sy * h[1], sz * h[2]), r, seg) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    return _tf(M.batch_hull(corners), R, c)


def torus(c: Vec, R0: float, r: float, axis: str = "y", seg: int = 32, seg_r: int = 10) -> M:
    t = np.linspace(0, 2 * np.pi, seg_r, endpoint=False)
    prof = np.stack([R0 + r * np.cos(t), r * np.sin(t)], axis=1)
    return revolve(prof, axis, c, seg)


def loft(rings: Sequence[np.ndarray]) -> M:
    """Closed solid through a sequence of (m, 3) rings (same m, consistent order), end-capped."""
    rings = [np.asarray(r, dtype=np.float64) for r in rings]
    n, m = len(rings), len(rings[0])
    V = np.concatenate(rings + [rings[0].mean(0)[None], rings[-1].mean(0)[None]])
    j = np.arange(m)
    jn = (j + 1) % m
    faces = []
    for i in range(n - 1):
        a, b = i * m + j, i * m + jn
        c, d = (i + 1) * m + jn, (i + 1) * m + j
        faces.append(np.stack([a, b, c], 1))
        faces.append(np.stack([a, c, d], 1))
    c0, c1 = n * m, n * m + 1
    faces.append(np.stack([np.full(m, c0), jn, j], 1))
    last = (n - 1) * m
    faces.append(np.stack([np.full(m, c1), last + j, last + jn], 1))
    F = np.concatenate(faces)
    tri = V[F]
    vol = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum()
    if vol < 0:
        F = F[:, ::-1]
    return M(m3d.Mesh64(np.ascontiguousarray(V), np.ascontiguousarray(F.astype(np.uint64))))


def wing(
    chord: float,
    span: float,
    taper: float,
    t_ratio: float,
    sweep_deg: float,
    dihedral_deg: float = 0.0,
    min_t: float = 0.026,
    n: int = 12,
) -> M:
    """Tapered, swept airfoil wing in a local frame: chord along x (leading edge towards +x),
    thickness along y, span along +z from the root section (its quarter chord at the origin).

    Sections are NACA 00xx profiles, thickened where they would be thinner than min_t and with a
    blunt trailing edge, so that the whole surface survives a 256^3 grid."""
    s = 0.5 * (1 - np.cos(np.linspace(0, np.pi, n)))
    poly5 = 0.2969 * np.sqrt(s) - 0.126 * s - 0.3516 * s**2 + 0.2843 * s**3 - 0.1036 * s**4
    rings = []
    for z, c in ((0.0, chord), (span, chord * taper)):
        yt = 5 * t_ratio * c * poly5
        if 2 * yt.max() < min_t:
            yt = yt * (min_t / (2 * yt.max()))
        yt = np.maximum(yt, 0.25 * min_t * np.minimum(s / 0.3, 1.0))  # blunt trailing part
        x = (0.25 - s) * c  # leading edge at +0.25 chord
        upper = np.stack([x, yt], 1)
        lower = np.stack([x[::-1], -yt[::-1]], 1)[1:-1]
        sec = np.concatenate([upper, lower])
        rings.append(np.concatenate([sec, np.full((len(sec), 1), z)], 1))
    m = loft(rings)
    sh = np.array(
        [
            [1, 0, -np.tan(np.radians(sweep_deg))],
            [0, 1, np.tan(np.radians(dihedral_deg))],
            [0, 0, 1],
        ]
    )
    return _tf(m, sh)


# --------------------------------------------------------------------------------------------
# assembling coloured parts


class _Shape:
    """Ordered list of coloured additions and cuts, booleaned into one coloured mesh."""

    def __init__(self) -> None:
        self.ops: list[tuple[str, M, RGB]] = []

    def add(self, m: M, rgb: RGB) -> None:
        self.ops.append(("add", m, _clip(rgb)))

    def cut(self, m: M, rgb: RGB) -> None:
        self.ops.append(("cut", m, _clip(rgb)))

    def add_all(self, parts: Sequence[tuple[M, RGB]], R: np.ndarray | None = None, t=(0, 0, 0)):
        for m, rgb in parts:
            self.add(_tf(m, R, t), rgb)

    def manifold(self) -> tuple[M, dict[int, RGB]]:
        colour: dict[int, RGB] = {}
        current: M | None = None
        pending: list[M] = []
        for kind, m, rgb in self.ops:
            if m.is_empty():
                continue
            o = m.as_original()
            colour[o.original_id()] = rgb
            if kind == "add":
                pending.append(o)
            else:
                base = ([current] if current is not None else []) + pending
                current = M.batch_boolean(base, m3d.OpType.Add) - o
                pending = []
        base = ([current] if current is not None else []) + pending
        man = M.batch_boolean(base, m3d.OpType.Add)
        pieces = man.decompose()
        if len(pieces) > 1:  # drop zero-volume slivers that coplanar contacts can leave
            keep = [p for p in pieces if p.volume() > 1e-7]
            if len(keep) < len(pieces):
                man = M.batch_boolean(keep, m3d.OpType.Add)
        return man, colour

    def build(self) -> trimesh.Trimesh:
        man, colour = self.manifold()
        mg = man.to_mesh64()
        tri = np.asarray(mg.tri_verts, dtype=np.int64).reshape(-1, 3)
        verts = np.asarray(mg.vert_properties, dtype=np.float64)[:, :3]
        if len(tri) == 0:
            raise RuntimeError("shape construction produced an empty mesh")
        used, inverse = np.unique(tri, return_inverse=True)
        faces = inverse.reshape(-1, 3)
        verts = verts[used]
        cols = np.empty((len(faces), 4), dtype=np.uint8)
        cols[:] = (128, 128, 128, 255)
        run_index = np.asarray(mg.run_index, dtype=np.int64) // 3
        for k, oid in enumerate(np.asarray(mg.run_original_id, dtype=np.int64)):
            rgb = colour.get(int(oid), (128, 128, 128))
            cols[run_index[k] : run_index[k + 1], :3] = rgb
        verts = normalize_vertices(verts, faces)
        mesh = trimesh.Trimesh(verts, faces, process=False)
        mesh.visual.face_colors = cols
        return mesh


def _U(rng, a: float, b: float) -> float:
    return float(rng.uniform(a, b))


def _pick(rng, options: Sequence, p: Sequence[float] | None = None):
    if p is not None:
        p = np.asarray(p, dtype=np.float64)
        p = p / p.sum()
    return options[int(rng.choice(len(options), p=p))]


# --------------------------------------------------------------------------------------------
# furniture: chair, table, bench, sofa, cabinet


def _legs4(rng, S: _Shape, pts_top, y_bot, thick, col, round_, taper, splay, seg=14):
    """Four (or more) legs from their top points down to y_bot, splayed outwards in plan."""
    bottoms = []
    for p in pts_top:
        p = _v(p)
        out = np.array([np.sign(p[0]), 0.0, np.sign(p[2])]) * splay
        b = np.array([p[0], y_bot, p[2]]) + out
        if round_:
            S.add(cyl(b, p, thick / 2 * taper, thick / 2, seg), col)
        else:
            S.add(sq_post(b, p, thick * taper, thick), col)
        bottoms.append(b)
    return bottoms


def _chair_back(rng, S: _Shape, kind, Wb, hb, bt, col_frame, col_panel, x0, y0, tilt):
    """Chair back in a local frame (x thickness, y up from the seat top, z across), placed at
    (x0, y0) and tilted back by `tilt` degrees."""
    parts: list[tuple[M, RGB]] = []
    pw = _U(rng, 0.03, 0.055)  # post width
    if kind == "solid":
        r = _U(rng, 0.0, min(0.25, Wb / 2, hb / 2))
        parts.append((rbox((0, hb / 2, 0), (bt, hb, Wb), r, "x"), col_panel))
    elif kind == "frame":
        r = _U(rng, 0.0, min(0.2, Wb / 2, hb / 2))
        outer = rrect(Wb, hb, r)
        fw = _U(rng, 0.05, 0.1)
        hole_h = hb - 2 * fw - _U(rng, 0.0, 0.3) * hb
        inner = rrect(Wb - 2 * fw, max(hole_h, 0.08), max(r - fw, 0.0) + _U(rng, 0, 0.05))
        hole_h = max(hole_h, 0.08)
        inner = inner.translate((0.0, hb - fw - hole_h / 2))
        panel = extrude(outer.translate((0.0, hb / 2)) - inner, "zy", -bt / 2, bt / 2)
        parts.append((panel, col_panel))
    else:
        zpost = Wb / 2 - pw / 2
        y_start = -0.03
        for sz in (-1, 1):
            parts.append((box((0, (hb + y_start) / 2, sz * zpost), (bt, hb - y_start, pw)), col_frame))
        rail_h = _U(rng, 0.05, 0.14)
        top_rail = box((0, hb - rail_h / 2, 0), (bt * 0.9, rail_h, Wb - 0.01))
        if kind in ("slats_v", "spindle"):
            parts.append((top_rail, col_frame))
            low = 0.0
            if rng.random() < 0.5:
                lr = _U(rng, 0.03, 0.06)
                low = _U(rng, 0.05, 0.18)
                parts.append((box((0, low + lr / 2, 0), (bt * 0.9, lr, Wb - 0.01)), col_frame))
                low += lr / 2
            n = int(rng.integers(3, 8)) if kind == "slats_v" else int(rng.integers(4, 10))
            inner = Wb - 2 * pw
            sw = _U(rng, 0.03, min(0.09, inner / n * 0.6)) if kind == "slats_v" else 0.0
            for i in range(n):
                z = -inner / 2 + inner * (i + 0.5) / n
                if kind == "slats_v":
                    s = box((0, (low + hb - rail_h / 2) / 2, z), (bt * 0.5, hb - rail_h / 2 - low, sw))
                else:
                    s = cyl((0, low - 0.01, z), (0, hb - rail_h / 2, z), _U(rng, 0.011, 0.018), seg=10)
                parts.append((s, col_panel if kind == "slats_v" else col_frame))
        else:  # horizontal slats / ladder back
            n = int(rng.integers(2, 6))
            sh = _U(rng, 0.04, 0.1)
            lo = _U(rng, 0.15, 0.45) * hb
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
    S.add_all(parts, _rz(tilt), (x0, y0, 0.0))


def _chair(rng, S: _Shape) -> str:
    W = _U(rng, 0.85, 1.1)
    D = _U(rng, 0.8, 1.05)
    H = _U(rng, 0.8, 1.0)
    t = _U(rng, 0.04, 0.11)
    base = _pick(rng, ["legs", "pedestal", "sled"], [0.65, 0.23, 0.12])
    wood = _wood(rng)
    if base == "legs":
        leg_col = wood if rng.random() < 0.65 else _metal(rng)
    else:
        leg_col = _metal(rng, [0, 1, 2, 3])
    upholstered = rng.random() < (0.85 if base == "pedestal" else 0.45)
    if upholstered:
        seat_col = _fabric(rng)
    else:
        seat_col = wood if (leg_col == wood or rng.random() < 0.5) else _plastic(rng)
    ys = H - t
    if upholstered:
        S.add(softbox((0, H - t / 2, 0), (D, t, W), min(t / 2 - 0.004, 0.05)), seat_col)
    else:
        S.add(rbox((0, H - t / 2, 0), (D, t, W), _U(rng, 0.0, 0.12)), seat_col)

    if base == "legs":
        lt = _U(rng, 0.035, 0.07)
        round_ = rng.random() < 0.5
        taper = _U(rng, 0.55, 0.9) if rng.random() < 0.5 else 1.0
        inset = _U(rng, 0.0, 0.07)
        splay = _U(rng, 0.01, 0.07) if rng.random() < 0.3 else 0.0
        xl, zl = D / 2 - lt / 2 - inset, W / 2 - lt / 2 - inset
        tops = [(sx * xl, ys + 0.005, sz * zl) for sx in (-1, 1) for sz in (-1, 1)]
        bots = _legs4(rng, S, tops, 0.0, lt, leg_col, round_, taper, splay)
        st = _pick(rng, [None, "H", "box", "side"], [0.35, 0.2, 0.3, 0.15])
        if st is not None:
            f = _U(rng, 0.15, 0.4)
            y = f * ys
            mid = [(_v(b) * (1 - f) + _v(p) * f) for b, p in zip(bots, tops, strict=True)]
            sr = _U(rng, 0.011, 0.018)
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
                S.add(cyl(a, b, sr, seg=10), leg_col)
        if leg_col == wood and rng.random() < 0.6:
            ah = _U(rng, 0.04, 0.09)
            at = 0.022
            yA = ys - ah / 2 + 0.002
            S.add(box((xl, yA, 0), (at, ah, 2 * zl)), leg_col)
            S.add(box((-xl, yA, 0), (at, ah, 2 * zl)), leg_col)
            S.add(box((0, yA, zl), (2 * xl, ah, at)), leg_col)
            S.add(box((0, yA, -zl), (2 * xl, ah, at)), leg_col)
    elif base == "pedestal":
        r = _U(rng, 0.025, 0.045)
        hub_y = _U(rng, 0.08, 0.13)
        S.add(cyl((0, hub_y, 0), (0, ys + 0.01, 0), r, seg=18), leg_col)
        S.add(cyl((0, hub_y, 0), (0, hub_y + _U(rng, 0.15, 0.3), 0), r * 1.6, seg=18), leg_col)
        S.add(box((0, ys - 0.02, 0), (0.25, 0.05, 0.22)), DARK)
        if rng.random() < 0.75:
            n = 5
            Ra = _U(rng, 0.32, 0.45)
            aw = _U(rng, 0.035, 0.055)
            wheels = rng.random() < 0.8
            ph = _U(rng, 0, 72)
            S.add(cyl((0, hub_y - 0.03, 0), (0, hub_y + 0.04, 0), r * 1.9, seg=18), leg_col)
            for i in range(n):
                a = np.radians(ph + 360 * i / n)
                d = np.array([np.cos(a), 0, np.sin(a)])
                end = d * Ra + np.array([0, 0.07 if wheels else 0.03, 0])
                S.add(bar((0, hub_y, 0), end, aw, aw * 0.8), leg_col)
                if wheels:
                    S.add(cyl(end, end - (0, 0.035, 0), 0.012, seg=8), DARK)
                    wr = 0.03
                    c = end * (1, 0, 1) + (0, wr, 0) + d * 0.01
                    e = np.array([-np.sin(a), 0.0, np.cos(a)]) * 0.0175
                    S.add(cyl(c - e, c + e, wr, seg=14), RUBBER)
                else:
                    S.add(sphere(end * (1, 0, 1) + (0, 0.02, 0), 0.025, 10), DARK)
        else:
            Rd = _U(rng, 0.25, 0.38)
            prof = [
                (0, 0),
                (Rd, 0),
                (Rd * 0.92, 0.03),
                (r * 1.8, hub_y * 0.6),
                (r * 1.8, hub_y + 0.03),
                (0, hub_y + 0.03),
            ]
            S.add(revolve(prof, "y", seg=40), leg_col)
    else:  # sled / cantilever tubes
        tr = _U(rng, 0.012, 0.02)
        zl = W / 2 - _U(rng, 0.02, 0.08)
        xf, xr = D / 2 - _U(rng, 0.03, 0.12), -D / 2 + _U(rng, 0.03, 0.12)
        for sz in (-1, 1):
            z = sz * zl
            pts = [
                (xf, ys + 0.01, z),
                (xf + _U(rng, 0, 0.08), tr, z),
                (xr - 0.03, tr, z),
                (xr, ys + 0.01, z),
            ]
            S.add(tube(pts, tr, 10), leg_col)
        S.add(cyl((xr, ys - 0.02, -zl), (xr, ys - 0.02, zl), tr, seg=10), leg_col)
        S.add(cyl((xf, ys - 0.02, -zl), (xf, ys - 0.02, zl), tr, seg=10), leg_col)

    kind = _pick(rng, ["solid", "slats_v", "slats_h", "spindle", "frame"], [0.35, 0.17, 0.17, 0.13, 0.18])
    if base == "pedestal" and kind in ("spindle", "slats_v"):
        kind = "solid"
    Wb = W * _U(rng, 0.8, 1.0)
    hb = _U(rng, 0.6, 1.15)
    bt = _U(rng, 0.03, 0.08) if kind in ("solid", "frame") else _U(rng, 0.03, 0.05)
    tilt = _U(rng, 0.0, 16.0)
    gap = _U(rng, 0.05, 0.2) if (kind == "solid" and rng.random() < 0.3) else 0.0
    col_panel = seat_col if (upholstered or kind in ("solid", "frame")) else wood
    col_frame = leg_col if (kind != "solid") else col_panel
    if upholstered and kind in ("slats_v", "slats_h", "spindle"):
        col_frame = leg_col
        col_panel = seat_col
    x0 = -D / 2 + bt / 2 + _U(rng, 0.0, 0.03)
    if gap > 0:
        for sz in (-1, 1):
            S.add(box((x0, H + gap / 2, sz * Wb * 0.3), (bt * 0.7, gap + 0.04, 0.05)), leg_col)
    _chair_back(rng, S, kind, Wb, hb, bt, col_frame, col_panel, x0, H + gap - 0.005, tilt)

    if rng.random() < 0.35:  # arm rests
        ha = _U(rng, 0.18, 0.3)
        aw = _U(rng, 0.045, 0.08)
        ath = _U(rng, 0.025, 0.045)
        xa1 = D / 2 - _U(rng, 0.02, 0.15)
        xa0 = x0 - np.tan(np.radians(tilt)) * ha - 0.01
        za = W / 2 - aw / 2 + _U(rng, 0.0, 0.01)
        zsup = min(za, W / 2 - 0.035)
        arm_col = seat_col if (upholstered and rng.random() < 0.5) else leg_col
        for sz in (-1, 1):
            S.add(rbox(((xa0 + xa1) / 2, H + ha, sz * za), (xa1 - xa0, ath, aw), aw / 2.5), arm_col)
            xs = xa1 - _U(rng, 0.04, 0.15)
            S.add(
                cyl(
                    (xs, H - t / 2, sz * zsup),
                    (xs, H + ha, sz * zsup),
                    _U(rng, 0.013, 0.02),
                    seg=12,
                ),
                leg_col,
            )
            xb = x0 + 0.04
            S.add(cyl((xb, H - t / 2, sz * zsup), (xb, H + ha, sz * zsup), 0.015, seg=10), leg_col)
    return f"{base}/{kind}"


def _turned_profile(rng, r: float, h: float, n_beads: int) -> list[tuple[float, float]]:
    """(radius, height) profile of a turned column with a few beads, for revolve()."""
    ys = np.linspace(0.0, h, 24)
    rr = np.full_like(ys, r)
    for _ in range(n_beads):
        yc = _U(rng, 0.15, 0.85) * h
        w = _U(rng, 0.03, 0.1) * h
        rr += r * _U(rng, 0.3, 0.9) * np.exp(-(((ys - yc) / w) ** 2))
    pts = [(0.0, 0.0)] + [(float(a), float(b)) for a, b in zip(rr, ys, strict=True)] + [(0.0, h)]
    return pts


def _table(rng, S: _Shape) -> str:
    use = _pick(rng, ["dining", "coffee", "desk", "bar"], [0.5, 0.2, 0.2, 0.1])
    shape = _pick(rng, ["rect", "round", "square"], [0.6, 0.25, 0.15])
    base = _pick(rng, ["legs", "pedestal", "trestle", "panel"], [0.55, 0.2, 0.12, 0.13])
    if shape == "rect":
        Lz = _U(rng, 1.3, 2.2)
        Dx = Lz * _U(rng, 0.4, 0.7)
    else:
        Lz = Dx = _U(rng, 0.9, 1.6)
    if shape != "rect" and base in ("trestle", "panel"):
        base = "legs"
    if shape == "rect" and base == "pedestal" and rng.random() < 0.6:
        base = "legs"
    if use == "desk":
        shape = "rect"
        base = _pick(rng, ["legs", "panel"])
        Lz, Dx = _U(rng, 1.4, 2.0), _U(rng, 0.6, 0.85)
    H = {
        "dining": _U(rng, 0.7, 0.8),
        "coffee": _U(rng, 0.32, 0.48),
        "desk": _U(rng, 0.7, 0.78),
        "bar": _U(rng, 0.95, 1.1),
    }[use] * (1.3 if shape != "rect" else 1.0)
    tt = _U(rng, 0.025, 0.07)
    wood = _wood(rng)
    glass = rng.random() < 0.12
    top_col = _jitter(rng, (178, 205, 205), 6) if glass else (wood if rng.random() < 0.7 else _plastic(rng))
    leg_col = wood if (rng.random() < 0.55 and not glass) else _metal(rng)
    yt = H - tt
    if shape == "round":
        S.add(cyl((0, yt, 0), (0, H, 0), Lz / 2, seg=64), top_col)
    else:
        S.add(rbox((0, yt + tt / 2, 0), (Dx, tt, Lz), _U(rng, 0.0, 0.15)), top_col)
    if base == "legs":
        lt = _U(rng, 0.035, 0.08) if leg_col == wood else _U(rng, 0.025, 0.05)
        round_ = rng.random() < 0.5
        taper = _U(rng, 0.5, 0.9) if rng.random() < 0.5 else 1.0
        splay = _U(rng, 0.01, 0.05) if rng.random() < 0.25 else 0.0
        if shape == "round":
            q = Lz / 2 * _U(rng, 0.45, 0.62)
            xl = zl = q
        else:
            inset = _U(rng, 0.02, 0.12)
            xl, zl = Dx / 2 - lt / 2 - inset, Lz / 2 - lt / 2 - inset
        tops = [(sx * xl, yt + 0.005, sz * zl) for sx in (-1, 1) for sz in (-1, 1)]
        _legs4(rng, S, tops, 0.0, lt, leg_col, round_, taper, splay)
        if rng.random() < 0.75:  # apron
            ah = _U(rng, 0.05, 0.12)
            at = _U(rng, 0.02, 0.03)
            yA = yt - ah / 2 + 0.002
            S.add(box((xl, yA, 0), (at, ah, 2 * zl)), leg_col)
            S.add(box((-xl, yA, 0), (at, ah, 2 * zl)), leg_col)
            S.add(box((0, yA, zl), (2 * xl, ah, at)), leg_col)
            S.add(box((0, yA, -zl), (2 * xl, ah, at)), leg_col)
        low = rng.random()
        ylow = _U(rng, 0.1, 0.3) * H
        if low < 0.22 and splay == 0:
            S.add(
                box((0, ylow, 0), (2 * xl + lt * 0.8, _U(rng, 0.02, 0.035), 2 * zl + lt * 0.8)),
                top_col,
            )
        elif low < 0.45 and splay == 0:
            sr = _U(rng, 0.011, 0.02)
            for sz in (-1, 1):
                S.add(cyl((-xl, ylow, sz * zl), (xl, ylow, sz * zl), sr, seg=10), leg_col)
            S.add(cyl((0, ylow, -zl), (0, ylow, zl), sr, seg=10), leg_col)
        variant = "legs"
    elif base == "pedestal":
        r = _U(rng, 0.04, 0.09)
        fh = _U(rng, 0.03, 0.06)
        S.add(
            revolve(_turned_profile(rng, r, yt + 0.01, int(rng.integers(0, 4))), "y", seg=28),
            leg_col,
        )
        if rng.random() < 0.5:
            rf = min(_U(rng, 0.25, 0.42) * (Lz / 1.2), 0.45 * Dx)
            S.add(
                revolve([(0, 0), (rf, 0), (rf, fh * 0.5), (r * 1.5, fh * 2), (0, fh * 2)], "y", seg=48),
                leg_col,
            )
        else:
            n = int(rng.choice([3, 4, 4, 5]))
            Ra = min(_U(rng, 0.3, 0.45) * (Lz / 1.2), 0.45 * Dx)
            for i in range(n):
                a = 2 * np.pi * i / n + np.pi / 4
                d = np.array([np.cos(a), 0.0, np.sin(a)])
                S.add(bar((0, fh * 2, 0), d * Ra + (0, fh / 2, 0), _U(rng, 0.04, 0.07), fh), leg_col)
        variant = "pedestal"
    elif base == "trestle":
        zp = Lz / 2 - _U(rng, 0.12, 0.3)
        pw, pd = _U(rng, 0.04, 0.08), _U(rng, 0.06, 0.16)
        fl = Dx * _U(rng, 0.7, 0.95)
        fh = _U(rng, 0.04, 0.07)
        for sz in (-1, 1):
            z = sz * zp
            S.add(box((0, yt / 2, z), (pd, yt + 0.01, pw)), leg_col)
            S.add(rbox((0, fh / 2, z), (fl, fh, pw * 1.2), fh / 2, "z"), leg_col)
            S.add(box((0, yt - fh / 2, z), (fl * 0.9, fh, pw)), leg_col)
        ys = _U(rng, 0.2, 0.55) * yt
        S.add(box((0, ys, 0), (_U(rng, 0.04, 0.08), _U(rng, 0.05, 0.1), 2 * zp)), leg_col)
        variant = "trestle"
    else:  # panel ends (desk style)
        pt = _U(rng, 0.03, 0.06)
        col = top_col if rng.random() < 0.6 else leg_col
        for sz in (-1, 1):
            S.add(box((0, yt / 2, sz * (Lz / 2 - pt / 2 - 0.01)), (Dx * 0.95, yt + 0.01, pt)), col)
        if rng.random() < 0.7:
            S.add(box((-Dx / 2 + 0.06, yt * 0.6, 0), (0.02, yt * 0.5, Lz - 0.04)), col)
        if rng.random() < 0.5:  # drawer unit on one side
            uw = _U(rng, 0.35, 0.5)
            zc = Lz / 2 - pt - uw / 2
            uh = yt * _U(rng, 0.3, 1.0)
            S.add(box((0, yt - uh / 2, zc), (Dx * 0.9, uh, uw)), col)
            n = int(rng.integers(1, 4))
            for i in range(n):
                y = yt - (i + 1) * uh / n
                S.cut(box((Dx * 0.45, y, zc), (0.02, 0.012, uw - 0.04)), _shade(col, 0.55))
                S.add(
                    cyl(
                        (Dx * 0.45, y + uh / n / 2, zc - 0.06),
                        (Dx * 0.45, y + uh / n / 2, zc + 0.06),
                        0.012,
                        seg=10,
                    ),
                    _metal(rng, [0, 1, 2]),
                )
        variant = "panel"
    return f"{use}/{shape}/{variant}"


def _bench(rng, S: _Shape) -> str:
    L = _U(rng, 1.5, 2.3)
    D = _U(rng, 0.38, 0.6)
    H = _U(rng, 0.42, 0.52)
    t = _U(rng, 0.035, 0.07)
    wood = _wood(rng)
    metal = _metal(rng, [0, 2, 3, 5])
    seat_col = wood if rng.random() < 0.8 else _plastic(rng)
    support = _pick(rng, ["legs", "panels", "frame"], [0.45, 0.3, 0.25])
    sup_col = _shade(wood, _U(rng, 0.7, 0.9)) if (support != "frame" and rng.random() < 0.6) else metal
    ys = H - t
    slatted = rng.random() < 0.5
    if slatted:
        n = int(rng.integers(3, 7))
        gap = _U(rng, 0.015, 0.035)
        sw = (D - gap * (n - 1)) / n
        for i in range(n):
            x = -D / 2 + sw / 2 + i * (sw + gap)
            S.add(rbox((x, H - t / 2, 0), (sw, t, L), 0.01, "x"), seat_col)
    else:
        S.add(rbox((0, H - t / 2, 0), (D, t, L), _U(rng, 0.0, 0.1)), seat_col)
    n_sup = 3 if (L > 1.9 and rng.random() < 0.6) else 2
    zs = np.linspace(-L / 2 + _U(rng, 0.05, 0.25), L / 2 - _U(rng, 0.05, 0.25), n_sup)
    zs[-1] = -zs[0]
    xl = D / 2 - _U(rng, 0.03, 0.07)
    bw = _U(rng, 0.035, 0.06)
    for z in zs:
        if slatted or support != "panels":
            S.add(box((0, ys - 0.02, z), (D * 0.96, 0.05, bw)), sup_col)  # bearer under the seat
        if support == "legs":
            lt = _U(rng, 0.04, 0.07)
            for sx in (-1, 1):
                S.add(sq_post((sx * (xl - lt / 2), 0, z), (sx * (xl - lt / 2), ys, z), lt), sup_col)
        elif support == "panels":
            pt = _U(rng, 0.04, 0.08)
            panel = box((0, ys / 2, z), (D * 0.95, ys + 0.01, pt))
            if rng.random() < 0.7:
                rc = D * _U(rng, 0.25, 0.38)
                panel = panel - cyl_axis((0, 0, z), "z", pt + 0.1, rc, seg=32)
            S.add(panel, sup_col)
        else:
            tr = _U(rng, 0.015, 0.025)
            pts = [(xl, ys, z), (xl + 0.02, tr, z), (-xl - 0.02, tr, z), (-xl, ys, z)]
            S.add(tube(pts, tr, 10), sup_col)
    if support == "legs" and rng.random() < 0.5:
        for sx in (-1, 1):
            S.add(
                box((sx * (xl - 0.03), _U(rng, 0.08, 0.18), 0), (0.025, 0.04, zs[-1] - zs[0])),
                sup_col,
            )
    variant = f"{support}/{'slats' if slatted else 'solid'}"
    if rng.random() < 0.5:  # back
        hb = _U(rng, 0.3, 0.5)
        tilt = _U(rng, 5, 18)
        parts = []
        pw = _U(rng, 0.04, 0.06)
        for z in zs:
            parts.append((box((0, hb / 2 - 0.02, z), (0.045, hb + 0.04, pw)), sup_col))
        if rng.random() < 0.6:
            n = int(rng.integers(2, 5))
            sh = _U(rng, 0.04, 0.09)
            for i in range(n):
                y = hb - sh / 2 - i * (sh + _U(rng, 0.02, 0.04))
                parts.append((box((0.03, y, 0), (0.025, sh, L - 0.04)), seat_col))
        else:
            bh = hb * _U(rng, 0.5, 0.8)
            parts.append((box((0.03, hb - bh / 2, 0), (0.03, bh, L - 0.04)), seat_col))
        S.add_all(parts, _rz(tilt), (-D / 2 + 0.03, ys, 0))
        variant += "/back"
        if rng.random() < 0.5:
            ha = _U(rng, 0.18, 0.28)
            for z in (zs[0], zs[-1]):
                S.add(rbox((0.0, H + ha, z), (D * 0.95, 0.03, 0.06), 0.02, "y"), sup_col)
                S.add(cyl((D * 0.35, H - 0.02, z), (D * 0.35, H + ha, z), 0.018, seg=10), sup_col)
                S.add(cyl((-D * 0.3, H - 0.02, z), (-D * 0.3, H + ha, z), 0.018, seg=10), sup_col)
    return variant


def _sofa(rng, S: _Shape) -> str:
    L = _U(rng, 1.5, 2.4)
    D = _U(rng, 0.8, 1.0)
    fab = _fabric(rng)
    cush = _shade(fab, _U(rng, 0.88, 1.08))
    leg_col = _wood(rng) if rng.random() < 0.6 else _metal(rng, [0, 1, 2, 4])
    legh = _U(rng, 0.03, 0.14) if rng.random() < 0.8 else 0.0
    bh = _U(rng, 0.12, 0.22)
    ch = _U(rng, 0.1, 0.17)
    y0 = legh
    aw = _U(rng, 0.08, 0.26)
    ha = _U(rng, 0.5, 0.72)
    hb = _U(rng, 0.72, 0.98)
    bt = _U(rng, 0.12, 0.24)
    round_arm = rng.random() < 0.4
    rr = _U(rng, 0.01, 0.05)
    S.add(softbox((0, y0 + bh / 2, 0), (D, bh, L), rr), fab)
    if legh > 0:
        lt = _U(rng, 0.03, 0.06)
        for sx in (-1, 1):
            for sz in (-1, 1):
                p = (sx * (D / 2 - 0.06), y0 + 0.01, sz * (L / 2 - 0.06))
                if rng.random() < 0.5:
                    S.add(cyl((p[0], 0, p[2]), p, lt / 2 * 0.7, lt / 2, seg=12), leg_col)
                else:
                    S.add(sq_post((p[0], 0, p[2]), p, lt * 0.8, lt), leg_col)
    else:
        S.add(box((0, 0.015, 0), (D - 0.06, 0.04, L - 0.06)), DARK)
    S.add(softbox((-D / 2 + bt / 2, (y0 + hb) / 2, 0), (bt, hb - y0, L), rr * 2), fab)
    chaise = rng.random() < 0.2
    arms = [-1, 1] if not chaise else [-1]
    for sz in arms:
        z = sz * (L / 2 - aw / 2)
        if round_arm:
            hh = ha - aw / 2
            S.add(softbox((0, (y0 + hh) / 2, z), (D, hh - y0, aw), rr), fab)
            S.add(cyl_axis((0.0, hh, z), "x", D, aw * 0.6, seg=20), fab)
            S.add(cyl_axis((-0.0, hh - aw * 0.05, z), "x", D * 0.999, aw * 0.55, seg=20), fab)
        else:
            S.add(softbox((0, (y0 + ha) / 2, z), (D, ha - y0, aw), min(rr * 2, aw / 3)), fab)
    inner_l = L - 2 * aw + (aw if chaise else 0.0)
    zc0 = -L / 2 + aw
    n = int(rng.integers(1, 4)) if inner_l < 1.8 else int(rng.integers(2, 4))
    cw = inner_l / n
    seat_d = D - bt
    yc = y0 + bh + ch / 2 - 0.01
    for i in range(n):
        z = zc0 + cw * (i + 0.5)
        S.add(
            softbox((D / 2 - seat_d / 2 + 0.01, yc, z), (seat_d, ch, cw), min(ch / 2 - 0.005, 0.05)),
            cush,
        )
    if rng.random() < 0.75:  # back cushions
        bch = hb - (y0 + bh + ch) - _U(rng, 0.0, 0.06)
        bct = _U(rng, 0.1, 0.18)
        tilt = _U(rng, 5, 15)
        for i in range(n):
            z = zc0 + cw * (i + 0.5)
            c = (-D / 2 + bt + bct / 2 - 0.02, y0 + bh + ch + bch / 2 - 0.02, z)
            S.add(softbox(c, (bct, bch, cw), min(bct / 2 - 0.005, 0.05), R=_rz(tilt)), cush)
    variant = "sofa"
    if chaise:
        ext = _U(rng, 0.5, 0.8)
        wc = inner_l / n if n > 1 else _U(rng, 0.6, 0.8)
        zc = L / 2 - wc / 2
        xc = D / 2 + ext / 2 - 0.02
        S.add(softbox((xc, y0 + bh / 2, zc), (ext + 0.04, bh, wc), rr), fab)
        S.add(softbox((xc, yc, zc), (ext, ch, wc), min(ch / 2 - 0.005, 0.05)), cush)
        if legh > 0:
            for sz in (-1, 1):
                p = (D / 2 + ext - 0.06, y0 + 0.01, zc + sz * (wc / 2 - 0.06))
                S.add(cyl((p[0], 0, p[2]), p, 0.018, 0.025, seg=12), leg_col)
        variant = "sectional"
    return f"{variant}/{n}"


def _handle(rng, S: _Shape, kind: str, c: Vec, length: float, axis: str, col: RGB) -> None:
    """Cabinet/drawer handle on a +X-facing front at point c (x at the front surface)."""
    c = _v(c)
    if kind == "knob":
        S.add(cyl(c - (0.005, 0, 0), c + (0.03, 0, 0), 0.01, seg=10), col)
        S.add(sphere(c + (0.035, 0, 0), 0.022, 12), col)
        return
    e = np.array([0.0, 1.0, 0.0]) if axis == "y" else np.array([0.0, 0.0, 1.0])
    off = 0.035
    a, b = c - e * length / 2, c + e * length / 2
    if kind == "bar":
        r = 0.011
        S.add(cyl(a + (off, 0, 0), b + (off, 0, 0), r, seg=10), col)
        for p in (a + e * 0.02, b - e * 0.02):
            S.add(cyl(p - (0.005, 0, 0), p + (off, 0, 0), 0.009, seg=8), col)
    else:  # flat pull
        S.add(
            box(
                c + (0.015, 0, 0),
                (0.03, 0.02 if axis == "z" else length, length if axis == "z" else 0.02),
            ),
            col,
        )


def _cabinet(rng, S: _Shape) -> str:
    W = _U(rng, 0.6, 1.6)
    D = _U(rng, 0.35, 0.65)
    H = _U(rng, 0.5, 2.0)
    style = _pick(rng, ["doors", "drawers", "mixed", "shelves", "glass"], [0.3, 0.22, 0.22, 0.14, 0.12])
    base = _pick(rng, ["legs", "plinth", "none"], [0.35, 0.4, 0.25])
    body_col = _wood(rng) if rng.random() < 0.65 else _plastic(rng)
    groove = _shade(body_col, 0.5)
    hcol = _metal(rng, [0, 1, 2, 4])
    hkind = _pick(rng, ["knob", "bar", "pull"])
    yb = {"legs": _U(rng, 0.06, 0.18), "plinth": _U(rng, 0.05, 0.1), "none": 0.0}[base]
    top_over = _U(rng, 0.01, 0.03) if rng.random() < 0.5 else 0.0
    tt = _U(rng, 0.02, 0.04) if top_over else 0.0
    Hc = H - yb - tt
    xf = D / 2
    S.add(box((0, yb + Hc / 2, 0), (D, Hc, W)), body_col)
    if tt:
        S.add(
            box((top_over / 2, H - tt / 2 - 0.003, 0), (D + top_over, tt + 0.006, W + 2 * top_over)),
            body_col,
        )
    if base == "legs":
        lt = _U(rng, 0.03, 0.06)
        lc = hcol if rng.random() < 0.5 else _shade(body_col, 0.8)
        for sx in (-1, 1):
            for sz in (-1, 1):
                p = (sx * (D / 2 - lt), yb + 0.01, sz * (W / 2 - lt))
                S.add(sq_post((p[0] + sx * 0.01, 0, p[2] + sz * 0.01), p, lt * 0.6, lt), lc)
    elif base == "plinth":
        S.add(box((-0.02, yb / 2 + 0.005, 0), (D - 0.06, yb + 0.01, W - 0.04)), _shade(body_col, 0.4))
    g = _U(rng, 0.012, 0.02)  # groove width
    m = _U(rng, 0.015, 0.04)  # margin to the carcass edge
    y_lo, y_hi = yb + m, yb + Hc - m
    z_lo, z_hi = -W / 2 + m, W / 2 - m

    def groove_rect(y0, y1, z0, z1):
        outer = CS.square((z1 - z0 + g, y1 - y0 + g), True).translate(((z0 + z1) / 2, (y0 + y1) / 2))
        inner = CS.square((z1 - z0 - g, y1 - y0 - g), True).translate(((z0 + z1) / 2, (y0 + y1) / 2))
        S.cut(extrude(outer - inner, "zy", xf - 0.012, xf + 0.01), groove)

    fronts: list[tuple[float, float, float, float, str]] = []  # y0, y1, z0, z1, 'door'|'drawer'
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
        split = y_lo + (y_hi - y_lo) * _U(rng, 0.35, 0.75)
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
    if style == "shelves":
        wt = _U(rng, 0.02, 0.04)
        S.cut(
            box_span((-D / 2 + wt, yb + wt, -W / 2 + wt), (xf + 0.05, yb + Hc - wt, W / 2 - wt)),
            _shade(body_col, 0.85),
        )
        ns = max(1, int(Hc / _U(rng, 0.3, 0.45)) - 1)
        for i in range(ns):
            y = yb + wt + (Hc - 2 * wt) * (i + 1) / (ns + 1)
            S.add(box((0.0, y, 0), (D - 0.01, _U(rng, 0.018, 0.03), W - 2 * wt + 0.01)), body_col)
        if W > 1.0 and rng.random() < 0.5:
            S.add(box((0.0, yb + Hc / 2, 0), (D - 0.01, Hc - 0.01, wt)), body_col)
        return f"shelves/{base}"
    for y0, y1, z0, z1, kind in fronts:
        groove_rect(y0, y1, z0, z1)
        if style == "glass" and kind == "door":
            fw = _U(rng, 0.05, 0.09)
            S.cut(
                box_span((xf - 0.012, y0 + fw, z0 + fw), (xf + 0.01, y1 - fw, z1 - fw)),
                (165, 190, 200),
            )
        if kind == "drawer":
            _handle(
                rng,
                S,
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
        _handle(rng, S, hkind, (xf, yh, zh), min(0.25, (y1 - y0) * 0.3), "y", hcol)
    return f"{style}/{base}"


# --------------------------------------------------------------------------------------------
# vehicles: airplane, car, watercraft


def _fuselage(x0, x1, R, nose_len, nose_pow, tail_len, tail_r, tail_up, ysq=1.0, n=30, m=24):
    """Loft of a fuselage along x (tail at x0, nose at x1) with an upswept tail cone."""
    u = np.linspace(0.0, 1.0, n)
    xs = x0 + (x1 - x0) * (1 - np.cos(np.pi * u)) / 2
    th = np.linspace(0, 2 * np.pi, m, endpoint=False)
    rings = []
    for x in xs:
        r, yc = R, 0.0
        if x > x1 - nose_len:
            s = min((x - (x1 - nose_len)) / nose_len, 1.0)
            r = R * max((1 - s**nose_pow), 0.0) ** (1 / nose_pow)
            r = max(r, 0.05 * R)
        elif x < x0 + tail_len:
            s = (x0 + tail_len - x) / tail_len
            r = R - (R - tail_r) * s**1.3
            yc = tail_up * (R - r)
        rings.append(np.stack([np.full(m, x), yc + r * ysq * np.sin(th), r * np.cos(th)], 1))
    return loft(rings)


def _tail_y(x, x0, R, tail_len, tail_r, tail_up):
    if x >= x0 + tail_len:
        return 0.0, R
    s = (x0 + tail_len - x) / tail_len
    r = R - (R - tail_r) * s**1.3
    return tail_up * (R - r), r


def _nacelle(c, Ln, Rn, col, fan_col, seg=24) -> list[tuple[M, RGB, str]]:
    prof = [
        (0, -Ln / 2),
        (Rn * 0.55, -Ln / 2),
        (Rn * 0.95, -Ln * 0.2),
        (Rn, Ln * 0.3),
        (Rn * 0.92, Ln / 2),
        (0, Ln / 2),
    ]
    body = revolve(prof, "x", c, seg)
    cut = cyl_axis(_v(c) + (Ln / 2, 0, 0), "x", 0.05, Rn * 0.75, seg=seg)
    spinner = cyl(_v(c) + (Ln / 2 - 0.03, 0, 0), _v(c) + (Ln / 2 - 0.005, 0, 0), Rn * 0.3, 0.004, 12)
    return [(body, col, "add"), (cut, fan_col, "cut"), (spinner, _shade(col, 0.8), "add")]


def _propeller(S: _Shape, rng, c: Vec, nb: int, Lb: float, col: RGB, hub_col: RGB, hub_r: float):
    """Spinner plus nb pitched blades in the y-z plane, facing +x, at c."""
    c = _v(c)
    S.add(cyl(c - (0.02, 0, 0), c + (0.07, 0, 0), hub_r, 0.005, 16), hub_col)
    ph = _U(rng, 0, 180)
    pitch = _U(rng, 15, 30)
    bw = _U(rng, 0.035, 0.05)
    for i in range(nb):
        blade = box((0, hub_r * 0.5 + Lb / 2, 0), (0.02, Lb, bw), _ry(pitch))
        S.add(_tf(blade, _rx(ph + 360.0 * i / nb), c + (0.015, 0, 0)), col)


def _airplane(rng, S: _Shape) -> str:
    kind = _pick(rng, ["airliner", "fighter", "prop", "bizjet"], [0.38, 0.22, 0.24, 0.16])
    if kind == "fighter":
        body = _jitter(rng, _pick(rng, [(120, 128, 136), (90, 100, 80), (60, 64, 70), (170, 175, 180)]), 8)
        wing_col, tail_col = body, body
    else:
        body = _jitter(rng, _pick(rng, [(240, 240, 242), (225, 228, 232), (200, 204, 210), (250, 250, 250)]), 4)
        wing_col = _jitter(rng, (190, 194, 200), 6) if rng.random() < 0.6 else body
        tail_col = _paint(rng) if rng.random() < 0.6 else body
    metal = _metal(rng, [0, 3])
    x0, x1 = -1.0, 1.0
    if kind == "airliner":
        R = _U(rng, 0.07, 0.1)
        nose_len, nose_pow, tail_len, tail_r, tail_up = (
            _U(rng, 0.14, 0.2),
            2.0,
            _U(rng, 0.4, 0.5),
            0.15 * R,
            0.8,
        )
        cr, span, taper, tr, sweep, dih = (
            _U(rng, 0.35, 0.5),
            _U(rng, 0.75, 1.0),
            _U(rng, 0.25, 0.4),
            0.12,
            _U(rng, 25, 35),
            _U(rng, 3, 7),
        )
        xw, yw = _U(rng, -0.05, 0.15), -0.55 * R
    elif kind == "fighter":
        R = _U(rng, 0.08, 0.11)
        nose_len, nose_pow, tail_len, tail_r, tail_up = _U(rng, 0.35, 0.5), 1.3, 0.15, 0.6 * R, 0.0
        cr, span, taper, tr, sweep, dih = (
            _U(rng, 0.6, 0.95),
            _U(rng, 0.55, 0.78),
            _U(rng, 0.06, 0.25),
            0.05,
            _U(rng, 35, 58),
            _U(rng, -4, 0),
        )
        xw, yw = _U(rng, -0.35, -0.12), 0.0
    elif kind == "prop":
        R = _U(rng, 0.06, 0.085)
        nose_len, nose_pow, tail_len, tail_r, tail_up = 0.15, 2.0, _U(rng, 0.4, 0.5), 0.12 * R, 0.7
        cr, span, taper, tr, sweep, dih = (
            _U(rng, 0.2, 0.3),
            _U(rng, 0.8, 1.05),
            _U(rng, 0.5, 1.0),
            0.14,
            _U(rng, -2, 5),
            _U(rng, 1, 6),
        )
        xw = _U(rng, 0.15, 0.35)
        yw = 0.75 * R if rng.random() < 0.5 else -0.6 * R
    else:
        R = _U(rng, 0.06, 0.08)
        nose_len, nose_pow, tail_len, tail_r, tail_up = (
            0.22,
            1.6,
            _U(rng, 0.38, 0.45),
            0.15 * R,
            0.6,
        )
        cr, span, taper, tr, sweep, dih = (
            _U(rng, 0.3, 0.4),
            _U(rng, 0.6, 0.8),
            _U(rng, 0.35, 0.5),
            0.11,
            _U(rng, 25, 35),
            _U(rng, 2, 5),
        )
        xw, yw = _U(rng, -0.15, 0.02), -0.55 * R
    S.add(_fuselage(x0, x1, R, nose_len, nose_pow, tail_len, tail_r, tail_up), body)
    # cockpit windows
    if kind == "fighter":
        xc = x1 - nose_len * _U(rng, 0.75, 0.95)
        S.add(ellipsoid((xc, R * 0.75, 0), (_U(rng, 0.14, 0.2), R * 0.55, R * 0.6), 16), GLASS)
    else:
        xc = x1 - nose_len * 0.55
        S.add(
            ellipsoid((xc, R * 0.45, 0), (nose_len * 0.22, R * 0.35, R * 0.75), 16)
            ^ box((xc, R * 0.6, 0), (nose_len, R * 0.5, 2 * R)),
            GLASS,
        )
        if kind == "airliner" and rng.random() < 0.7:
            band = cyl_axis(
                ((x0 + tail_len + xc) / 2 - 0.02, 0, 0),
                "x",
                xc - x0 - tail_len - 0.1,
                R * 1.01,
                seg=24,
            )
            S.add(band ^ box((0, R * 0.3, 0), (3, R * 0.14, 3)), GLASS)
    # wings
    w = wing(cr, span, taper, tr, sweep, dih).translate((xw, yw, 0))
    S.add(w, wing_col)
    S.add(w.mirror((0, 0, 1)), wing_col)

    def le_at(z):  # leading edge x and centre y of the main wing at span z
        c = cr * (1 - (1 - taper) * z / span)
        return xw + 0.25 * c - np.tan(np.radians(sweep)) * z, yw + np.tan(np.radians(dih)) * z, c

    # tail
    fin_h = _U(rng, 0.25, 0.4) if kind != "fighter" else _U(rng, 0.18, 0.28)
    fin_c = _U(rng, 0.25, 0.35) if kind != "fighter" else _U(rng, 0.2, 0.3)
    fin_sweep = _U(rng, 35, 50)
    xf = x0 + fin_c * 0.25 + _U(rng, 0.02, 0.08)
    ty, trr = _tail_y(xf, x0, R, tail_len, tail_r, tail_up)
    t_tail = kind == "bizjet" or (kind == "prop" and rng.random() < 0.3)
    fin_taper = _U(rng, 0.35, 0.6) if not t_tail else 0.75
    twin = kind == "fighter" and rng.random() < 0.5
    if twin:
        for sz in (-1, 1):
            f = wing(fin_c, fin_h, fin_taper, 0.06, fin_sweep, 0)
            S.add(_tf(f, _rx(sz * 15) @ _rx(-90), (xf + 0.05, R * 0.5, sz * R * 0.8)), tail_col)
    else:
        f = wing(fin_c, fin_h + trr, fin_taper, 0.1, fin_sweep, 0)
        S.add(_tf(f, _rx(-90), (xf, ty, 0)), tail_col)
    h_span = _U(rng, 0.25, 0.38) if kind != "fighter" else _U(rng, 0.22, 0.35)
    h_c = _U(rng, 0.14, 0.22) if kind != "fighter" else _U(rng, 0.2, 0.3)
    if t_tail:
        xh = xf - np.tan(np.radians(fin_sweep)) * (fin_h + trr) * 0.95
        yh = ty + fin_h + trr * 0.95
    else:
        xh = x0 + h_c * 0.25 + _U(rng, 0.03, 0.08)
        yh, _ = _tail_y(xh, x0, R, tail_len, tail_r, tail_up)
    h = wing(
        h_c,
        h_span,
        _U(rng, 0.35, 0.6),
        0.1,
        _U(rng, 25, 40) if kind != "prop" else 8,
        0 if t_tail else _U(rng, 0, 6),
    )
    h = h.translate((xh, yh, 0))
    S.add(h, tail_col if t_tail else wing_col)
    S.add(h.mirror((0, 0, 1)), tail_col if t_tail else wing_col)
    # engines
    variant = kind
    if kind == "airliner":
        ne = 2 if rng.random() < 0.7 else 4
        fr = [_U(rng, 0.3, 0.4)] if ne == 2 else [_U(rng, 0.28, 0.35), _U(rng, 0.58, 0.68)]
        Ln, Rn = _U(rng, 0.22, 0.32), R * _U(rng, 0.5, 0.75)
        for f in fr:
            for sz in (-1, 1):
                z = f * span
                xl, yl, c = le_at(z)
                cn = (xl + Ln * _U(rng, 0.05, 0.3), yl - Rn - 0.035, sz * z)
                for m, col, op in _nacelle(cn, Ln, Rn, metal if rng.random() < 0.3 else body, DARK):
                    (S.add if op == "add" else S.cut)(m, col)
                S.add(
                    bar(
                        (cn[0] - Ln * 0.3, cn[1] + Rn * 0.6, cn[2]),
                        (xl - 0.35 * c, yl, cn[2]),
                        0.02,
                        0.04,
                    ),
                    body,
                )
        variant += f"/{ne}eng"
    elif kind == "bizjet":
        Ln, Rn = _U(rng, 0.2, 0.26), R * _U(rng, 0.5, 0.65)
        xe = x0 + tail_len + _U(rng, -0.05, 0.08)
        ye, re = _tail_y(xe, x0, R, tail_len, tail_r, tail_up)
        for sz in (-1, 1):
            cn = (xe, ye + re * 0.3, sz * (re + Rn + 0.04))
            for m, col, op in _nacelle(cn, Ln, Rn, body, DARK):
                (S.add if op == "add" else S.cut)(m, col)
            S.add(
                bar((xe - 0.03, ye + re * 0.3, 0), (xe - 0.03, ye + re * 0.3, cn[2]), 0.025, 0.03),
                body,
            )
    elif kind == "prop":
        nb = int(rng.integers(2, 5))
        pcol = _pick(rng, [DARK, (40, 40, 44), (180, 180, 185)])
        if rng.random() < 0.5:
            S.add(cyl((x1 - 0.03, 0, 0), (x1 + 0.06, 0, 0), R * 0.45, 0.006, 16), _shade(body, 0.8))
            _propeller(S, rng, (x1 + 0.0, 0, 0), nb, _U(rng, 0.18, 0.26), pcol, _shade(body, 0.8), R * 0.3)
            variant += "/nose"
        else:
            Ln, Rn = _U(rng, 0.2, 0.28), R * _U(rng, 0.45, 0.6)
            z = _U(rng, 0.25, 0.35) * span
            for sz in (-1, 1):
                xl, yl, c = le_at(z)
                cn = np.array([xl - c * 0.3 + Ln / 2, yl, sz * z])
                S.add(
                    revolve(
                        [
                            (0, -Ln / 2),
                            (Rn * 0.6, -Ln / 2),
                            (Rn, 0),
                            (Rn * 0.9, Ln / 2),
                            (0, Ln / 2),
                        ],
                        "x",
                        cn,
                        20,
                    ),
                    body,
                )
                _propeller(
                    S,
                    rng,
                    cn + (Ln / 2, 0, 0),
                    nb,
                    _U(rng, 0.14, 0.2),
                    pcol,
                    _shade(body, 0.8),
                    Rn * 0.5,
                )
            variant += "/twin"
        if rng.random() < 0.5:  # fixed landing gear
            for sz in (-1, 1):
                base = np.array([xw - 0.05, -R * 0.7, sz * R * 0.6])
                foot = np.array([xw - 0.05, -R - 0.14, sz * (R + 0.1)])
                S.add(cyl(base, foot, 0.012, seg=8), DARK)
                S.add(cyl_axis(foot, "z", 0.03, 0.04, seg=16), RUBBER)
            S.add(cyl((x1 - 0.2, -R * 0.7, 0), (x1 - 0.2, -R - 0.12, 0), 0.012, seg=8), DARK)
            S.add(cyl_axis((x1 - 0.2, -R - 0.12, 0), "z", 0.025, 0.035, seg=16), RUBBER)
    else:  # fighter
        S.cut(cyl_axis((x0, 0, 0), "x", 0.06, tail_r * 0.8, seg=20), DARK)
        if rng.random() < 0.6:
            for sz in (-1, 1):
                S.add(
                    box((xw + 0.15, -R * 0.1, sz * R * 0.95), (0.45, R * 1.2, R * 0.7)),
                    _shade(body, 0.9),
                )
        if rng.random() < 0.4:
            for sz in (-1, 1):
                xl, yl, c = le_at(span * 0.98)
                S.add(
                    cyl(
                        (xl - c - 0.1, yl, sz * span * 0.98),
                        (xl + 0.15, yl, sz * span * 0.98),
                        0.015,
                        seg=10,
                    ),
                    (220, 220, 220),
                )
    return variant


def _superellipse_ring(x, zc, yc, a, b, n_exp, m=28):
    th = np.linspace(0, 2 * np.pi, m, endpoint=False)
    c, s = np.cos(th), np.sin(th)
    z = zc + a * np.sign(c) * np.abs(c) ** (2 / n_exp)
    y = yc + b * np.sign(s) * np.abs(s) ** (2 / n_exp)
    return np.stack([np.full(m, x), y, z], 1)


def _wheel(S: _Shape, c: Vec, r: float, wt: float, side: int, rim_col: RGB, rng) -> None:
    c = _v(c)
    r_rim = r * _U(rng, 0.55, 0.7)
    prof = rrect(r - r_rim, wt, min(0.03, wt / 3), 10).translate(((r + r_rim) / 2, 0.0))
    S.add(revolve(prof, "z", c, 32), RUBBER)
    S.add(cyl_axis(c, "z", wt - 0.03, r_rim + 0.006, seg=28), rim_col)
    face = c + (0, 0, side * (wt / 2 - 0.015))
    S.add(cyl_axis(face, "z", 0.02, r_rim * 0.28, seg=16), _shade(rim_col, 0.8))
    ns = int(rng.integers(0, 7))
    if ns >= 3:
        ph = _U(rng, 0, 360)
        for i in range(ns):
            a = np.radians(ph + 360 * i / ns)
            d = np.array([np.cos(a), np.sin(a), 0.0])
            S.add(
                cyl(face + d * r_rim * 0.2, face + d * r_rim * 0.97, 0.014, seg=8),
                _shade(rim_col, 0.9),
            )


def _car(rng, S: _Shape) -> str:
    kind = _pick(
        rng,
        ["sedan", "hatch", "suv", "pickup", "sports", "van"],
        [0.28, 0.14, 0.2, 0.12, 0.14, 0.12],
    )
    paint = _paint(rng)
    rim_col = _metal(rng, [0, 1, 2, 3])
    W = _U(rng, 0.74, 0.86)
    n_exp = _U(rng, 3.5, 6.0)
    if kind == "sedan":
        g, yh, roof = _U(rng, 0.08, 0.11), _U(rng, 0.36, 0.42), _U(rng, 0.6, 0.67)
        yt = yh + _U(rng, 0.05, 0.1)
        x_ws, x_rw = _U(rng, 0.22, 0.38), _U(rng, -0.58, -0.42)
        x_rf, x_rr = x_ws - _U(rng, 0.3, 0.42), x_rw + _U(rng, 0.22, 0.32)
        rw = _U(rng, 0.14, 0.17)
    elif kind == "hatch":
        g, yh, roof = _U(rng, 0.08, 0.11), _U(rng, 0.38, 0.44), _U(rng, 0.66, 0.75)
        yt = yh + _U(rng, 0.04, 0.08)
        x_ws, x_rw = _U(rng, 0.3, 0.45), _U(rng, -0.97, -0.9)
        x_rf, x_rr = x_ws - _U(rng, 0.35, 0.45), _U(rng, -0.85, -0.75)
        rw = _U(rng, 0.15, 0.17)
        W = _U(rng, 0.82, 0.9)
    elif kind == "suv":
        g, yh, roof = _U(rng, 0.1, 0.15), _U(rng, 0.45, 0.52), _U(rng, 0.74, 0.84)
        yt = yh + _U(rng, 0.04, 0.08)
        x_ws, x_rw = _U(rng, 0.35, 0.48), _U(rng, -0.97, -0.93)
        x_rf, x_rr = x_ws - _U(rng, 0.3, 0.4), _U(rng, -0.92, -0.86)
        rw = _U(rng, 0.17, 0.19)
    elif kind == "pickup":
        g, yh, roof = _U(rng, 0.12, 0.16), _U(rng, 0.45, 0.52), _U(rng, 0.72, 0.8)
        yt = yh + _U(rng, 0.06, 0.1)
        x_ws, x_rw = _U(rng, 0.32, 0.42), _U(rng, -0.22, -0.05)
        x_rf, x_rr = x_ws - _U(rng, 0.28, 0.35), x_rw + 0.03
        rw = _U(rng, 0.17, 0.19)
    elif kind == "sports":
        g, yh, roof = _U(rng, 0.05, 0.07), _U(rng, 0.3, 0.34), _U(rng, 0.5, 0.56)
        yt = yh + _U(rng, 0.06, 0.1)
        x_ws, x_rw = _U(rng, 0.1, 0.25), _U(rng, -0.75, -0.55)
        x_rf, x_rr = x_ws - _U(rng, 0.35, 0.45), x_rw + _U(rng, 0.3, 0.4)
        rw = _U(rng, 0.14, 0.16)
        W = _U(rng, 0.82, 0.9)
    else:  # van
        g, yh, roof = _U(rng, 0.09, 0.12), _U(rng, 0.4, 0.46), _U(rng, 0.8, 0.9)
        yt = yh + 0.06
        x_ws, x_rw = _U(rng, 0.62, 0.72), _U(rng, -0.97, -0.94)
        x_rf, x_rr = x_ws - _U(rng, 0.25, 0.32), _U(rng, -0.94, -0.9)
        rw = _U(rng, 0.14, 0.16)
    if kind == "pickup":
        ctrl = [
            (-1.0, yt - 0.04),
            (-0.96, yt),
            (x_rw, yt),
            (x_ws, yh + 0.04),
            (0.86, yh),
            (1.0, yh - 0.08),
        ]
    elif kind in ("suv", "van", "hatch"):
        ctrl = [(-1.0, yt - 0.05), (-0.94, yt), (x_ws, yh + 0.04), (0.86, yh), (1.0, yh - 0.08)]
    else:
        ctrl = [
            (-1.0, yt - 0.06),
            (-0.92, yt),
            (x_rw, yt + 0.01),
            (x_ws, yh + 0.04),
            (0.85, yh),
            (1.0, yh - 0.08),
        ]
    cx, cy = np.array([c[0] for c in ctrl]), np.array([c[1] for c in ctrl])

    def top(x):
        return float(np.interp(x, cx, cy))

    def bot(x):
        return g + 0.09 * max(0.0, (abs(x) - 0.78) / 0.22) ** 1.6

    def width(x):
        return W * (1 - 0.14 * max(0.0, (abs(x) - 0.55) / 0.45) ** 2)

    u = np.linspace(0, 1, 26)
    xs = -1 + 2 * (1 - np.cos(np.pi * u)) / 2
    rings = [_superellipse_ring(x, 0.0, (top(x) + bot(x)) / 2, width(x) / 2, (top(x) - bot(x)) / 2, n_exp) for x in xs]
    S.add(loft(rings), paint)
    # greenhouse
    pts = []
    for x, y, hw in (
        (x_ws, top(x_ws) - 0.04, width(x_ws) / 2 - 0.03),
        (x_rw, top(x_rw) - 0.04, width(x_rw) / 2 - 0.03),
    ):
        pts += [(x, y, hw), (x, y, -hw)]
    k = _U(rng, 0.75, 0.88)
    for x in np.linspace(x_rf, x_rr, 4):
        arch = 0.015 * np.sin(np.pi * (x - x_rf) / (x_rr - x_rf + 1e-9))
        hw = width(x) / 2 * k - 0.02
        pts += [(x, roof + arch, hw), (x, roof + arch, -hw)]
    cab = hull_pts(pts)
    S.add(cab, paint)
    yb_lo = top((x_rf + x_rr) / 2) + 0.02
    cen = np.mean(np.asarray(pts), axis=0)
    cab_s = _tf(cab.translate(tuple(-cen)).scale(1.012), None, cen)
    band = box_span((-1.2, yb_lo, -1), (1.2, roof - 0.025, 1))
    glass = cab_s ^ band
    if kind != "pickup":
        xp = (x_rf + x_rr) / 2 + _U(rng, -0.05, 0.05)
        glass = glass - box((xp, roof, 0), (_U(rng, 0.04, 0.07), 1.0, 2.0))
    S.add(glass, GLASS)
    # wheels, arches, axles
    wt = _U(rng, 0.1, 0.15)
    xa = (1 - _U(rng, 0.3, 0.4), -(1 - _U(rng, 0.3, 0.4)))
    for x in xa:
        for sz in (-1, 1):
            z0, z1 = W / 2 - wt - 0.02, W / 2 + 0.1
            S.cut(cyl((x, rw, sz * z0), (x, rw, sz * z1), rw + 0.03, seg=32), DARK)
    if kind == "pickup":
        S.cut(
            box_span(
                (-0.96, yt - _U(rng, 0.16, 0.24), -W / 2 + 0.045),
                (x_rw - 0.035, 2.0, W / 2 - 0.045),
            ),
            DARK,
        )
    for x in xa:
        S.add(cyl((x, rw, -W / 2 + 0.03), (x, rw, W / 2 - 0.03), rw * 0.3, seg=12), DARK)
        for sz in (-1, 1):
            _wheel(S, (x, rw, sz * (W / 2 - wt / 2 + 0.01)), rw, wt, sz, rim_col, rng)
    # lights, grille, bumpers, mirrors
    hl = _jitter(rng, (240, 238, 215), 8)
    for sz in (-1, 1):
        for xe, col, f in ((1.0, hl, 0.72), (-1.0, (200, 25, 25), 0.75)):
            y = bot(xe) + f * (top(xe) - bot(xe))
            zc = sz * (width(xe) / 2 - _U(rng, 0.1, 0.14))
            S.add(
                softbox(
                    (xe - np.sign(xe) * 0.012, y, zc),
                    (0.05, _U(rng, 0.035, 0.06), _U(rng, 0.1, 0.16)),
                    0.012,
                    8,
                ),
                col,
            )
    yg = bot(1.0) + 0.45 * (top(1.0) - bot(1.0))
    S.add(
        rbox((0.99, yg, 0), (0.04, _U(rng, 0.04, 0.08), width(1.0) * _U(rng, 0.3, 0.5)), 0.01, "x"),
        DARK,
    )
    if rng.random() < 0.6:
        bc = DARK if rng.random() < 0.5 else _shade(paint, 0.8)
        for xe in (1.0, -1.0):
            S.add(
                rbox(
                    (xe - np.sign(xe) * 0.01, bot(xe) + 0.035, 0),
                    (0.05, 0.05, width(xe) * 0.92),
                    0.02,
                    "y",
                ),
                bc,
            )
    for sz in (-1, 1):
        xm = x_ws - 0.03
        ym = top(xm) + 0.02
        zm = width(xm) / 2
        S.add(softbox((xm, ym, sz * (zm + 0.01)), (0.05, 0.045, 0.06), 0.01, 8), paint)
        S.add(bar((xm, ym - 0.04, sz * zm * 0.6), (xm, ym, sz * (zm + 0.005)), 0.025, 0.025), DARK)
    variant = kind
    if kind == "sports" and rng.random() < 0.5:
        ys = top(-0.9) + _U(rng, 0.06, 0.12)
        S.add(rbox((-0.9, ys, 0), (0.14, 0.02, W * 0.85), 0.008, "z"), paint)
        for sz in (-1, 1):
            S.add(
                box(
                    (-0.9, (ys + top(-0.9)) / 2 - 0.01, sz * W * 0.3),
                    (0.05, ys - top(-0.9) + 0.04, 0.02),
                ),
                DARK,
            )
        variant += "/spoiler"
    if kind in ("suv", "van") and rng.random() < 0.4:
        for sz in (-1, 1):
            z = sz * (width(0) / 2 * k - 0.06)
            S.add(
                cyl((x_rr + 0.08, roof + 0.05, z), (x_rf - 0.05, roof + 0.05, z), 0.013, seg=8),
                DARK,
            )
            for x in (x_rr + 0.1, (x_rr + x_rf) / 2, x_rf - 0.07):
                S.add(box((x, roof + 0.03, z), (0.03, 0.05, 0.03)), DARK)
        variant += "/rack"
    return variant


def _hull_rings(xs, beam, depth, deck, full, vee, m=22, extend=0.0):
    """Hull sections: U-shaped rings closed by the deck line (optionally extended upwards)."""
    t = np.linspace(0.0, 1.0, m)
    rings = []
    for x in xs:
        b, d, dk = beam(x), depth(x), deck(x)
        z = b / 2 * np.cos(np.pi * t)
        prof = (1 - vee) * np.sin(np.pi * t) ** full + vee * (1 - np.abs(np.cos(np.pi * t)))
        y = dk - d * prof
        if extend > 0:
            z = np.concatenate([[z[0]], z, [z[-1]]])
            y = np.concatenate([[dk + extend], y, [dk + extend]])
        rings.append(np.stack([np.full(len(z), x), y, z], 1))
    return rings


def _watercraft(rng, S: _Shape) -> str:
    kind = _pick(
        rng,
        ["sailboat", "motorboat", "ship", "rowboat", "submarine"],
        [0.26, 0.24, 0.24, 0.14, 0.12],
    )
    if kind == "submarine":
        R = _U(rng, 0.1, 0.15)
        col = _jitter(rng, _pick(rng, [(40, 42, 46), (70, 74, 80), (30, 34, 40)]), 5)
        nose = _U(rng, 0.15, 0.3)
        prof = [(0.0, -1.0)]
        for yv in np.linspace(-1.0, 1.0, 30):
            if yv > 1 - nose:
                sv = (yv - (1 - nose)) / nose
                r = R * np.sqrt(max(1 - sv**2, 0.0))
            elif yv < -0.45:
                sv = (-0.45 - yv) / 0.55
                r = R * (1 - sv**1.6) + 0.02 * sv
            else:
                r = R
            prof.append((max(r, 0.012), float(yv)))
        prof.append((0.0, 1.0))
        S.add(revolve(prof, "x", (0, 0, 0), 32), col)
        xs_ = _U(rng, 0.05, 0.35)
        sl, sh = _U(rng, 0.2, 0.32), _U(rng, 0.14, 0.22)
        S.add(rbox((xs_, R + sh / 2 - 0.02, 0), (sl, sh + 0.04, _U(rng, 0.05, 0.08)), 0.025, "y"), col)
        fin = wing(0.1, 0.12, 0.6, 0.1, 10).translate((xs_ + 0.03, R + sh * 0.6, 0))
        S.add(fin, col)
        S.add(fin.mirror((0, 0, 1)), col)
        for a in (0, 90, 180, 270):
            f = wing(0.14, R + 0.12, 0.6, 0.1, 25, 0)
            S.add(_tf(f, _rx(a), (-0.85, 0, 0)), col)
        _propeller(S, rng, (-1.0, 0, 0), int(rng.integers(5, 8)), 0.1, (150, 120, 70), (150, 120, 70), 0.03)
        return kind
    hull_col = _jitter(
        rng,
        _pick(
            rng,
            [
                (240, 240, 240),
                (30, 40, 70),
                (200, 30, 30),
                (245, 245, 235),
                (120, 125, 130),
                (20, 20, 24),
            ],
        ),
        6,
    )
    bottom_col = _jitter(rng, _pick(rng, [(170, 40, 35), (30, 30, 34), (60, 90, 150), hull_col]), 6)
    deck_col = _wood(rng) if rng.random() < 0.5 else _jitter(rng, (225, 225, 220), 8)
    sup_col = _jitter(rng, (240, 240, 240), 6) if rng.random() < 0.7 else _jitter(rng, hull_col, 6)
    if kind == "sailboat":
        B, D, fb, full, vee, sheer = (
            _U(rng, 0.42, 0.6),
            _U(rng, 0.1, 0.16),
            _U(rng, 0.08, 0.13),
            0.7,
            _U(rng, 0.2, 0.5),
            0.03,
        )
        tr, bow_k = _U(rng, 0.5, 0.8), _U(rng, 1.6, 2.4)
    elif kind == "motorboat":
        B, D, fb, full, vee, sheer = (
            _U(rng, 0.48, 0.66),
            _U(rng, 0.1, 0.16),
            _U(rng, 0.12, 0.18),
            0.5,
            _U(rng, 0.4, 0.7),
            0.06,
        )
        tr, bow_k = _U(rng, 0.75, 0.95), _U(rng, 1.5, 2.2)
    elif kind == "ship":
        B, D, fb, full, vee, sheer = (
            _U(rng, 0.24, 0.34),
            _U(rng, 0.1, 0.15),
            _U(rng, 0.1, 0.16),
            0.3,
            0.05,
            0.04,
        )
        tr, bow_k = _U(rng, 0.7, 0.95), _U(rng, 2.5, 4.0)
    else:
        canoe = rng.random() < 0.4
        B = _U(rng, 0.3, 0.4) if canoe else _U(rng, 0.5, 0.75)
        D, fb, full, vee, sheer = (
            _U(rng, 0.14, 0.22),
            _U(rng, 0.06, 0.1),
            0.8,
            0.2,
            0.1 if canoe else 0.06,
        )
        tr, bow_k = (0.0, 2.0) if canoe else (_U(rng, 0.35, 0.6), _U(rng, 1.5, 2.2))
    smax = _U(rng, 0.4, 0.55)
    double_ender = kind == "rowboat" and canoe

    def beam(x):
        sv = (x + 1) / 2
        if double_ender:
            return max(B * max(1 - abs(2 * sv - 1) ** 2.0, 0.0) ** 0.6, 0.012)
        if sv >= smax:
            uu = (sv - smax) / (1 - smax)
            return max(B * max(1 - uu**bow_k, 0.0) ** 0.5, 0.012)
        uu = (smax - sv) / smax
        return B * (1 - (1 - tr) * uu**2)

    def depth(x):
        sv = (x + 1) / 2
        return D * (1 - 0.75 * max(0.0, (sv - 0.7) / 0.3) ** 1.5) * (1 - 0.3 * max(0.0, (0.15 - sv) / 0.15))

    def deck(x):
        if double_ender:
            return fb + sheer * abs(x) ** 3
        return fb + sheer * ((x + 1) / 2) ** 3

    u = np.linspace(0, 1, 28)
    xs = -1 + 2 * (1 - np.cos(np.pi * u)) / 2
    hull = loft(_hull_rings(xs, beam, depth, deck, full, vee))
    above, below = hull.split_by_plane((0, 1, 0), 0.0)
    S.add(above, hull_col)
    S.add(below, bottom_col)
    variant = kind
    if kind == "rowboat":
        t = _U(rng, 0.022, 0.03)
        ok = np.array([beam(x) > 2 * t + 0.05 for x in xs])
        xi = xs[ok & (xs > -1 + t)]
        if not double_ender:
            xi = np.concatenate([[-1 + t], xi])
        inner = loft(_hull_rings(xi, lambda x: beam(x) - 2 * t, lambda x: depth(x) - t, deck, full, vee, extend=0.3))
        S.cut(inner, deck_col if rng.random() < 0.5 else _shade(hull_col, 0.85))
        for xt in np.linspace(-0.5, 0.4, int(rng.integers(2, 4))):
            S.add(box((xt, deck(xt) - 0.05, 0), (0.08, 0.022, beam(xt) - 0.01)), deck_col)
        variant += "/canoe" if canoe else ""
        if rng.random() < 0.5:
            xo = _U(rng, -0.2, 0.1)
            for sz in (-1, 1):
                a = np.array([xo - 0.15, deck(xo) + 0.02, sz * 0.02])
                b = np.array([xo + 0.35, deck(xo) - 0.15, sz * (beam(xo) / 2 + 0.5)])
                S.add(cyl(a, b, 0.013, seg=8), deck_col)
                S.add(bar(b - (b - a) * 0.25, b, 0.07, 0.02), deck_col)  # oar blade
                S.add(
                    cyl(
                        (xo, deck(xo) - 0.01, sz * beam(xo) / 2 * 0.97),
                        (xo, deck(xo) + 0.04, sz * beam(xo) / 2 * 0.97),
                        0.012,
                        seg=8,
                    ),
                    DARK,
                )
        return variant
    # deck plate
    xd = np.linspace(-1, 0.98, 24)
    deck_poly = [(x, beam(x) / 2 - 0.01) for x in xd] + [(x, -(beam(x) / 2 - 0.01)) for x in xd[::-1]]
    S.add(extrude(np.asarray(deck_poly), "xz", fb - 0.02, fb + 0.012), deck_col)
    if kind == "sailboat":
        cl = _U(rng, 0.4, 0.7)
        cx = _U(rng, -0.35, -0.05)
        ch = _U(rng, 0.06, 0.1)
        cw = B * _U(rng, 0.5, 0.65)
        S.add(rbox((cx, fb + ch / 2, 0), (cl, ch, cw), cw / 2.5, "y"), sup_col)
        for sz in (-1, 1):
            S.add(box((cx, fb + ch * 0.6, sz * cw / 2 * 0.96), (cl * 0.6, ch * 0.3, 0.02)), GLASS)
        xm = cx + cl / 2 + _U(rng, 0.02, 0.15)
        hm = _U(rng, 1.1, 1.7)
        mr = _U(rng, 0.014, 0.02)
        mast_col = _metal(rng, [0, 1, 5])
        S.add(cyl((xm, fb - 0.02, 0), (xm, fb + hm, 0), mr, mr * 0.7, 12), mast_col)
        yb = fb + _U(rng, 0.12, 0.2)
        lb = _U(rng, 0.55, 0.85)
        S.add(cyl((xm, yb, 0), (xm - lb, yb, 0), 0.013, seg=10), mast_col)
        yr_ = deck(-0.92) - depth(-0.92)
        S.add(box((-0.92, yr_ - 0.04, 0), (0.08, 0.2, 0.02)), bottom_col)
        kl = _U(rng, 0.25, 0.4)
        kd = _U(rng, 0.2, 0.35)
        kp = [
            (0.1 + kl / 2, 0.0),
            (0.1 - kl / 2, 0.0),
            (0.1 - kl / 2 - 0.08, -D - kd),
            (0.1 + kl / 2 - 0.15, -D - kd),
        ]
        xk = xm - 0.4
        yk = deck(xk + 0.1) - depth(xk + 0.1) + 0.03
        S.add(extrude(np.asarray(kp) + (xk, yk), "xy", -0.018, 0.018), bottom_col)
        if rng.random() < 0.5:
            S.add(ellipsoid((xk + 0.1 - 0.1, yk - D - kd + 0.03, 0), (0.14, 0.035, 0.035), 12), DARK)
        sail_col = _jitter(rng, _pick(rng, [(245, 245, 240), (240, 235, 215), (230, 230, 230)]), 5)
        if rng.random() < 0.8:
            main = [
                (xm - 0.005, yb + 0.02),
                (xm - 0.005, fb + hm - 0.04),
                (xm - lb + 0.03, yb + 0.02),
            ]
            S.add(extrude(np.asarray(main), "xy", -0.011, 0.011), sail_col)
            xb = 0.97
            jib = [
                (xm + 0.02, fb + 0.06),
                (xm + 0.01, fb + hm * 0.8),
                (xb - 0.04, deck(xb - 0.04) + 0.03),
            ]
            S.add(extrude(np.asarray(jib), "xy", -0.011, 0.011), sail_col)
            variant += "/sails"
        else:
            S.add(cyl((xm, fb + hm * 0.9, 0), (0.95, deck(0.95), 0), 0.01, seg=8), mast_col)
            variant += "/bare"
        return variant
    if kind == "motorboat":
        n = int(rng.integers(1, 4))
        x_c, l_c = _U(rng, -0.4, -0.1), _U(rng, 0.6, 0.95)
        y = fb
        for i in range(n):
            h = _U(rng, 0.08, 0.13)
            w = min(beam(x_c), beam(x_c + l_c / 2)) * (_U(rng, 0.7, 0.85) - 0.08 * i)
            c = (x_c - 0.05 * i, y + h / 2, 0)
            S.add(rbox(c, (l_c, h, w), w / 3, "y"), sup_col)
            S.add(
                rbox((c[0] + 0.01, y + h * 0.6, 0), (l_c * 0.9, h * 0.35, w + 0.012), w / 3, "y"),
                GLASS,
            )
            y += h - 0.005
            l_c *= _U(rng, 0.55, 0.8)
        S.add(
            cyl((x_c - 0.1, y - 0.01, 0), (x_c - 0.1, y + _U(rng, 0.1, 0.2), 0), 0.015, seg=10),
            _metal(rng, [1, 5]),
        )
        rail = [(x, deck(x) + 0.06, beam(x) / 2 - 0.015) for x in np.linspace(-0.95, 0.9, 8)]
        for sz in (-1, 1):
            pts = [(p[0], p[1], sz * p[2]) for p in rail]
            S.add(tube(pts, 0.01, 8), _metal(rng, [1]))
            for p in pts[::2]:
                S.add(cyl((p[0], p[1] - 0.09, p[2]), p, 0.01, seg=8), _metal(rng, [1]))
        return variant
    # ship
    sub = _pick(rng, ["cargo", "liner", "warship"])
    if sub == "warship":
        grey = _jitter(rng, (130, 136, 142), 6)
        S.ops = [(k, m, grey if c == hull_col else c) for k, m, c in S.ops]
        sup_col = grey
    xs0 = _U(rng, -0.75, -0.5) if sub == "cargo" else _U(rng, -0.4, -0.1)
    ls = _U(rng, 0.2, 0.35) if sub == "cargo" else _U(rng, 0.5, 0.9)
    n = int(rng.integers(2, 5))
    y = fb
    for i in range(n):
        h = _U(rng, 0.05, 0.09)
        w = beam(xs0) * (0.85 - 0.08 * i)
        S.add(box((xs0, y + h / 2, 0), (ls, h, w)), sup_col)
        S.add(box((xs0 + 0.004, y + h * 0.6, 0), (ls - 0.02, h * 0.3, w + 0.01)), GLASS)
        y += h - 0.004
        top_l = ls
        ls *= _U(rng, 0.7, 0.95)
    fun_col = _pick(rng, [(200, 40, 30), (30, 30, 34), (230, 190, 40), sup_col])
    fh = _U(rng, 0.12, 0.22)
    S.add(
        _tf(
            ellipsoid((0, 0, 0), (1, 1, 1), 16).scale((0.08, fh, 0.05)) ^ box((0, fh / 2, 0), (1, fh, 1)),
            _rz(10),
            (xs0 - 0.02, y - 0.02, 0),
        ),
        fun_col,
    )
    S.add(cyl((xs0 + 0.05, y, 0), (xs0 + 0.05, y + _U(rng, 0.15, 0.3), 0), 0.012, seg=8), DARK)
    if sub == "cargo":
        x = xs0 + 0.25
        while x < 0.7:
            nz = int(beam(x) / 0.08)
            nh = int(rng.integers(1, 4))
            for iz in range(nz):
                for ih in range(nh):
                    zc = -beam(x) / 2 + 0.04 + iz * 0.08 + 0.005
                    S.add(
                        box((x, fb + 0.008 + 0.04 * ih + 0.021, zc), (0.16, 0.042, 0.075)),
                        _paint(rng),
                    )
            x += 0.18
    elif sub == "warship":
        for xt in (0.45, xs0 - 0.35):
            S.add(cyl((xt, fb, 0), (xt, fb + 0.05, 0), 0.07, 0.06, 16), sup_col)
            sgn = 1 if xt > 0 else -1
            for sz in (-0.02, 0.02):
                S.add(cyl((xt, fb + 0.03, sz), (xt + sgn * 0.25, fb + 0.04, sz), 0.012, seg=8), DARK)
        S.add(cyl((xs0, y, 0), (xs0, y + 0.35, 0), 0.015, seg=8), DARK)
        S.add(box((xs0, y + 0.28, 0), (0.03, 0.03, 0.2)), DARK)
    else:
        S.add(
            cyl((xs0 + top_l * 0.3, y - 0.02, 0), (xs0 + top_l * 0.3, y + 0.2, 0), 0.013, seg=8),
            DARK,
        )
    return f"{variant}/{sub}"


# --------------------------------------------------------------------------------------------
# electronics and appliances: display, lamp, loudspeaker, telephone; and rifle


def _display(rng, S: _Shape) -> str:
    kind = _pick(
        rng,
        ["monitor", "tv_feet", "tv_pedestal", "crt", "allinone"],
        [0.38, 0.17, 0.15, 0.12, 0.18],
    )
    body = _pick(
        rng,
        [_jitter(rng, (25, 25, 28), 5), _jitter(rng, (235, 235, 235), 5), _metal(rng, [0, 3])],
        [0.6, 0.2, 0.2],
    )
    stand_col = body if rng.random() < 0.6 else _metal(rng, [0, 1, 2, 3])
    aspect = _pick(rng, [16 / 9, 16 / 10, 4 / 3, 21 / 9], [0.5, 0.25, 0.15, 0.1])
    if kind == "crt":
        aspect = 4 / 3
    Wp = _U(rng, 1.4, 1.9)
    Hp = Wp / aspect
    T = _U(rng, 0.03, 0.07)
    bz = _U(rng, 0.015, 0.06)
    chin = _U(rng, 0.12, 0.22) if kind == "allinone" else _U(rng, 0.0, 0.05)
    y0 = {
        "monitor": _U(rng, 0.12, 0.35),
        "tv_feet": _U(rng, 0.05, 0.15),
        "tv_pedestal": _U(rng, 0.08, 0.2),
        "crt": 0.05,
        "allinone": _U(rng, 0.12, 0.25),
    }[kind]
    yc = y0 + (Hp + chin) / 2
    if kind == "crt":
        Dd = Wp * _U(rng, 0.6, 0.9)
        front = [(T / 2, sy * (Hp / 2 + bz), sz * (Wp / 2 + bz)) for sy in (-1, 1) for sz in (-1, 1)]
        back = [(T / 2 - Dd, sy * Hp / 2 * 0.6, sz * Wp / 2 * 0.55) for sy in (-1, 1) for sz in (-1, 1)]
        S.add(
            hull_pts(front + [(T / 2 - 0.1, p[1], p[2]) for p in front] + back).translate((0, yc, 0)),
            body,
        )
        S.add(box((-Dd * 0.35, 0.03 + 0.005, 0), (Dd * 0.5, 0.06, Wp * 0.4)), body)
        xa, xb_ = T / 2 - 0.1, T / 2 - Dd
        ya, yb_ = Hp / 2 + bz, Hp / 2 * 0.6
        vent = _shade(body, 0.6)
        for k in range(int(rng.integers(3, 7))):  # cooling slots on the sloped top
            x = xa + (xb_ - xa) * (0.45 + 0.07 * k)
            y = yc + ya + (yb_ - ya) * (x - xa) / (xb_ - xa)
            S.cut(box((x, y, 0), (0.025, 0.04, Wp * 0.45)), vent)
        for k in range(int(rng.integers(2, 5)) if bz > 0.04 else 0):  # buttons on the bezel
            y = yc - Hp / 2 - bz / 2
            z = -Wp / 2 + 0.06 + 0.06 * k
            S.add(cyl((T / 2 - 0.01, y, z), (T / 2 + 0.012, y, z), 0.014, seg=12), vent)
        S.add(box((-Dd * 0.3, yc / 2, 0), (Dd * 0.3, yc, Wp * 0.3)), body)  # swivel neck into the tube
    else:
        r = _U(rng, 0.0, 0.04)
        S.add(rbox((0, yc, 0), (T, Hp + 2 * bz + chin, Wp + 2 * bz), r, "x"), body)
        if rng.random() < 0.7:
            hb = _U(rng, 0.02, 0.07)
            S.add(
                rbox(
                    (-T / 2 - hb / 2 + 0.005, yc, 0),
                    (hb, Hp * _U(rng, 0.4, 0.7), Wp * _U(rng, 0.4, 0.7)),
                    0.03,
                    "x",
                ),
                body,
            )
    ysc = y0 + chin + Hp / 2
    depth = _U(rng, 0.006, 0.012)
    S.cut(box((T / 2, ysc, 0), (2 * depth, Hp, Wp)), GLASS)
    if kind == "allinone" or rng.random() < 0.3:
        S.add(sphere((T / 2 - 0.002, y0 + chin / 2 + 0.01, 0), 0.012, 8), _shade(body, 1.3))
    back_x = -T / 2 - 0.03
    if kind == "monitor":
        neck_w = _U(rng, 0.06, 0.16)
        fh = _U(rng, 0.02, 0.04)
        fx = _U(rng, -0.35, -0.15)
        top_y = yc + _U(rng, -0.1, 0.15)
        if rng.random() < 0.5:
            S.add(bar((back_x - 0.02, top_y, 0), (fx, fh, 0), neck_w, 0.035), stand_col)
        else:
            S.add(
                box((back_x - 0.03, (top_y + fh) / 2 - 0.005, 0), (0.04, top_y - fh + 0.01, neck_w)),
                stand_col,
            )
            fx = back_x - 0.03
        S.add(box((back_x + 0.015, top_y, 0), (0.07, 0.12, neck_w)), stand_col)
        foot = _pick(rng, ["disc", "rect", "v"])
        if foot == "disc":
            S.add(cyl((fx + 0.05, 0, 0), (fx + 0.05, fh, 0), _U(rng, 0.22, 0.35), seg=40), stand_col)
        elif foot == "rect":
            S.add(
                rbox((fx + 0.08, fh / 2, 0), (_U(rng, 0.35, 0.5), fh, _U(rng, 0.5, 0.8)), 0.05),
                stand_col,
            )
        else:
            for sz in (-1, 1):
                S.add(
                    bar(
                        (fx, fh / 2, 0),
                        (fx + _U(rng, 0.3, 0.45), fh / 2, sz * _U(rng, 0.25, 0.4)),
                        0.05,
                        fh,
                    ),
                    stand_col,
                )
        variant = f"monitor/{foot}"
    elif kind == "tv_feet":
        zf = Wp / 2 - _U(rng, 0.05, 0.35)
        for sz in (-1, 1):
            z = sz * zf
            yb = y0 + 0.02
            for dx in (-1, 1):
                S.add(
                    bar(
                        (0, yb + 0.05, z),
                        (dx * _U(rng, 0.15, 0.25), 0.01, z + sz * 0.04),
                        0.03,
                        0.02,
                    ),
                    stand_col,
                )
        variant = "tv_feet"
    elif kind == "tv_pedestal":
        S.add(
            box((-T / 2 - 0.01, y0 / 2 + 0.15 / 2, 0), (0.04, y0 + 0.15, _U(rng, 0.08, 0.2))),
            stand_col,
        )
        S.add(rbox((0.0, 0.015, 0), (_U(rng, 0.3, 0.45), 0.03, _U(rng, 0.5, 0.9)), 0.04), stand_col)
        variant = "tv_pedestal"
    elif kind == "allinone":
        fx = _U(rng, -0.35, -0.25)
        S.add(bar((back_x + 0.04, yc, 0), (fx, 0.02, 0), _U(rng, 0.2, 0.35), 0.025), stand_col)
        S.add(rbox((fx + 0.12, 0.01, 0), (0.32, 0.02, _U(rng, 0.3, 0.45)), 0.05), stand_col)
        variant = "allinone"
    else:
        variant = "crt"
    return variant


def _shade_shell(kind: str, rb: float, rt: float, h: float, t: float) -> list[tuple[float, float]]:
    """(radius, height) band of a lamp shade of thickness t; y from 0 (bottom) to h."""
    if kind == "dome":
        ph = np.linspace(0, np.pi / 2 * 0.95, 12)
        outer = [(rb * np.sin(a), h * np.cos(a)) for a in ph]
        inner = [(max(rb - t, 0.0) * np.sin(a), (h - t) * np.cos(a)) for a in ph[::-1]]
        return [(0.0, h)] + outer[1:] + inner[:-1] + [(0.0, h - t)]
    return [(rb - t, 0.0), (rb, 0.0), (rt, h), (rt - t, h)]


def _add_shade(rng, S: _Shape, c: Vec, kind: str, rb, rt, h, t, col, spoke_col, spokes=True):
    """Lamp shade (a shell of thickness t) with its bottom rim at c; spokes to a socket."""
    c = _v(c)
    prof = _shade_shell(kind, rb, rt, h, t)
    m = revolve(prof, "y", (0, 0, 0), 40)
    S.add(m.translate(tuple(c)), col)
    if kind != "dome" and spokes:
        yspk = c[1] + h - 0.02
        rs = rt - t / 2
        for i in range(3):
            a = 2 * np.pi * i / 3 + 0.5
            S.add(
                cyl(
                    (c[0], yspk, c[2]),
                    (c[0] + rs * np.cos(a), yspk, c[2] + rs * np.sin(a)),
                    0.01,
                    seg=8,
                ),
                spoke_col,
            )
        S.add(cyl((c[0], yspk - 0.05, c[2]), (c[0], yspk + 0.02, c[2]), 0.025, seg=12), spoke_col)
        S.add(sphere((c[0], yspk - 0.08, c[2]), 0.045, 14), (250, 248, 235))


def _lamp(rng, S: _Shape) -> str:
    kind = _pick(rng, ["table", "floor", "desk", "arc", "pendant"], [0.34, 0.2, 0.22, 0.12, 0.12])
    metal = _metal(rng)
    shade_col = _pick(rng, [_jitter(rng, (240, 232, 210), 8), _fabric(rng), metal, _plastic(rng)])
    sk = _pick(rng, ["cone", "drum", "dome"])
    t = _U(rng, 0.02, 0.026)
    if kind in ("table", "floor"):
        H = _U(rng, 0.9, 1.3) if kind == "table" else _U(rng, 1.7, 2.1)
        btype = _pick(
            rng,
            ["disc", "square", "vase", "tripod"],
            [0.4, 0.2, 0.3 if kind == "table" else 0.0, 0.1],
        )
        base_col = (
            metal if rng.random() < 0.5 else _pick(rng, [_wood(rng), _plastic(rng), _jitter(rng, (200, 200, 190), 20)])
        )
        rb = _U(rng, 0.25, 0.42) if kind == "table" else _U(rng, 0.22, 0.35)
        if sk == "dome":
            rt, hs = rb, rb * _U(rng, 0.6, 0.9)
        elif sk == "drum":
            rt, hs = rb * _U(rng, 0.9, 1.0), _U(rng, 0.2, 0.4)
        else:
            rt, hs = rb * _U(rng, 0.5, 0.8), _U(rng, 0.2, 0.4)
        pr = _U(rng, 0.012, 0.025)
        if btype == "disc":
            br, bh = _U(rng, 0.15, 0.3), _U(rng, 0.025, 0.07)
            S.add(
                revolve([(0, 0), (br, 0), (br, bh * 0.6), (br * 0.8, bh), (0, bh)], "y", seg=40),
                base_col,
            )
            y_base = bh
        elif btype == "square":
            bs, bh = _U(rng, 0.25, 0.45), _U(rng, 0.03, 0.08)
            S.add(rbox((0, bh / 2, 0), (bs, bh, bs), 0.02), base_col)
            y_base = bh
        elif btype == "vase":
            vr, vh = _U(rng, 0.12, 0.25), _U(rng, 0.3, 0.55)
            ys = np.linspace(0, vh, 16)
            pk = _U(rng, 0.3, 0.6)
            rr = vr * (0.45 + 0.55 * np.sin(np.pi * np.clip(ys / vh / (2 * pk) if pk else 0, 0, 1)) ** 0.8)
            rr = np.minimum(rr, vr)
            rr[-1] = max(pr * 2, 0.04)
            prof = [(0.0, 0.0)] + [(float(a), float(b)) for a, b in zip(rr, ys, strict=True)] + [(0.0, vh)]
            S.add(revolve(prof, "y", seg=36), base_col)
            y_base = vh
        else:
            y_base = _U(rng, 0.3, 0.6) * (H - hs)
            for i in range(3):
                a = 2 * np.pi * i / 3
                S.add(
                    cyl((0.3 * np.cos(a), 0, 0.3 * np.sin(a)), (0, y_base + 0.02, 0), 0.016, seg=10),
                    base_col,
                )
            S.add(sphere((0, y_base, 0), 0.035, 12), base_col)
        ysh = H - hs
        S.add(cyl((0, y_base - 0.01, 0), (0, ysh + hs - 0.01, 0), pr, seg=12), metal)
        if kind == "floor" and rng.random() < 0.3:  # torchiere bowl opening up
            _add_shade(
                rng,
                S,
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
            S.add(cyl((0, H - hs - 0.02, 0), (0, H - hs + 0.04, 0), rb * 0.35, seg=24), shade_col)
            return f"{kind}/{btype}/torchiere"
        _add_shade(rng, S, (0, ysh, 0), sk, rb, rt, hs, t, shade_col, metal)
        if sk == "dome":
            S.add(cyl((0, ysh + hs - t - 0.04, 0), (0, ysh + hs - t * 0.5, 0), 0.03, seg=12), metal)
        return f"{kind}/{btype}/{sk}"
    if kind == "desk":
        bcol = metal if rng.random() < 0.6 else _plastic(rng)
        br, bh = _U(rng, 0.18, 0.28), _U(rng, 0.03, 0.06)
        if rng.random() < 0.6:
            S.add(revolve([(0, 0), (br, 0), (br * 0.95, bh), (0, bh)], "y", (-0.3, 0, 0), 36), bcol)
        else:
            S.add(rbox((-0.3, bh / 2, 0), (br * 1.8, bh, br * 1.6), 0.04), bcol)
        p0 = np.array([-0.3, bh, 0.0])
        a1, l1 = np.radians(_U(rng, -25, 20)), _U(rng, 0.5, 0.8)
        p1 = p0 + l1 * np.array([np.sin(a1), np.cos(a1), 0.0])
        a2, l2 = np.radians(_U(rng, 50, 100)), _U(rng, 0.45, 0.75)
        p2 = p1 + l2 * np.array([np.sin(a2), np.cos(a2), 0.0])
        ar = _U(rng, 0.012, 0.02)
        twin = rng.random() < 0.5
        for a, b in ((p0, p1), (p1, p2)):
            if twin:
                for sz in (-1, 1):
                    S.add(cyl(a + (0, 0, sz * 0.025), b + (0, 0, sz * 0.025), ar * 0.8, seg=10), metal)
            else:
                S.add(cyl(a, b, ar, seg=10), metal)
        for p in (p0 + (0, 0.02, 0), p1):
            S.add(cyl_axis(p, "z", 0.09 if twin else 0.06, 0.03, seg=16), bcol)
        S.add(cyl_axis(p2, "z", 0.09 if twin else 0.06, 0.025, seg=16), bcol)
        hk = _pick(rng, ["cone", "dome"])
        hr = _U(rng, 0.12, 0.2)
        hh = _U(rng, 0.15, 0.25)
        tilt = _U(rng, 10, 50)
        prof = _shade_shell(hk, hr, hr * 0.35, hh, t)
        head = revolve(prof, "y", (0, 0, 0), 32)
        if hk == "cone":
            head = head + cyl((0, hh - 0.01, 0), (0, hh + 0.04, 0), hr * 0.35, seg=20)
        head = head.translate((0, -hh + 0.012, 0))
        S.add(_tf(head, _rz(tilt), p2), shade_col)
        S.add(_tf(sphere((0, -hh * 0.45, 0), 0.04, 12), _rz(tilt), p2), (250, 248, 235))
        S.add(_tf(cyl((0, -hh * 0.45, 0), (0, 0.0, 0), 0.02, seg=10), _rz(tilt), p2), metal)
        return f"desk/{hk}"
    if kind == "arc":
        bcol = _metal(rng, [1, 2, 4]) if rng.random() < 0.5 else _jitter(rng, (235, 235, 230), 10)
        bs = _U(rng, 0.25, 0.4)
        bx = -_U(rng, 0.5, 0.8)
        if rng.random() < 0.5:
            S.add(box((bx, 0.06, 0), (bs, 0.12, bs * 0.7)), bcol)
        else:
            S.add(cyl((bx, 0, 0), (bx, 0.08, 0), bs * 0.6, seg=32), bcol)
        top = _U(rng, 1.6, 2.0)
        reach = _U(rng, 1.1, 1.5)
        pts = []
        for tt in np.linspace(0, 1, 14):
            ang = np.pi / 2 * tt * 1.15
            y = 0.05 + (top - 0.05) * np.sin(ang) / np.sin(np.pi / 2 * 1.15)
            pts.append((bx + reach * (1 - np.cos(ang)) * 0.9, y, 0.0))
        pts = [np.array(p) for p in pts]
        S.add(tube(pts, _U(rng, 0.014, 0.02), 10), metal)
        end = pts[-1]
        hr = _U(rng, 0.18, 0.3)
        _add_shade(rng, S, end - (0, hr * 0.75 + 0.02, 0), "dome", hr, hr, hr * 0.75, t, shade_col, metal)
        S.add(cyl(end - (0, 0.05, 0), end + (0, 0.01, 0), 0.025, seg=12), metal)
        return "arc"
    # pendant
    ct = 2.0
    S.add(cyl((0, ct - 0.04, 0), (0, ct, 0), _U(rng, 0.1, 0.18), seg=32), metal)
    rb = _U(rng, 0.25, 0.5)
    hs = _U(rng, 0.2, 0.4) if sk != "dome" else rb * _U(rng, 0.5, 0.9)
    rt = rb * (_U(rng, 0.3, 0.7) if sk == "cone" else 1.0)
    ysh = _U(rng, 0.3, 1.0)
    S.add(cyl((0, ysh + hs - 0.05, 0), (0, ct - 0.02, 0), 0.011, seg=8), DARK)
    _add_shade(rng, S, (0, ysh, 0), sk, rb, rt, hs, t, shade_col, metal)
    if sk == "dome":
        S.add(cyl((0, ysh + hs - t - 0.04, 0), (0, ysh + hs + 0.02, 0), 0.03, seg=12), metal)
    return f"pendant/{sk}"


def _loudspeaker(rng, S: _Shape) -> str:
    kind = _pick(rng, ["tower", "bookshelf", "sub", "center", "column"], [0.3, 0.3, 0.14, 0.12, 0.14])
    cab_col = _pick(
        rng,
        [
            _wood(rng),
            _jitter(rng, (25, 25, 28), 5),
            _jitter(rng, (240, 240, 240), 5),
            _plastic(rng),
        ],
        [0.4, 0.35, 0.15, 0.1],
    )
    cone_col = _pick(
        rng,
        [
            _jitter(rng, (30, 30, 32), 4),
            _jitter(rng, (200, 200, 205), 5),
            _jitter(rng, (190, 160, 60), 8),
        ],
    )
    ring_col = _shade(cab_col, 0.6) if rng.random() < 0.5 else DARK
    if kind == "column":
        R, H = _U(rng, 0.25, 0.4), _U(rng, 0.8, 1.6)
        S.add(cyl((0, 0.02, 0), (0, H, 0), R, seg=48), _fabric(rng) if rng.random() < 0.6 else cab_col)
        S.add(cyl((0, H - 0.04, 0), (0, H + 0.01, 0), R * 1.01, seg=48), _plastic(rng))
        S.add(cyl((0, 0, 0), (0, 0.04, 0), R * 0.95, seg=48), DARK)
        rd = min(R * 0.6, 0.18)
        nd = min(int(rng.integers(1, 4)), 1 + int((H - 0.55) / (2 * rd + 0.04)))
        for y in np.linspace(0.3, H - 0.25, nd) if nd > 1 else [0.3 + (H - 0.55) / 2]:
            S.cut(cyl((R - 0.03, y, 0), (R + 0.05, y, 0), rd, seg=32), ring_col)
            S.add(cyl((R - 0.04, y, 0), (R - 0.02, y, 0), rd * 0.9, rd * 0.6, 24), cone_col)
            S.add(sphere((R - 0.025, y, 0), rd * 0.3, 12), cone_col)
        S.add(cyl((0, H, 0), (0, H + 0.012, 0), R * 0.4, seg=32), _jitter(rng, (120, 200, 255), 10))
        return kind
    dims = {
        "tower": (_U(rng, 0.45, 0.65), _U(rng, 0.6, 0.9), _U(rng, 1.7, 2.2)),
        "bookshelf": (_U(rng, 0.5, 0.7), _U(rng, 0.6, 0.9), _U(rng, 0.8, 1.1)),
        "sub": (_U(rng, 0.8, 1.0), _U(rng, 0.8, 1.0), _U(rng, 0.8, 1.0)),
        "center": (_U(rng, 1.3, 1.8), _U(rng, 0.4, 0.6), _U(rng, 0.4, 0.55)),
    }[kind]
    Wd, Dp, Hh = dims
    on_stand = kind == "bookshelf" and rng.random() < 0.35
    y0 = 0.0
    if on_stand:
        sh = _U(rng, 0.6, 0.9)
        sc = _metal(rng, [2, 3])
        S.add(box((0, 0.015, 0), (Dp * 1.1, 0.03, Wd * 1.1)), sc)
        S.add(box((0, sh - 0.015, 0), (Dp * 0.8, 0.03, Wd * 0.8)), sc)
        for sz in (0,) if rng.random() < 0.5 else (-1, 1):
            S.add(box((0, sh / 2, sz * Wd * 0.25), (0.08, sh, 0.08)), sc)
        y0 = sh - 0.005
    feet = rng.random() < 0.5 and not on_stand
    if feet:
        fh = _U(rng, 0.03, 0.06)
        for sx in (-1, 1):
            for sz in (-1, 1):
                S.add(
                    cyl(
                        (sx * (Dp / 2 - 0.07), 0, sz * (Wd / 2 - 0.07)),
                        (sx * (Dp / 2 - 0.07), fh + 0.01, sz * (Wd / 2 - 0.07)),
                        0.01,
                        0.03,
                        12,
                    ),
                    DARK,
                )
        y0 = fh
    r = _U(rng, 0.0, 0.06)
    S.add(rbox((0, y0 + Hh / 2, 0), (Dp, Hh, Wd), r, "y"), cab_col)
    xf = Dp / 2
    # drivers: list of (y, z, radius, kind)
    drv: list[tuple[float, float, float, str]] = []
    rw = min(Wd * _U(rng, 0.3, 0.4), 0.4)
    rt = _U(rng, 0.05, 0.08)
    if kind == "tower":
        yt = y0 + Hh - 0.15
        drv.append((yt, 0.0, rt, "tweeter"))
        nw = int(rng.integers(2, 4))
        for i in range(nw):
            drv.append((yt - rt - rw - 0.05 - i * (2 * rw + 0.05), 0.0, rw, "woofer"))
    elif kind == "bookshelf":
        drv.append((y0 + Hh - 0.07 - rt, 0.0, rt, "tweeter"))
        drv.append((y0 + Hh * 0.4, 0.0, min(rw * 1.15, Hh * 0.3), "woofer"))
    elif kind == "sub":
        drv.append((y0 + Hh / 2, 0.0, min(Wd, Hh) * _U(rng, 0.32, 0.42), "woofer"))
    else:
        rr = min(Hh * 0.35, 0.18)
        drv += [
            (y0 + Hh / 2, -Wd * 0.28, rr, "woofer"),
            (y0 + Hh / 2, Wd * 0.28, rr, "woofer"),
            (y0 + Hh / 2, 0.0, rt, "tweeter"),
        ]
    for y, z, rd, dk in drv:
        dep = _U(rng, 0.02, 0.04) if dk == "woofer" else 0.015
        S.cut(cyl((xf - dep, y, z), (xf + 0.05, y, z), rd + 0.02, seg=40), ring_col)
        if dk == "woofer":
            prof = [
                (0.0, -dep - 0.05),
                (rd, -dep - 0.05),
                (rd, -0.006),
                (rd * 0.85, -0.012),
                (rd * 0.3, -dep - 0.005),
                (0.0, -dep - 0.005),
            ]
            S.add(revolve(prof, "x", (xf, y, z), 40), cone_col)
            S.add(torus((xf - 0.012, y, z), rd * 0.9, 0.015, "x", 40, 8), RUBBER)
            S.add(sphere((xf - dep, y, z), rd * 0.3, 16) ^ box((xf, y, z), (2 * dep, 1, 1)), cone_col)
        else:
            S.add(
                sphere((xf - dep - 0.01, y, z), rd * 0.75, 16) ^ box((xf, y, z), (2 * dep + 0.02, 1, 1)),
                _shade(cone_col, 1.2),
            )
    if rng.random() < 0.5:  # bass reflex port
        pr = _U(rng, 0.03, 0.05)
        yp = y0 + _U(rng, 0.1, 0.2) if kind != "center" else y0 + Hh / 2
        zp = 0.0 if kind != "center" else Wd * 0.45 * (1 if rng.random() < 0.5 else -1)
        if kind == "sub":
            yp = y0 + 0.1
        S.cut(cyl((xf - 0.25, yp, zp), (xf + 0.05, yp, zp), pr, seg=24), DARK)
    if rng.random() < 0.3:
        S.add(sphere((xf - 0.004, y0 + 0.04, Wd / 2 - 0.06), 0.012, 8), (120, 200, 255))
    return f"{kind}{'/stand' if on_stand else ''}"


def _telephone(rng, S: _Shape) -> str:
    kind = _pick(rng, ["smartphone", "feature", "desk"], [0.55, 0.2, 0.25])
    body = _pick(
        rng,
        [
            _jitter(rng, (28, 28, 30), 4),
            _jitter(rng, (235, 235, 235), 5),
            _metal(rng, [0, 1, 3, 4]),
            _plastic(rng),
        ],
    )
    if kind in ("smartphone", "feature"):
        H = _U(rng, 1.8, 2.1) if kind == "smartphone" else _U(rng, 1.6, 2.0)
        Wd = H * (_U(rng, 0.45, 0.52) if kind == "smartphone" else _U(rng, 0.42, 0.5))
        T = _U(rng, 0.07, 0.11) if kind == "smartphone" else _U(rng, 0.14, 0.22)
        rc = _U(rng, 0.06, 0.2)
        S.add(rbox((0, H / 2, 0), (T, H, Wd), rc, "x"), body)
        xf = T / 2
        bez = _U(rng, 0.025, 0.07)
        if kind == "smartphone":
            top_b, bot_b = bez + _U(rng, 0.0, 0.2), bez + _U(rng, 0.0, 0.2)
            sh = H - top_b - bot_b
            scr = extrude(
                rrect(Wd - 2 * bez, sh, max(rc - bez, 0.01)).translate((0, bot_b + sh / 2)),
                "zy",
                xf - 0.006,
                xf + 0.01,
            )
            S.cut(scr, GLASS)
            if top_b > 0.08:
                S.cut(rbox((xf, H - top_b / 2, 0), (0.01, 0.018, Wd * 0.2), 0.008, "x"), DARK)
            if bot_b > 0.12 and rng.random() < 0.6:
                S.cut(
                    cyl(
                        (xf - 0.006, bot_b / 2, 0),
                        (xf + 0.01, bot_b / 2, 0),
                        min(bot_b * 0.3, 0.07),
                        seg=24,
                    ),
                    _shade(body, 0.8),
                )
            # camera bump on the back
            ncam = int(rng.integers(1, 4))
            cb = _U(rng, 0.15, 0.3)
            cz = Wd / 2 - cb / 2 - _U(rng, 0.05, 0.1)
            cy = H - cb / 2 - _U(rng, 0.05, 0.1)
            S.add(rbox((-xf, cy, cz), (0.04, cb, cb), cb / 4, "x"), _shade(body, 0.85))
            for i in range(ncam):
                yy = cy + (cb * 0.25) * (1 - i) if ncam > 1 else cy
                S.add(cyl((-xf - 0.015, yy, cz), (-xf - 0.032, yy, cz), cb * 0.17, seg=16), GLASS)
            for y, zs in ((H * 0.7, 1), (H * 0.6, 1), (H * 0.7, -1)):
                S.add(
                    rbox((0, y, zs * Wd / 2), (T * 0.4, _U(rng, 0.08, 0.16), 0.03), 0.01, "z"),
                    _shade(body, 0.9),
                )
            return kind
        # feature phone with keypad
        sy0 = H * 0.55
        S.cut(
            box((xf, sy0 + (H - bez - sy0) / 2, 0), (0.016, H - bez - sy0 - 0.05, Wd - 2 * bez)),
            GLASS,
        )
        key_col = _pick(rng, [_jitter(rng, (200, 200, 205), 5), _jitter(rng, (40, 40, 44), 4), _plastic(rng)])
        kw, kh = (Wd - 2 * bez) / 3, (sy0 - 0.35) / 4
        for i in range(4):
            for j in range(3):
                c = (xf, 0.12 + kh * (i + 0.5), -Wd / 2 + bez + kw * (j + 0.5))
                S.add(rbox(c, (0.03, kh * 0.75, kw * 0.8), min(kh, kw) * 0.3, "x"), key_col)
        S.add(torus((xf, sy0 - 0.12, 0), 0.08, 0.018, "x", 24, 8), key_col)
        S.add(cyl((xf - 0.01, sy0 - 0.12, 0), (xf + 0.015, sy0 - 0.12, 0), 0.045, seg=16), key_col)
        if rng.random() < 0.4:
            S.add(cyl((0, H - 0.05, Wd / 2 - 0.1), (0, H + 0.25, Wd / 2 - 0.1), 0.03, 0.022, 12), DARK)
        return kind
    # desk phone
    D, Wd = _U(rng, 0.8, 1.0), _U(rng, 0.9, 1.2)
    hf, hb = _U(rng, 0.08, 0.15), _U(rng, 0.25, 0.4)
    base_pts = []
    for x, h in ((D / 2, hf), (-D / 2, hb)):
        for z in (-Wd / 2, Wd / 2):
            base_pts += [(x, 0.0, z), (x, h, z)]
    S.add(hull_pts(base_pts), body)
    slope = np.arctan2(hb - hf, D)

    def on_top(x, z, lift):
        y = hf + (D / 2 - x) / D * (hb - hf)
        return np.array([x, y + lift, z])

    key_col = _pick(rng, [_jitter(rng, (210, 210, 215), 5), _jitter(rng, (40, 40, 44), 4)])
    R = _rz(np.degrees(slope))
    zk0 = _U(rng, -0.05, 0.1)
    for i in range(4):
        for j in range(3):
            c = on_top(D / 2 - 0.12 - i * 0.1, zk0 + (j - 1) * 0.11, 0.005)
            S.add(softbox(c, (0.07, 0.03, 0.08), 0.01, 8, R), key_col)
    S.cut(_tf(box((0, 0, 0), (0.14, 0.03, 0.28)), R, on_top(-0.1, zk0, 0.0)), GLASS)
    # handset along x on a cradle on the -z side
    zh = -Wd / 2 + _U(rng, 0.14, 0.2)
    hl = D * _U(rng, 0.85, 1.0)
    hr = _U(rng, 0.04, 0.055)
    p_front, p_back = on_top(hl / 2 - 0.05, zh, 0.1), on_top(-hl / 2 + 0.05, zh, 0.1)
    for p in (p_front, p_back):
        S.add(
            _tf(rbox((0, 0, 0), (0.14, 0.16, 0.16), 0.04, "y"), R, p - (0, 0.05, 0)),
            _shade(body, 0.9),
        )
        S.add(softbox(p + (0, 0.035, 0), (0.15, 0.09, 0.17), 0.04, 10, R), body)
    S.add(capsule(p_front + (0, 0.06, 0), p_back + (0, 0.06, 0), hr, 12), body)
    # coiled cord from the handset's front end to the base side
    a = p_front + (0.05, 0.0, -0.06)
    b = np.array([D / 2 - 0.1, 0.06, -Wd / 2 - 0.0])
    n = 50
    d = b - a
    e1 = np.cross(d / np.linalg.norm(d), (0, 1, 0))
    e1 /= np.linalg.norm(e1) + 1e-9
    e2 = np.cross(d / np.linalg.norm(d), e1)
    pts = [a + d * k / n + 0.022 * (np.cos(k * 1.3) * e1 + np.sin(k * 1.3) * e2) for k in range(n + 1)]
    S.add(tube(pts, 0.011, 6, joints=True), body)
    return "desk"


def _rifle(rng, S: _Shape) -> str:
    kind = _pick(rng, ["assault", "hunting", "sniper", "shotgun"], [0.32, 0.24, 0.24, 0.2])
    metal = _jitter(rng, _pick(rng, [(38, 38, 42), (70, 72, 76), (52, 56, 50)]), 4)
    if kind in ("hunting", "shotgun") and rng.random() < 0.75:
        stock_col = _wood(rng)
    else:
        stock_col = _jitter(rng, _pick(rng, [(35, 35, 38), (150, 130, 95), (80, 90, 60), (60, 62, 66)]), 5)
    xm = 1.0  # muzzle
    xr0, xr1 = -_U(rng, 0.3, 0.4), _U(rng, 0.1, 0.25)
    hr = _U(rng, 0.08, 0.12)
    wr = _U(rng, 0.05, 0.065)
    yr = 0.0
    S.add(rbox(((xr0 + xr1) / 2, yr, 0), (xr1 - xr0, hr, wr), 0.015, "x"), metal)
    br = _U(rng, 0.014, 0.022) if kind != "shotgun" else _U(rng, 0.022, 0.03)
    yb = yr + hr * 0.15
    S.add(cyl((xr1 - 0.02, yb, 0), (xm, yb, 0), br * 1.15, br, 16), metal)
    if kind in ("assault", "sniper") and rng.random() < 0.8:
        S.add(cyl((xm - _U(rng, 0.06, 0.12), yb, 0), (xm, yb, 0), br * 1.5, seg=16), metal)
        S.cut(cyl((xm - 0.04, yb, 0), (xm + 0.02, yb, 0), br * 0.6, seg=12), DARK)
    # stock
    ys_top = yr + hr / 2
    xb = xr0 - _U(rng, 0.55, 0.75)
    drop = _U(rng, 0.02, 0.12)
    hb = _U(rng, 0.16, 0.24)
    grip_in_stock = kind in ("hunting", "shotgun")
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
    sw = wr * _U(rng, 0.75, 0.95)
    S.add(extrude(prof, "xy", -sw / 2, sw / 2), stock_col)
    S.add(
        box(
            (xb + 0.012, ys_top - drop * (1 if grip_in_stock else 0.5) - hb / 2, 0),
            (0.025, hb - 0.01, sw + 0.006),
        ),
        RUBBER,
    )
    # pistol grip
    gx = xr0 + _U(rng, 0.08, 0.14)
    if not grip_in_stock:
        gl = _U(rng, 0.14, 0.2)
        ang = _U(rng, 0.06, 0.12)
        gp = [
            (gx + 0.03, yr - hr / 2 + 0.01),
            (gx - 0.05, yr - hr / 2 + 0.01),
            (gx - 0.05 - ang, yr - hr / 2 - gl),
            (gx + 0.03 - ang, yr - hr / 2 - gl),
        ]
        S.add(extrude(gp, "xy", -wr * 0.4, wr * 0.4), stock_col)
    # trigger guard + trigger
    tgx = gx + 0.1
    outer = CS.square((0.13, 0.07), True).translate((tgx, yr - hr / 2 - 0.03))
    inner = CS.square((0.09, 0.04), True).translate((tgx, yr - hr / 2 - 0.035))
    S.add(extrude(outer - inner, "xy", -0.01, 0.01), metal)
    S.add(box((tgx - 0.01, yr - hr / 2 - 0.025, 0), (0.018, 0.05, 0.016)), metal)
    # fore-end / handguard
    if kind == "assault":
        hl = _U(rng, 0.3, 0.45)
        S.add(cyl((xr1 - 0.01, yb, 0), (xr1 + hl, yb, 0), _U(rng, 0.032, 0.045), seg=8), stock_col)
        if rng.random() < 0.6:
            S.add(
                box(
                    (xr1 + hl / 2 - 0.05, yr + hr / 2 + 0.005, 0),
                    (hl + (xr1 - xr0) * 0.8, 0.025, 0.03),
                ),
                metal,
            )
        mag_h, mag_w = _U(rng, 0.22, 0.32), _U(rng, 0.07, 0.09)
        mx = xr1 - _U(rng, 0.1, 0.15)
        cv = _U(rng, 0.0, 0.15)
        mp = [
            (mx + mag_w / 2, yr),
            (mx - mag_w / 2, yr),
            (mx - mag_w / 2 + cv, yr - hr / 2 - mag_h),
            (mx + mag_w / 2 + cv * 1.3, yr - hr / 2 - mag_h),
        ]
        S.add(extrude(mp, "xy", -wr * 0.35, wr * 0.35), metal)
        if rng.random() < 0.5:
            S.add(box((xm - 0.12, yb + br + 0.03, 0), (0.02, 0.06, 0.016)), metal)
    elif kind in ("hunting", "sniper"):
        fl = _U(rng, 0.35, 0.55)
        fp = [
            (xr1 - 0.02, yb + 0.005),
            (xr1 + fl, yb + 0.005),
            (xr1 + fl - 0.04, yb - 0.05),
            (xr1 - 0.02, yr - hr / 2),
        ]
        S.add(extrude(fp, "xy", -sw / 2 * 0.9, sw / 2 * 0.9), stock_col)
        mag_h = _U(rng, 0.06, 0.12)
        S.add(box((xr1 - 0.12, yr - hr / 2 - mag_h / 2 + 0.01, 0), (0.1, mag_h, wr * 0.7)), metal)
        if kind == "sniper" and rng.random() < 0.7:  # bipod
            bx = xr1 + fl - 0.06
            for sz in (-1, 1):
                S.add(
                    cyl(
                        (bx, yb - 0.04, 0),
                        (bx + 0.06, yb - _U(rng, 0.25, 0.35), sz * 0.1),
                        0.01,
                        seg=8,
                    ),
                    metal,
                )
    else:  # shotgun: pump and tube magazine
        S.add(
            cyl((xr1 - 0.02, yb - br - 0.025, 0), (xm - 0.08, yb - br - 0.025, 0), 0.02, seg=12),
            metal,
        )
        pl = _U(rng, 0.2, 0.3)
        px = xr1 + _U(rng, 0.1, 0.2)
        S.add(cyl((px, yb - br - 0.025, 0), (px + pl, yb - br - 0.025, 0), 0.04, seg=12), stock_col)
        S.add(sphere((xm - 0.02, yb + br, 0), 0.012, 8), (200, 200, 200))
    variant = kind
    if kind in ("sniper", "hunting") and rng.random() < 0.8 or (kind == "assault" and rng.random() < 0.3):
        sr = _U(rng, 0.02, 0.028)
        sl = _U(rng, 0.35, 0.5)
        ys = yr + hr / 2 + _U(rng, 0.04, 0.06)
        sx0 = (xr0 + xr1) / 2 - sl / 2
        S.add(cyl((sx0, ys, 0), (sx0 + sl, ys, 0), sr, seg=16), DARK)
        S.add(cyl((sx0 + sl - 0.02, ys, 0), (sx0 + sl + 0.08, ys, 0), sr, sr * 1.6, 20), DARK)
        S.add(cyl((sx0 - 0.05, ys, 0), (sx0 + 0.02, ys, 0), sr * 1.4, sr, 16), DARK)
        S.cut(cyl((sx0 + sl + 0.07, ys, 0), (sx0 + sl + 0.1, ys, 0), sr * 1.3, seg=20), GLASS)
        S.add(cyl((sx0 + sl / 2, ys, 0), (sx0 + sl / 2, ys + sr + 0.03, 0), 0.015, seg=10), DARK)
        S.add(cyl((sx0 + sl / 2, ys, 0), (sx0 + sl / 2, ys, sr + 0.03), 0.015, seg=10), DARK)
        for x in (sx0 + 0.08, sx0 + sl - 0.08):
            S.add(box((x, (ys + yr + hr / 2) / 2, 0), (0.03, ys - yr - hr / 2 + 0.02, 0.03)), DARK)
        variant += "/scope"
    return variant


# --------------------------------------------------------------------------------------------
# public API


def _rng(category: str, seed: int) -> np.random.Generator:
    entropy = [zlib.crc32(category.encode("utf-8")), int(seed) % (1 << 64)]
    return np.random.default_rng(np.random.SeedSequence(entropy))


def make_shape(category: str, seed: int) -> trimesh.Trimesh:
    """One random watertight, coloured, normalised object of `category`, fixed by `seed`.

    The mesh is in the aligned frame (+Y up, front towards +X), normalised with
    :func:`disn_cli.conventions.normalize_vertices`, with uint8 RGBA ``visual.face_colors``;
    ``metadata`` holds category, synset id, seed and the family variant that was drawn.
    """
    gen: Callable[[np.random.Generator, _Shape], str] | None = _GENERATORS.get(category)
    if gen is None:
        raise ValueError(f"unknown category {category!r}; expected one of {CATEGORIES}")
    S = _Shape()
    variant = gen(_rng(category, seed), S)
    mesh = S.build()
    mesh.metadata.update(
        {
            "category": category,
            "synset_id": SYNSET_IDS[category],
            "seed": int(seed),
            "variant": variant,
        }
    )
    return mesh


_GENERATORS: dict[str, Callable[[np.random.Generator, _Shape], str]] = {
    "airplane": _airplane,
    "bench": _bench,
    "cabinet": _cabinet,
    "car": _car,
    "chair": _chair,
    "display": _display,
    "lamp": _lamp,
    "loudspeaker": _loudspeaker,
    "rifle": _rifle,
    "sofa": _sofa,
    "table": _table,
    "telephone": _telephone,
    "watercraft": _watercraft,
}
