"""Tests of the procedural ShapeNet-like shape generator (models.shapes)."""

from __future__ import annotations

import numpy as np
import pytest

from disn_cli import conventions as cv
from models import data
from models.shapes import CATEGORIES, SYNSET_IDS, airplane, bench, cabinet, chair, lamp, make_shape, shape_rng, table
from models.shapes.builder import Assembly
from models.shapes.materials import GLASS
from models.shapes.registry import (
    FIRST_EXTENDED_SEED,
    SECOND_EXTENDED_GENERATORS,
    SECOND_EXTENDED_SEED,
    THIRD_EXTENDED_GENERATORS,
    THIRD_EXTENDED_SEED,
)

SEEDS = (0, 1, 2, 3)
#: More seeds for the cheap orientation rules, so that most variants of a family are hit.
RULE_SEEDS = tuple(range(16))

_cache: dict[tuple[str, int], object] = {}


def shape(category: str, seed: int):
    key = (category, seed)
    if key not in _cache:
        _cache[key] = make_shape(category, seed)
    return _cache[key]


ALL = [(c, s) for c in CATEGORIES for s in SEEDS]


def test_categories_and_synsets():
    assert CATEGORIES == (
        "airplane",
        "bench",
        "cabinet",
        "car",
        "chair",
        "display",
        "freeform",
        "lamp",
        "loudspeaker",
        "rifle",
        "sofa",
        "table",
        "telephone",
        "watercraft",
    )
    assert set(SYNSET_IDS) == set(CATEGORIES)
    shapenet = {c: v for c, v in SYNSET_IDS.items() if c != "freeform"}
    assert all(len(v) == 8 and v.isdigit() for v in shapenet.values())
    assert len(set(SYNSET_IDS.values())) == len(CATEGORIES)
    assert SYNSET_IDS["chair"] == "03001627"
    assert SYNSET_IDS["airplane"] == "02691156"
    assert SYNSET_IDS["car"] == "02958343"
    assert SYNSET_IDS["table"] == "04379243"


def test_unknown_category():
    with pytest.raises(ValueError):
        make_shape("giraffe", 0)


@pytest.mark.parametrize("category,seed", ALL)
def test_watertight_single_volume(category, seed):
    m = shape(category, seed)
    assert m.is_watertight
    assert m.is_volume
    assert m.body_count == 1  # one connected solid, no floating parts
    assert 50 < len(m.faces) < 30000
    assert m.volume > 0


@pytest.mark.parametrize("category,seed", ALL)
def test_normalised(category, seed):
    m = shape(category, seed)
    v, f = np.asarray(m.vertices), np.asarray(m.faces)
    assert abs(np.linalg.norm(v, axis=1).max() - 1.0) < 1e-6
    tri = v[f]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    centroid = (tri.mean(axis=1) * area[:, None]).sum(0) / area.sum()
    assert np.abs(centroid).max() < 1e-6
    centre, scale = cv.normalization(v, f)
    assert np.abs(centre).max() < 1e-6 and abs(scale - 1.0) < 1e-6


@pytest.mark.parametrize("category,seed", ALL)
def test_face_colours(category, seed):
    m = shape(category, seed)
    fc = np.asarray(m.visual.face_colors)
    assert fc.shape == (len(m.faces), 4)
    assert fc.dtype == np.uint8
    assert (fc[:, 3] == 255).all()
    assert len(np.unique(fc[:, :3], axis=0)) >= 2  # several materials per object


@pytest.mark.parametrize("category", CATEGORIES)
def test_deterministic_and_seed_dependent(category):
    a, b = make_shape(category, 7), make_shape(category, 7)
    assert np.array_equal(a.vertices, b.vertices)
    assert np.array_equal(a.faces, b.faces)
    assert np.array_equal(a.visual.face_colors, b.visual.face_colors)
    c = make_shape(category, 8)
    assert a.vertices.shape != c.vertices.shape or not np.allclose(a.vertices, c.vertices)
    assert a.metadata["category"] == category
    assert a.metadata["synset_id"] == SYNSET_IDS[category]
    assert a.metadata["seed"] == 7


