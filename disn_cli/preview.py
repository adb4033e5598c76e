"""A picture of a reconstruction: the model's input beside the mesh seen from its camera
(estimated, or given with ``--camera``) and from two other sides.  numpy + pillow only (a
z-buffered point-splat renderer: dense surface samples are splatted with depth test and Lambert
shading), so it needs no extra.
"""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw

from disn_cli import camera
from disn_cli import conventions as cv

PANEL_PX = 256


def render_mesh(
    vertices: np.ndarray,
    faces: np.ndarray,
    K: np.ndarray,
    RT: np.ndarray,
    size_px: int,
    colors: np.ndarray | None = None,
    samples: int = 250_000,
    seed: int = 0,
) -> np.ndarray:
    """(size, size, 3) uint8 picture of a mesh through (K, RT) on white.

    vertices (V, 3) object frame, faces (F, 3); colors (V, 3|4) uint8 or None (grey).
    """
    v = np.asarray(vertices, np.float64)
    tri = v[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = np.linalg.norm(cross, axis=1)
    normals = cross / np.maximum(area[:, None], 1e-12)
    rng = np.random.default_rng(seed)
    n = min(samples, max(len(faces) * 4, 10000))
    pick = rng.choice(len(faces), n, p=area / area.sum()) if area.sum() > 0 else np.zeros(0, int)
    r1, r2 = rng.random((2, len(pick)))
    s = np.sqrt(r1)
    w = np.stack([1 - s, s * (1 - r2), s * r2], axis=1)
    points = np.einsum("nk,nkd->nd", w, tri[pick])
    cam = camera.to_camera(points, RT)
    uv = camera.project(points, K, RT)
    R = RT[:, :3] / np.linalg.norm(RT[0, :3])
    n_cam = normals[pick] @ R.T
    view = cam / np.linalg.norm(cam, axis=1, keepdims=True)
    facing = np.einsum("ij,ij->i", n_cam, view)
    n_cam[facing > 0] *= -1  # two-sided
    light = np.array([0.3, -0.6, -0.75])
    light /= np.linalg.norm(light)
    shade = 0.35 + 0.65 * np.clip(n_cam @ light, 0, None)
    if colors is not None:
        c = np.asarray(colors)[:, :3].astype(np.float64) / 255.0
        base = np.einsum("nk,nkd->nd", w, c[faces[pick]])
    else:
        base = np.full((len(pick), 3), 0.75)
    rgb = np.clip(base * shade[:, None], 0, 1)
    ij = np.floor(uv).astype(np.int64)
    ok = (ij[:, 0] >= 0) & (ij[:, 0] < size_px) & (ij[:, 1] >= 0) & (ij[:, 1] < size_px) & (cam[:, 2] > 0)
    ij, z, rgb = ij[ok], cam[ok, 2], rgb[ok]
    flat = ij[:, 1] * size_px + ij[:, 0]
    order = np.lexsort((z, flat))  # per pixel, nearest first
    flat, rgb = flat[order], rgb[order]
    first = np.ones(len(flat), bool)
    first[1:] = flat[1:] != flat[:-1]
    img = np.ones((size_px * size_px, 3))
    img[flat[first]] = rgb[first]
    return (img.reshape(size_px, size_px, 3) * 255).round().astype(np.uint8)


#: The second panel's label per ``Result.camera_source``.
CAMERA_LABELS = {"estimated": "estimated camera", "file": "given camera", "given": "given camera"}


def preview_picture(result) -> Image.Image:
    """[model input | mesh from the reconstruction's camera | two other views]; the second
    panel says whether that camera was estimated or given (``--camera``)."""
    m = result.mesh
    size = PANEL_PX
    scale_k = size / result.prepared.model_rgb.shape[0]
    K = result.K.copy()
    K[:2] *= scale_k
    seen = (result.prepared.model_rgb * 255).round().astype(np.uint8)
    panels = [Image.fromarray(seen).resize((size, size), Image.BICUBIC)]
    verts = m.vertices
    panels.append(Image.fromarray(render_mesh(verts, m.faces, K, result.RT, size, m.vertex_colors)))
    params = camera.look_at_params(result.RT, cv.VIEW_SCALE)
    for d_az in (90.0, 200.0):
        K2, RT2 = camera.from_r2n2(
            params["azimuth_deg"] + d_az, 25.0, 0.0, 0.9, image_size=size, object_scale=cv.VIEW_SCALE
        )
        panels.append(Image.fromarray(render_mesh(verts, m.faces, K2, RT2, size, m.vertex_colors)))
    sheet = Image.new("RGB", (size * len(panels), size + 18), "white")
    draw = ImageDraw.Draw(sheet)
    labels = ("input", CAMERA_LABELS.get(result.camera_source, "camera"), "side", "back")
    for i, (p, label) in enumerate(zip(panels, labels)):
        sheet.paste(p, (i * size, 18))
        draw.text((i * size + 4, 3), label, fill="black")
    return sheet


def preview_bytes(result) -> bytes:
    """The preview picture as PNG bytes."""
    from disn_cli.output import png_bytes

    return png_bytes(preview_picture(result))


def write_preview(result, path, force: bool = True) -> None:
    """Write the preview PNG atomically (:mod:`disn_cli.output`)."""
    from disn_cli.output import write_atomic

    write_atomic(path, preview_bytes(result), "preview", force=force)
