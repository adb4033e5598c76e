"""Geometric primitives as manifold3d solids, in the nominal units of the shape builders.

Boxes, cylinders and cones, spheres and ellipsoids, hulls, capsules, swept tubes, square posts,
beams, extrusions of 2-D polygons, solids of revolution, rounded boxes, tori, lofts through
rings and airfoil wings.  Every function returns a ``manifold3d.Manifold`` (watertight by
construction); points are (3,) in the object frame (+Y up, front towards +X), rotations (3, 3).
"""

from __future__ import annotations

from collections.abc import Sequence

import manifold3d as m3d
import numpy as np

Manifold = m3d.Manifold


CrossSection = m3d.CrossSection


EVEN_ODD = m3d.FillRule.EvenOdd


ROUND_JOIN = m3d.JoinType.Round


Vec = Sequence[float] | np.ndarray


def vec(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)


def rot_x(deg: float) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=np.float64)


def rot_y(deg: float) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=np.float64)


def rot_z(deg: float) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=np.float64)


def transformed(m: Manifold, R: np.ndarray | None = None, t: Vec = (0.0, 0.0, 0.0)) -> Manifold:
    R = np.eye(3) if R is None else np.asarray(R, dtype=np.float64)
    return m.transform(np.concatenate([R, vec(t)[:, None]], axis=1))


def frame_along(d: np.ndarray) -> np.ndarray:
    """Rotation whose third column is the unit vector d."""
    z = d / np.linalg.norm(d)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)


def box(c: Vec, s: Vec, R: np.ndarray | None = None) -> Manifold:
    """Box of size s centred at c, optionally rotated by R about its centre."""
    return transformed(Manifold.cube(tuple(float(x) for x in s), True), R, c)


def box_span(lo: Vec, hi: Vec) -> Manifold:
    lo, hi = vec(lo), vec(hi)
    return box((lo + hi) / 2, np.abs(hi - lo))


def cyl(p0: Vec, p1: Vec, r0: float, r1: float | None = None, seg: int = 16) -> Manifold:
    """Cylinder / cone frustum from p0 (radius r0) to p1 (radius r1)."""
    p0, p1 = vec(p0), vec(p1)
    d = p1 - p0
    L = float(np.linalg.norm(d))
    m = Manifold.cylinder(L, float(r0), float(r0 if r1 is None else r1), int(seg))
    return transformed(m, frame_along(d), p0)


def cyl_axis(c: Vec, axis: str, length: float, r: float, r1: float | None = None, seg=16) -> Manifold:
    """Centred cylinder along a coordinate axis ('x', 'y' or 'z')."""
    c = vec(c)
    e = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}[axis]
    return cyl(c - e * length / 2, c + e * length / 2, r, r1, seg)


def sphere(c: Vec, r: float, seg: int = 16) -> Manifold:
    return Manifold.sphere(float(r), int(seg)).translate(tuple(vec(c)))


def ellipsoid(c: Vec, radii: Vec, seg: int = 16, R: np.ndarray | None = None) -> Manifold:
    m = Manifold.sphere(1.0, int(seg)).scale(tuple(vec(radii)))
    return transformed(m, R, c)


def hull_pts(pts) -> Manifold:
    return Manifold.hull_points(np.asarray(pts, dtype=np.float64))


def capsule(p0: Vec, p1: Vec, r: float, seg: int = 12) -> Manifold:
    return Manifold.batch_hull([sphere(p0, r, seg), sphere(p1, r, seg)])


def tube(points, r: float, seg: int = 10, joints: bool = True) -> Manifold:
    """Swept round tube through a polyline: cylinders with spheres at the joints."""
    pts = [vec(p) for p in points]
    parts = [cyl(a, b, r, r, seg) for a, b in zip(pts[:-1], pts[1:], strict=True)]
    if joints:
        parts += [sphere(p, r, seg) for p in pts[1:-1]]
    return Manifold.batch_boolean(parts, m3d.OpType.Add)


def sq_post(p0: Vec, p1: Vec, s0: float, s1: float | None = None) -> Manifold:
    """Axis-aligned square post (tapered if s1 given) from p0 (side s0) to p1 (side s1)."""
    s1 = s0 if s1 is None else s1
    pts = []
    for p, s in ((vec(p0), s0), (vec(p1), s1)):
        for dx in (-s / 2, s / 2):
            for dz in (-s / 2, s / 2):
                pts.append(p + np.array([dx, 0.0, dz]))
    return hull_pts(pts)


