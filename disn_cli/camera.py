"""Camera matrices and projection (numpy only).  Frames and units: see :mod:`disn_cli.conventions`.

A camera is a pair (K (3, 3), RT (3, 4)): ``pixel ~ K @ (R @ p + t)`` for a point p in the object
frame.  The 3D-R2N2 parametrisation (azimuth, elevation, in-plane rotation, distance ratio) and
the paper's "more variation" one (the same plus an object shift) both reduce to this pair.
"""

from __future__ import annotations

import numpy as np

from disn_cli import conventions as cv


def look_at_rotation(camera_centre: np.ndarray, target: np.ndarray | None = None) -> np.ndarray:
    """(3, 3) world->camera rotation of a camera at ``camera_centre`` looking at ``target``.

    Rows are the camera's right, down and forward axes in the object frame (x right, y down,
    z forward), with the object frame's +Y projecting upwards in the image.
    """
    target = np.zeros(3) if target is None else np.asarray(target, dtype=np.float64)
    forward = target - np.asarray(camera_centre, dtype=np.float64)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, cv.UP_AXIS)
    norm = np.linalg.norm(right)
    if norm < 1e-9:
        raise ValueError("camera looks straight up or down; look-at is undefined")
    right /= norm
    down = np.cross(forward, right)
    return np.stack([right, down, forward])


