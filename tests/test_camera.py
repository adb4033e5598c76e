"""The camera model against real 3D-R2N2 renderings, and its round trips."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from disn_cli import camera
from disn_cli import conventions as cv

CAR = Path(__file__).resolve().parents[1].parent / "shared/data/camera_convention/pixel2mesh_car_02958343_1a0bc9ab"


@pytest.mark.skipif(not CAR.exists(), reason="shared 3D-R2N2 car not present")
def test_r2n2_car_points_project_inside_alpha_of_every_view():
    points = np.loadtxt(CAR / "model.xyz")[:, :3]
    rows = camera.read_r2n2_metadata(CAR / "rendering" / "rendering_metadata.txt")
    assert len(rows) == 24
    for i, row in enumerate(rows):
        K, RT = camera.from_r2n2(*row)
        alpha = np.asarray(Image.open(CAR / "rendering" / f"{i:02d}.png"))[:, :, 3] > 0
        ij = np.floor(camera.project(points, K, RT)).astype(int)
        ok = (ij >= 0).all(1) & (ij < alpha.shape[0]).all(1)
        inside = np.zeros(len(points), bool)
        inside[ok] = alpha[ij[ok, 1], ij[ok, 0]]
        assert inside.mean() >= 0.99, f"view {i}: {inside.mean():.3f}"


@pytest.mark.skipif(not CAR.exists(), reason="shared 3D-R2N2 car not present")
def test_negated_azimuth_is_wrong():
    """The test above can fail: a wrong convention scores far below 99 %."""
    points = np.loadtxt(CAR / "model.xyz")[:, :3]
    row = camera.read_r2n2_metadata(CAR / "rendering" / "rendering_metadata.txt")[0]
    K, RT = camera.from_r2n2(-row[0], *row[1:])
    alpha = np.asarray(Image.open(CAR / "rendering" / "00.png"))[:, :, 3] > 0
    ij = np.clip(np.floor(camera.project(points, K, RT)).astype(int), 0, 136)
    assert alpha[ij[:, 1], ij[:, 0]].mean() < 0.95


def test_intrinsics_are_the_fixed_ones():
    K = cv.intrinsics(137)
    assert K[0, 0] == pytest.approx(149.84375) and K[0, 2] == 68.5
    assert cv.intrinsics(224)[0, 0] == pytest.approx(245.0)


def test_origin_projects_to_centre_and_up_is_up():
    K, RT = camera.from_r2n2(30, 25, 0, 0.8)
    assert np.allclose(camera.project(np.zeros((1, 3)), K, RT), [[68.5, 68.5]])
    top = camera.project(np.array([[0.0, 0.3, 0.0]]), K, RT)
    assert top[0, 1] < 68.5  # +Y is up in the image (v down)


def test_shift_moves_the_object_off_centre():
    K, RT = camera.from_r2n2(0, 0, 0, 1.0, image_size=224, shift=np.array([0.0, 0.2, 0.0]), object_scale=cv.VIEW_SCALE)
    uv = camera.project(np.zeros((1, 3)), K, RT)
    assert uv[0, 1] < 112 - 10  # shifted up
    assert uv[0, 0] == pytest.approx(112)


@settings(max_examples=60, deadline=None)
@given(
    az=st.floats(0, 360),
    el=st.floats(-60, 60),
    ratio=st.floats(0.5, 1.2),
    inplane=st.floats(-30, 30),
    scale=st.sampled_from([1.0, 0.5]),
)
def test_look_at_params_round_trip(az, el, ratio, inplane, scale):
    K, RT = camera.from_r2n2(az, el, inplane, ratio, object_scale=scale)
    p = camera.look_at_params(RT, scale)
    assert np.isclose((p["azimuth_deg"] - az + 180) % 360 - 180, 0, atol=1e-6)
    assert p["elevation_deg"] == pytest.approx(el, abs=1e-6)
    assert p["distance_ratio"] == pytest.approx(ratio, rel=1e-9)
    assert p["inplane_deg"] == pytest.approx(inplane, abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3), st.floats(0, 360), st.floats(0, 45), st.floats(0.6, 1.0))
def test_project_unproject_round_trip(point, az, el, ratio):
    K, RT = camera.from_r2n2(az, el, 0, ratio, object_scale=cv.VIEW_SCALE)
    p = np.array([point])
    depth = camera.to_camera(p, RT)[:, 2]
    back = camera.unproject(camera.project(p, K, RT), depth, K, RT)
    assert np.allclose(back, p, atol=1e-9)


def test_metadata_parser_rejects_short_rows(tmp_path):
    f = tmp_path / "m.txt"
    f.write_text("10 20\n")
    with pytest.raises(ValueError):
        camera.read_r2n2_metadata(f)