def test_rng_uses_category_and_seed():
    x = shape_rng("chair", 3).random(4)
    assert np.array_equal(x, shape_rng("chair", 3).random(4))
    assert not np.array_equal(x, shape_rng("table", 3).random(4))
    assert not np.array_equal(x, shape_rng("chair", 4).random(4))


def _band(v, axis, lo_frac, hi_frac):
    """Vertices whose coordinate on `axis` lies in [lo_frac, hi_frac] of the extent."""
    a, b = v[:, axis].min(), v[:, axis].max()
    t = (v[:, axis] - a) / (b - a)
    return v[(t >= lo_frac) & (t <= hi_frac)]


@pytest.mark.parametrize("category", ["chair", "table", "bench", "sofa", "cabinet"])
@pytest.mark.parametrize("seed", SEEDS)
def test_furniture_stands_on_a_broad_base(category, seed):
    v = np.asarray(shape(category, seed).vertices)
    ext = np.ptp(v, axis=0)
    assert ext[1] > 0.2  # not a flat slab
    floor = v[v[:, 1] < v[:, 1].min() + 0.02]
    foot = np.ptp(floor[:, [0, 2]], axis=0)
    assert (foot > 0.25 * ext[[0, 2]]).all()  # legs / base spread under the object


@pytest.mark.parametrize("seed", SEEDS)
def test_table_top_is_highest_and_widest(seed):
    v = np.asarray(shape("table", seed).vertices)
    top = v[v[:, 1] > v[:, 1].max() - 0.02]
    assert (np.ptp(top[:, [0, 2]], axis=0) > 0.8 * np.ptp(v[:, [0, 2]], axis=0)).all()


@pytest.mark.parametrize("seed", RULE_SEEDS)
def test_chair_back_is_behind(seed):
    v = np.asarray(make_shape("chair", seed).vertices)
    assert v[np.argmax(v[:, 1]), 0] < 0  # the top of the back is on the -X side
    upper = _band(v, 1, 0.8, 1.0)
    assert upper[:, 0].mean() < 0


@pytest.mark.parametrize("seed", RULE_SEEDS)
def test_car_nose_is_lower_than_tail(seed):
    v = np.asarray(make_shape("car", seed).vertices)
    nose, tail = _band(v, 0, 0.85, 1.0), _band(v, 0, 0.0, 0.15)
    assert nose[:, 1].max() < tail[:, 1].max()
    assert np.ptp(v[:, 0]) > 1.5 * np.ptp(v[:, 2])  # long axis along X


@pytest.mark.parametrize("seed", RULE_SEEDS)
def test_airplane_nose_forward_tail_up(seed):
    v = np.asarray(make_shape("airplane", seed).vertices)
    assert v[np.argmax(v[:, 1]), 0] < 0  # the fin tip (highest point) is aft
    nose = _band(v, 0, 0.97, 1.0)
    assert np.ptp(nose[:, 2]) < 0.4 * np.ptp(v[:, 2])  # a nose (or propeller), not a wing
    assert np.ptp(v[:, 2]) > 0.5  # wings span along Z


@pytest.mark.parametrize("seed", RULE_SEEDS)
def test_rifle_muzzle_forward(seed):
    v = np.asarray(make_shape("rifle", seed).vertices)
    muzzle, butt = _band(v, 0, 0.92, 1.0), _band(v, 0, 0.0, 0.08)
    assert np.ptp(muzzle[:, 1]) < np.ptp(butt[:, 1])


@pytest.mark.parametrize("seed", RULE_SEEDS[:8])
def test_display_screen_faces_front(seed):
    m = make_shape("display", seed)
    fc = np.asarray(m.visual.face_colors)[:, :3]
    glass = (fc == np.array(GLASS)).all(axis=1)
    assert glass.any()
    n = (m.face_normals[glass] * m.area_faces[glass, None]).sum(0)
    assert n[0] > 0.5 * np.linalg.norm(n)


NEW_SUBTYPES = {
    "chair": ("wire/", "stool/"),
    "table": ("/hairpin", "/xbase"),
    "lamp": ("desk/gooseneck", "table/cage"),
    "bench": ("aframe/", "rods/"),
}