def camera_centre(azimuth_deg: float, elevation_deg: float, distance_ratio: float) -> np.ndarray:
    """(3,) camera position in the object frame for the 3D-R2N2 parametrisation."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    d = cv.CAMERA_DISTANCE_UNIT * distance_ratio
    return d * np.array([np.cos(el) * np.cos(az), np.sin(el), np.cos(el) * np.sin(az)])


def from_r2n2(
    azimuth_deg: float,
    elevation_deg: float,
    inplane_deg: float,
    distance_ratio: float,
    image_size: int = cv.IMAGE_SIZE_PX,
    shift: np.ndarray | None = None,
    object_scale: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """(K (3, 3), RT (3, 4)) for a 3D-R2N2 metadata row, optionally with an object shift.

    The camera sits at ``1.75 * distance_ratio`` from the origin at the given azimuth/elevation
    and looks at the origin; the in-plane angle rolls the image about the optical axis.
    ``object_scale`` and ``shift`` (3,) place the object in the view frame as
    ``object_scale * p + shift`` (the paper's "hard" views shift the object off-centre); RT then
    maps an object-frame point p to camera space as R (object_scale p + shift) + t.  Raw
    ShapeNet v1 coordinates use scale 1; this project's normalised objects use
    ``conventions.VIEW_SCALE``.
    """
    centre = camera_centre(azimuth_deg, elevation_deg, distance_ratio)
    rotation = look_at_rotation(centre)
    if inplane_deg:
        a = np.radians(inplane_deg)
        roll = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
        rotation = roll @ rotation
    translation = -rotation @ centre
    if shift is not None:
        translation = translation + rotation @ np.asarray(shift, dtype=np.float64)
    RT = np.concatenate([object_scale * rotation, translation[:, None]], axis=1)
    return cv.intrinsics(image_size), RT


#: Tolerance of the rotation check: |R R^T - I| per entry, R = RT[:, :3] / its scale.
ORTHONORMAL_TOLERANCE = 1e-3
#: Largest condition number of K accepted (focal lengths and principal point of any real camera
#: are far below; 1e300 or a zero focal length are not).
MAX_K_CONDITION = 1e9


def camera_problem(K: np.ndarray, RT: np.ndarray) -> str | None:
    """What makes (K, RT) unusable, in words, or None: non-finite values, K not invertible (or
    not of the form [[fx, s, cx], [0, fy, cy], [0, 0, 1]] up to scale), RT[:, :3] not a positive
    scale times a rotation, or the object's centre (the origin) not in front of the camera."""
    K = np.asarray(K, dtype=np.float64)
    RT = np.asarray(RT, dtype=np.float64)
    if not (np.isfinite(K).all() and np.isfinite(RT).all()):
        return "camera has non-finite values"
    with np.errstate(all="ignore"):
        if K[2, 2] == 0 or np.abs(K[2, :2]).max() > 1e-9 * abs(K[2, 2]) or abs(K[1, 0]) > 1e-9 * abs(K[2, 2]):
            return "K is not an intrinsic matrix (last row must be 0 0 1, K[1][0] 0)"
        Kn = K / K[2, 2]
        if not (Kn[0, 0] > 0 and Kn[1, 1] > 0):
            return "K has a zero or negative focal length"
        cond = np.linalg.cond(Kn)
        if not (np.isfinite(cond) and cond < MAX_K_CONDITION):
            return "K is singular or ill-conditioned"
        M = RT[:, :3]
        det = float(np.linalg.det(M))
        if not (np.isfinite(det) and det > 0):
            return "RT's rotation part is singular or a reflection"
        scale = det ** (1.0 / 3.0)
        R = M / scale
        if not np.abs(R @ R.T - np.eye(3)).max() <= ORTHONORMAL_TOLERANCE:
            return "RT's rotation part is not a rotation times a scale"
        if not RT[2, 3] > 0:
            return "the object is behind the camera (RT's depth of the origin is not positive)"
    return None


def to_camera(points: np.ndarray, RT: np.ndarray) -> np.ndarray:
    """(N, 3) object-frame points -> (N, 3) camera-frame points."""
    return np.asarray(points) @ RT[:, :3].T + RT[:, 3]


def project(points: np.ndarray, K: np.ndarray, RT: np.ndarray) -> np.ndarray:
    """(N, 3) object-frame points -> (N, 2) pixel coordinates (u right, v down)."""
    cam = to_camera(points, RT)
    uvw = cam @ K.T
    return uvw[:, :2] / uvw[:, 2:3]


def unproject(pixels: np.ndarray, depth: np.ndarray, K: np.ndarray, RT: np.ndarray) -> np.ndarray:
    """(N, 2) pixels and (N,) camera-space depths (z) -> (N, 3) object-frame points."""
    pixels = np.asarray(pixels, dtype=np.float64)
    rays = np.concatenate([pixels, np.ones((len(pixels), 1))], axis=1) @ np.linalg.inv(K).T
    cam = rays * np.asarray(depth, dtype=np.float64)[:, None]
    return (cam - RT[:, 3]) @ np.linalg.inv(RT[:, :3]).T  # RT[:, :3] = s R need not be orthonormal


def look_at_params(RT: np.ndarray, object_scale: float = 1.0) -> dict:
    """Azimuth, elevation (deg), distance ratio and in-plane roll (deg) of a look-at camera.

    Inverse of :func:`from_r2n2` without shift: reads the camera centre C = -R^T t in the view
    frame (``object_scale`` as given to :func:`from_r2n2`).
    """
    rotation, translation = RT[:, :3] / object_scale, RT[:, 3]
    centre = -rotation.T @ translation
    d = float(np.linalg.norm(centre))
    elevation = float(np.degrees(np.arcsin(np.clip(centre[1] / d, -1, 1))))
    azimuth = float(np.degrees(np.arctan2(centre[2], centre[0]))) % 360.0
    upright = look_at_rotation(centre)
    roll = rotation @ upright.T  # in-plane rotation about z
    inplane = float(np.degrees(np.arctan2(roll[1, 0], roll[0, 0])))
    return {
        "azimuth_deg": azimuth,
        "elevation_deg": elevation,
        "inplane_deg": inplane,
        "distance_ratio": d / cv.CAMERA_DISTANCE_UNIT,
    }


def read_r2n2_metadata(path) -> list[tuple[float, float, float, float]]:
    """Rows of a 3D-R2N2 ``rendering_metadata.txt``: (azimuth, elevation, in-plane, ratio).

    The fifth column is not the field of view used by the renderer and is ignored.
    """
    rows = []
    for line in open(path, encoding="utf-8").read().splitlines():
        fields = line.split()
        if not fields:
            continue
        if len(fields) < 4:
            raise ValueError(f"{path}: a metadata row needs at least 4 numbers, got {line!r}")
        rows.append(tuple(float(x) for x in fields[:4]))
    return rows
