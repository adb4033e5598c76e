"""The category-free shapes (models.shapes.freeform): valid solids, every grammar reachable,
deterministic, thin parts present, the held-out grammar."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from disn_cli import conventions as cv
from models.data import HELDOUT_FAMILIES, split_of_shape
from models.shapes import CATEGORIES, SYNSET_IDS, make_shape, shape_rng
from models.shapes.builder import pick
from models.shapes.freeform import GRAMMARS


def _drawn_grammar(seed: int) -> str:
    """The grammar make_shape("freeform", seed) draws: the first draw of its random stream."""
    return pick(shape_rng("freeform", seed), list(GRAMMARS))


def _first_seeds() -> dict[str, int]:
    first: dict[str, int] = {}
    for seed in range(200):
        first.setdefault(_drawn_grammar(seed), seed)
    return first


FIRST_SEED = _first_seeds()
_cache: dict[int, trimesh.Trimesh] = {}


def shape(seed: int) -> trimesh.Trimesh:
    if seed not in _cache:
        _cache[seed] = make_shape("freeform", seed)
    return _cache[seed]


def test_registered_like_a_category():
    assert "freeform" in CATEGORIES and SYNSET_IDS["freeform"] == "freeform"
    assert HELDOUT_FAMILIES["freeform"] == ("equals", "arch")
    assert split_of_shape("freeform", 0, "arch") == "heldout"
    assert split_of_shape("freeform", 9, "ladder") == "test"


def test_every_grammar_is_reachable():
    assert set(FIRST_SEED) == set(GRAMMARS)
    for name, seed in FIRST_SEED.items():
        assert shape(seed).metadata["variant"] == name


@pytest.mark.parametrize("seed", list(range(24)) + sorted(FIRST_SEED.values()))
def test_watertight_single_normalised_solid(seed):
    m = shape(seed)
    assert m.is_watertight and m.is_volume and m.volume > 0
    assert m.body_count == 1
    assert 50 < len(m.faces) < 30000
    v, f = np.asarray(m.vertices), np.asarray(m.faces)
    assert abs(np.linalg.norm(v, axis=1).max() - 1.0) < 1e-6
    centre, scale = cv.normalization(v, f)
    assert np.abs(centre).max() < 1e-6 and abs(scale - 1.0) < 1e-6
    colours = np.asarray(m.visual.face_colors)
    assert colours.shape == (len(f), 4) and (colours[:, 3] == 255).all()
    assert len(np.unique(colours[:, :3], axis=0)) >= 2
    assert m.metadata["category"] == "freeform" and m.metadata["variant"] == _drawn_grammar(seed)


def test_deterministic_per_seed():
    a, b = make_shape("freeform", 5), make_shape("freeform", 5)
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
    assert np.array_equal(a.visual.face_colors, b.visual.face_colors)
    c = make_shape("freeform", 6)
    assert a.vertices.shape != c.vertices.shape or not np.allclose(a.vertices, c.vertices)


def _thickness(mesh: trimesh.Trimesh, count: int = 1500) -> np.ndarray:
    """Local thickness at random surface points: the distance along the inward normal to the
    next surface (normalised units); points whose ray escapes are left out."""
    points, faces = trimesh.sample.sample_surface(mesh, count, seed=0)
    normals = mesh.face_normals[faces]
    origins = points - normals * 1e-5
    hits, rays, _ = mesh.ray.intersects_location(origins, -normals, multiple_hits=False)
    return np.linalg.norm(hits - origins[rays], axis=1)


def test_thin_parts_are_present():
    """Rods and plates of 0.02-0.07 nominal stay under 0.04 after normalisation in many shapes."""
    thin = [np.mean(_thickness(shape(seed)) < 0.04) for seed in range(24)]
    assert sum(share > 0.1 for share in thin) >= 6, thin


SHELL_SEEDS = [seed for seed in range(200) if _drawn_grammar(seed) == "shell_cutouts"][:6]


@pytest.mark.parametrize("seed", SHELL_SEEDS)
def test_shell_cavity_is_open_to_the_top(seed):
    """A shell's cavity shows in every view: the points beside its axis at mid-height are
    outside the solid and the ray straight up from them leaves the object (no lid, and a box's
    rim is a frame). A closed cavity would be the image of a solid."""
    m = shape(seed)
    lo, hi = m.bounds
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    for offset in (0.3, -0.3):  # beside the axis: a bucket's handle crosses the opening on it
        point = np.array([[centre[0], centre[1], centre[2] + offset * half[2]]])
        assert not m.contains(point)[0]
        hits, _, _ = m.ray.intersects_location(point, np.array([[0.0, 1.0, 0.0]]))
        assert len(hits) == 0, f"seed {seed}: the cavity is closed above"


FRAME_SEEDS = [seed for seed in range(200) if _drawn_grammar(seed) == "frame_panels"][:8]


@pytest.mark.parametrize("seed", FRAME_SEEDS)
def test_frame_is_open_on_top(seed):
    """A frame's inside shows in every view: rays straight down over most of a 3 x 3 grid inside
    its footprint pass the top without meeting a plate (they meet a shelf, the bottom or nothing
    well below it; a divider may take a row of the grid). A closed top would make a frame whose
    sides facing the camera are closed the image of a solid box."""
    m = shape(seed)
    lo, hi = m.bounds
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    grid = [(centre[0] + u * half[0], centre[2] + w * half[2]) for u in (-0.3, 0, 0.3) for w in (-0.3, 0, 0.3)]
    origins = np.array([[x, hi[1] + 0.1, z] for x, z in grid])
    hits, rays, _ = m.ray.intersects_location(origins, np.tile([0.0, -1.0, 0.0], (len(grid), 1)), multiple_hits=False)
    depth = np.full(len(grid), np.inf)  # below the top, as a share of the object's height
    depth[rays] = (hi[1] - hits[:, 1]) / (hi[1] - lo[1])
    assert np.count_nonzero(depth > 0.08) >= 6, f"seed {seed}: closed on top, depths {np.round(depth, 3)}"