def _new_subtype_seeds(category: str, count: int = 6) -> list[int]:
    found = []
    for seed in range(FIRST_EXTENDED_SEED, FIRST_EXTENDED_SEED + 200):
        variant = shape(category, seed).metadata["variant"]
        if any(mark in variant for mark in NEW_SUBTYPES[category]):
            found.append(seed)
        if len(found) == count:
            break
    return found


@pytest.mark.parametrize("category", sorted(NEW_SUBTYPES))
def test_extended_subtypes_are_valid_solids(category):
    seeds = _new_subtype_seeds(category)
    assert len(seeds) == 6
    marks = set()
    for seed in seeds:
        m = shape(category, seed)
        assert m.is_watertight and m.is_volume and m.body_count == 1
        assert abs(np.linalg.norm(m.vertices, axis=1).max() - 1.0) < 1e-6
        assert len(np.unique(np.asarray(m.visual.face_colors)[:, :3], axis=0)) >= 2
        assert not data.is_heldout_family(category, m.metadata["variant"])  # new sub-types are trained on
        marks |= {mark for mark in NEW_SUBTYPES[category] if mark in m.metadata["variant"]}
        if category != "lamp":
            v = np.asarray(m.vertices)
            ext = np.ptp(v, axis=0)
            floor = v[v[:, 1] < v[:, 1].min() + 0.02]
            assert (np.ptp(floor[:, [0, 2]], axis=0) > 0.25 * ext[[0, 2]]).all()
    assert marks == set(NEW_SUBTYPES[category])


@pytest.mark.parametrize("category", sorted(NEW_SUBTYPES))
def test_seeds_below_the_extension_keep_their_shapes(category):
    for seed in (0, 7, FIRST_EXTENDED_SEED - 1):
        a, b = make_shape(category, seed), make_shape(category, seed, extended=False)
        assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
    assert make_shape("car", FIRST_EXTENDED_SEED).metadata["variant"]  # no extension: the own generator


#: The second extension's sub-types (seeds >= SECOND_EXTENDED_SEED), by variant prefix.
SECOND_SUBTYPES = {
    "bench": ("upholstered/", "beam/", "garden/"),
    "cabinet": ("hutch/",),
    "chair": ("shell/", "rocking/", "stool/block", "club/", "wing/"),
    "lamp": ("chandelier/", "desk/banker", "floor/pole/"),
    "table": ("side/",),
}
#: The third extension's sub-types (seeds >= THIRD_EXTENDED_SEED), by variant prefix.
THIRD_SUBTYPES = {
    "lamp": ("floor/tree/", "table/globe/", "floor/track/"),
    "table": ("waterfall/", "ctable/", "tiered/", "sawhorse"),
}
#: Each furniture tier: its first seed, generators and sub-types.
FURNITURE_TIERS = {
    2: (SECOND_EXTENDED_SEED, SECOND_EXTENDED_GENERATORS, SECOND_SUBTYPES),
    3: (THIRD_EXTENDED_SEED, THIRD_EXTENDED_GENERATORS, THIRD_SUBTYPES),
}
#: Sub-types whose tallest part (a chair's back, a hutch's upper cabinet) stands at the rear.
HIGH_AT_THE_REAR = ("shell/", "rocking/", "club/", "wing/", "hutch/", "beam/", "garden/")


def _first_of_each_subtype(category, first_seed, marks, per_mark=3) -> list:
    """The first ``per_mark`` shapes from ``first_seed`` on whose variant starts with each mark
    (asserting that 200 seeds hold them all)."""
    found: dict[str, list] = {mark: [] for mark in marks}
    for seed in range(first_seed, first_seed + 200):
        m = shape(category, seed)
        for mark, got in found.items():
            if m.metadata["variant"].startswith(mark) and len(got) < per_mark:
                got.append(m)
        if all(len(got) == per_mark for got in found.values()):
            break
    assert all(len(got) == per_mark for got in found.values()), {k: len(v) for k, v in found.items()}
    return [m for got in found.values() for m in got]