def bar(p0: Vec, p1: Vec, w: float, h: float | None = None) -> Manifold:
    """Rectangular beam between two points (w wide, h high; up-vector kept near +Y)."""
    h = w if h is None else h
    p0, p1 = vec(p0), vec(p1)
    d = p1 - p0
    L = float(np.linalg.norm(d))
    x = d / L
    up = np.array([0.0, 1.0, 0.0]) if abs(x[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    z = np.cross(x, up)
    z /= np.linalg.norm(z)
    y = np.cross(z, x)
    R = np.stack([x, y, z], axis=1)
    return box((p0 + p1) / 2, (L, h, w), R)


def cross_section(poly) -> CrossSection:
    if isinstance(poly, CrossSection):
        return poly
    return CrossSection(as_polygons(poly), EVEN_ODD)


def as_polygons(poly) -> list[np.ndarray]:
    """A polygon ((n, 2) points) or a list of polygons -> list of (n, 2) float arrays."""
    if isinstance(poly, np.ndarray):
        return [poly.astype(np.float64)] if poly.ndim == 2 else [np.asarray(p, np.float64) for p in poly]
    first = poly[0]
    if np.ndim(first) == 1 and len(first) == 2 and np.isscalar(first[0]):
        return [np.asarray(poly, dtype=np.float64)]
    return [np.asarray(p, dtype=np.float64) for p in poly]


# Extrusion planes: polygon coordinates (u, v) -> world, extrusion along the third axis.
PLANE_ROTATIONS = {
    "xy": np.eye(3),  # (u, v) = (x, y), along +z
    "xz": np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),  # (u, v) = (x, z), along +y
    "zy": np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]]),  # (u, v) = (z, y), along +x
}


def extrude(poly, plane: str, lo: float, hi: float) -> Manifold:
    """Extrude polygon(s) given in plane coordinates between lo and hi along the normal axis."""
    if isinstance(poly, CrossSection):
        cs = poly
        if plane == "xz":
            cs = cs.mirror((0.0, 1.0))
    else:
        polys = [p.copy() for p in as_polygons(poly)]
        if plane == "xz":
            for p in polys:
                p[:, 1] *= -1
        cs = cross_section(polys)
    m = cs.extrude(float(hi - lo))
    t = {"xy": (0, 0, lo), "xz": (0, lo, 0), "zy": (hi, 0, 0)}[plane]
    return transformed(m, PLANE_ROTATIONS[plane], t)


# Revolution axes: revolve() makes the profile's y the local z axis.
REVOLVE_ROTATIONS = {
    "z": np.eye(3),
    "y": np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),
    "x": np.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]]),
}


def revolve(profile, axis: str = "y", c: Vec = (0, 0, 0), seg: int = 32) -> Manifold:
    """Solid of revolution of a (radius, height) profile about a coordinate axis through c."""
    m = cross_section(profile).revolve(int(seg))
    return transformed(m, REVOLVE_ROTATIONS[axis], c)


def rrect(w: float, h: float, r: float, seg: int = 16) -> CrossSection:
    """Centred w x h rectangle with rounded corners of radius r."""
    r = float(min(r, w / 2 - 1e-4, h / 2 - 1e-4))
    if r <= 1e-4:
        return CrossSection.square((float(w), float(h)), True)
    return CrossSection.square((float(w - 2 * r), float(h - 2 * r)), True).offset(r, ROUND_JOIN, 2.0, int(seg))


def rbox(c: Vec, s: Vec, r: float, axis: str = "y", seg: int = 16) -> Manifold:
    """Box with its edges parallel to `axis` rounded with radius r."""
    c, s = vec(c), vec(s)
    if axis == "y":
        m = extrude(rrect(s[0], s[2], r, seg), "xz", -s[1] / 2, s[1] / 2)
    elif axis == "z":
        m = extrude(rrect(s[0], s[1], r, seg), "xy", -s[2] / 2, s[2] / 2)
    else:
        m = extrude(rrect(s[2], s[1], r, seg), "zy", -s[0] / 2, s[0] / 2)
    return m.translate(tuple(c))


def softbox(c: Vec, s: Vec, r: float, seg: int = 12, R: np.ndarray | None = None) -> Manifold:
    """Box with all edges and corners rounded (hull of eight corner spheres)."""
    s = vec(s)
    r = float(min(r, *(s / 2 - 1e-4)))
    h = s / 2 - r
    corners = [sphere((sx * h[0], sy * h[1], sz * h[2]), r, seg) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    return transformed(Manifold.batch_hull(corners), R, c)


def torus(c: Vec, R0: float, r: float, axis: str = "y", seg: int = 32, seg_r: int = 10) -> Manifold:
    t = np.linspace(0, 2 * np.pi, seg_r, endpoint=False)
    prof = np.stack([R0 + r * np.cos(t), r * np.sin(t)], axis=1)
    return revolve(prof, axis, c, seg)


def loft(rings: Sequence[np.ndarray]) -> Manifold:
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
    return Manifold(m3d.Mesh64(np.ascontiguousarray(V), np.ascontiguousarray(F.astype(np.uint64))))


def wing(
    chord: float,
    span: float,
    taper: float,
    t_ratio: float,
    sweep_deg: float,
    dihedral_deg: float = 0.0,
    min_t: float = 0.026,
    n: int = 12,
) -> Manifold:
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
    return transformed(m, sh)
