"""Material colours of the shape builders: palettes and randomised tones (RGB 0-255 ints)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from models.shapes.primitives import Vec

RGB = tuple[int, int, int]


WOODS: tuple[RGB, ...] = (
    (214, 181, 135),
    (190, 146, 98),
    (160, 112, 70),
    (128, 84, 52),
    (98, 64, 40),
    (72, 48, 32),
    (228, 204, 165),
    (170, 98, 62),
)


METALS: tuple[RGB, ...] = (
    (176, 178, 184),
    (212, 214, 220),
    (42, 42, 46),
    (112, 114, 120),
    (188, 160, 92),
    (236, 236, 236),
    (150, 104, 76),
)


PLASTICS: tuple[RGB, ...] = (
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


PAINTS: tuple[RGB, ...] = (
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


def clip_rgb(c) -> RGB:
    c = np.clip(np.round(np.asarray(c, dtype=np.float64)), 0, 255).astype(int)
    return int(c[0]), int(c[1]), int(c[2])


def jitter(rng: np.random.Generator, rgb: Vec, amount: float = 10.0) -> RGB:
    return clip_rgb(np.asarray(rgb, dtype=np.float64) + rng.uniform(-amount, amount, 3))


def shaded(rgb: Vec, f: float) -> RGB:
    """Darker (f < 1) or lighter (f > 1) version of a colour."""
    c = np.asarray(rgb, dtype=np.float64)
    return clip_rgb(c * f if f <= 1 else c + (255 - c) * (f - 1))


def hsv(h: float, s: float, v: float) -> RGB:
    i = int(h * 6.0) % 6
    f = h * 6.0 - int(h * 6.0)
    p, q, t = v * (1 - s), v * (1 - f * s), v * (1 - (1 - f) * s)
    r, g, b = [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i]
    return clip_rgb((255 * r, 255 * g, 255 * b))


def wood_rgb(rng) -> RGB:
    return jitter(rng, WOODS[rng.integers(len(WOODS))], 12)


def metal_rgb(rng, kinds: Sequence[int] | None = None) -> RGB:
    kinds = range(len(METALS)) if kinds is None else kinds
    return jitter(rng, METALS[kinds[rng.integers(len(kinds))]], 6)


def plastic_rgb(rng) -> RGB:
    return jitter(rng, PLASTICS[rng.integers(len(PLASTICS))], 8)


def paint_rgb(rng) -> RGB:
    return jitter(rng, PAINTS[rng.integers(len(PAINTS))], 8)


def fabric_rgb(rng) -> RGB:
    if rng.random() < 0.35:  # neutrals: greys, beiges, browns
        return hsv(rng.uniform(0.05, 0.12), rng.uniform(0.0, 0.3), rng.uniform(0.25, 0.85))
    return hsv(rng.random(), rng.uniform(0.2, 0.65), rng.uniform(0.3, 0.8))