def _bodies_when_rebuilt(generator, category, mesh) -> int:
    """The bodies of ``mesh``'s shape rebuilt by ``generator`` keeping every body (make_shape keeps
    the largest), so a part left floating shows."""
    assembly = Assembly()
    generator(shape_rng(category, mesh.metadata["seed"]), assembly)
    assembly.largest_body_only = False
    return sum(piece.volume() > 1e-7 for piece in assembly.manifold()[0].decompose())


@pytest.mark.parametrize(
    ("tier", "category"), [(tier, c) for tier, (_, _, subtypes) in FURNITURE_TIERS.items() for c in sorted(subtypes)]
)
def test_extension_subtypes_are_valid_solids_standing_on_the_floor(tier, category):
    first_seed, generators, subtypes = FURNITURE_TIERS[tier]
    for m in _first_of_each_subtype(category, first_seed, subtypes[category]):
        assert m.is_watertight and m.is_volume and m.body_count == 1
        assert abs(np.linalg.norm(m.vertices, axis=1).max() - 1.0) < 1e-6
        assert not data.is_heldout_family(category, m.metadata["variant"])
        assert "sled" not in m.metadata["variant"]  # no near relative of the held-out sled chairs
        assert _bodies_when_rebuilt(generators[category], category, m) == 1  # no part left floating, dropped
        v = np.asarray(m.vertices)
        ext = np.ptp(v, axis=0)
        floor = v[v[:, 1] < v[:, 1].min() + 0.02]
        assert (np.ptp(floor[:, [0, 2]], axis=0) > 0.25 * ext[[0, 2]]).all()
        if m.metadata["variant"].startswith(HIGH_AT_THE_REAR):  # the front faces +X
            high = v[v[:, 1] > v[:, 1].max() - 0.1 * ext[1]]
            assert high[:, 0].mean() < v[:, 0].mean()


#: The airplanes' second-extension sub-types (no first tier: seeds below 300 are :func:`airplane.build`).
SECOND_AIRPLANE_SUBTYPES = ("biplane/", "highwing/", "glider", "twinboom/")


def test_second_extension_airplanes_are_one_solid_nose_forward_wings_along_z():
    for m in _first_of_each_subtype("airplane", SECOND_EXTENDED_SEED, SECOND_AIRPLANE_SUBTYPES):
        assert m.is_watertight and m.is_volume and m.body_count == 1
        assert not data.is_heldout_family("airplane", m.metadata["variant"])  # no fighter
        # every strut, boom and float is attached
        assert _bodies_when_rebuilt(SECOND_EXTENDED_GENERATORS["airplane"], "airplane", m) == 1
        v = np.asarray(m.vertices)
        ext = np.ptp(v, axis=0)
        assert ext[2] > 1.5 * ext[1] and ext[0] > 2 * ext[1]  # flat: wings along Z, fuselage along X
        nose = _band(v, 0, 0.97, 1.0)
        assert np.ptp(nose[:, 2]) < 0.4 * ext[2]  # a nose or propeller at +X, not a wing


@pytest.mark.parametrize("category", sorted(SECOND_EXTENDED_GENERATORS))
def test_seeds_below_the_second_extension_keep_their_shapes(category):
    first_tier = {
        "airplane": airplane.build,
        "bench": bench.build_extended,
        "cabinet": cabinet.build,
        "chair": chair.build_extended,
        "lamp": lamp.build_extended,
        "table": table.build_extended,
    }[category]
    for seed in (FIRST_EXTENDED_SEED, SECOND_EXTENDED_SEED - 1):
        assembly = Assembly()
        variant = first_tier(shape_rng(category, seed), assembly)
        a, b = make_shape(category, seed), assembly.build()
        assert a.metadata["variant"] == variant
        assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)


@pytest.mark.parametrize("category", sorted(THIRD_EXTENDED_GENERATORS))
def test_seeds_below_the_third_extension_keep_their_shapes(category):
    for seed in (SECOND_EXTENDED_SEED, THIRD_EXTENDED_SEED - 1):
        assembly = Assembly()
        variant = SECOND_EXTENDED_GENERATORS[category](shape_rng(category, seed), assembly)
        a, b = make_shape(category, seed), assembly.build()
        assert a.metadata["variant"] == variant
        assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
