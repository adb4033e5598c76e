"""Headless CPU renderer: Embree ray casting (trimesh + embreex) with Lambert/Blinn-Phong shading.

One call renders one view of a mesh through a camera (K, RT) of :mod:`disn_cli.camera` and
returns the images the paper's own data set has per view: RGBA (transparent background), depth,
normal and albedo.  Anti-aliased by supersampling; alpha is the pixel's coverage.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from trimesh.ray.ray_pyembree import RayMeshIntersector

from disn_cli import camera

#: Rays per pixel side (2 -> 4 rays per pixel).
SUPERSAMPLE = 2


@dataclass
class Lighting:
    """Directional lights in the CAMERA frame (x right, y down, z forward), colours 0..1."""

    key_dir: np.ndarray  # (3,) direction the light travels
    key_rgb: np.ndarray  # (3,)
    fill_dir: np.ndarray
    fill_rgb: np.ndarray
    ambient_rgb: np.ndarray
    specular: float  # Blinn-Phong strength
    shininess: float

    @staticmethod
    def random(rng: np.random.Generator) -> Lighting:
        """Plausible studio lighting: a key from above-front, a weaker fill, some ambient."""

        def direction(elev_deg, azim_deg):
            e, a = np.radians(elev_deg), np.radians(azim_deg)
            # light travels down (+y) and away from the camera (+z)
            d = np.array([np.sin(a) * np.cos(e), np.sin(e), np.cos(a) * np.cos(e)])
            return d / np.linalg.norm(d)

        warm = rng.uniform(0.9, 1.0, 3)
        return Lighting(
            key_dir=direction(rng.uniform(20, 70), rng.uniform(-60, 60)),
            key_rgb=warm * rng.uniform(0.6, 0.85),
            fill_dir=direction(rng.uniform(-10, 40), rng.uniform(-150, 150)),
            fill_rgb=np.full(3, rng.uniform(0.1, 0.3)),
            ambient_rgb=np.full(3, rng.uniform(0.2, 0.35)),
            specular=float(rng.uniform(0.0, 0.3)),
            shininess=float(rng.uniform(8, 64)),
        )

    @staticmethod
    def default() -> Lighting:
        return Lighting(
            key_dir=np.array([0.35, 0.7, 0.62]) / np.linalg.norm([0.35, 0.7, 0.62]),
            key_rgb=np.full(3, 0.75),
            fill_dir=np.array([-0.6, 0.2, 0.77]) / np.linalg.norm([-0.6, 0.2, 0.77]),
            fill_rgb=np.full(3, 0.2),
            ambient_rgb=np.full(3, 0.28),
            specular=0.15,
            shininess=24.0,
        )


class Renderer:
    """Renders one mesh from many cameras; builds the Embree scene once.

    mesh: object-frame triangle mesh with ``visual.face_colors`` (F, 4) uint8 (albedo per face;
    missing colours render light grey).
    """

    def __init__(self, mesh: trimesh.Trimesh):
        self.mesh = mesh
        self.intersector = RayMeshIntersector(mesh)
        colors = None
        if mesh.visual is not None and getattr(mesh.visual, "kind", None) == "face":
            colors = np.asarray(mesh.visual.face_colors)[:, :3]
        if colors is None or len(colors) != len(mesh.faces):
            colors = np.full((len(mesh.faces), 3), 200, np.uint8)
        self.face_albedo = colors.astype(np.float32) / 255.0
        self.face_normals = np.asarray(mesh.face_normals, dtype=np.float64)

    def render(
        self, K: np.ndarray, RT: np.ndarray, size_px: int, lighting: Lighting | None = None
    ) -> dict[str, np.ndarray]:
        """Render a square view of ``size_px``.

        Returns (all (H, W, ...) with v down, u right):
          rgba   (H, W, 4) uint8, straight (not premultiplied) colour, alpha = coverage
          depth  (H, W) float32 camera-space z of the first hit at the pixel centre, 0 = none
          normal (H, W, 3) float32 unit normals in the camera frame, 0 where empty
          albedo (H, W, 3) float32 0..1 surface colour without shading, 0 where empty
        """
        lighting = lighting or Lighting.default()
        s = SUPERSAMPLE
        # sub-pixel sample positions; the centre sample (for depth/normal) when s is odd is
        # approximated by the mean of the s x s samples' hits below.
        offsets = (np.arange(s) + 0.5) / s
        us = (np.arange(size_px)[:, None] + offsets[None, :]).reshape(-1)
        uu, vv = np.meshgrid(us, us)  # (H*s, W*s), v rows
        pix = np.stack([uu.ravel(), vv.ravel()], axis=1)

        rotation = RT[:, :3]
        # RT = [s R | t] with R orthonormal: camera centre in the object frame solves RT [c;1] = 0
        centre = -np.linalg.solve(rotation, RT[:, 3])
        rays_cam = np.concatenate([pix, np.ones((len(pix), 1))], axis=1) @ np.linalg.inv(K).T
        dirs = rays_cam @ np.linalg.inv(rotation).T
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        origins = np.broadcast_to(centre, dirs.shape)

        tri, ray, loc = self.intersector.intersects_id(origins, dirs, multiple_hits=False, return_locations=True)
        n = len(pix)
        hit = np.zeros(n, bool)
        hit[ray] = True

        # shade only the samples that hit (typically a fraction of the image)
        scale = np.linalg.norm(rotation[0])
        R = rotation / scale
        n_hit = self.face_normals[tri] @ R.T
        view_hit = rays_cam[ray] / np.linalg.norm(rays_cam[ray], axis=1, keepdims=True)
        facing = np.einsum("ij,ij->i", n_hit, view_hit)
        n_hit[facing > 0] *= -1  # two-sided shading for open parts of soups
        albedo_hit = self.face_albedo[tri]
        shade = np.tile(lighting.ambient_rgb, (len(ray), 1))
        spec = np.zeros((len(ray), 1))
        for ldir, lrgb in ((lighting.key_dir, lighting.key_rgb), (lighting.fill_dir, lighting.fill_rgb)):
            to_light = -np.asarray(ldir)
            ndl = np.clip(n_hit @ to_light, 0, None)[:, None]
            shade = shade + ndl * lrgb
            half = to_light[None, :] - view_hit
            half /= np.linalg.norm(half, axis=1, keepdims=True)
            ndh = np.clip(np.einsum("ij,ij->i", n_hit, half), 0, None)[:, None]
            spec = spec + lighting.specular * (ndh**lighting.shininess) * (ndl > 0) * lrgb.mean()
        color = np.zeros((n, 3))
        color[ray] = np.clip(albedo_hit * shade + spec, 0, 1)
        normals_cam = np.zeros((n, 3))
        normals_cam[ray] = n_hit
        albedo = np.zeros((n, 3), np.float32)
        albedo[ray] = albedo_hit
        depth = np.zeros(n)
        depth[ray] = camera.to_camera(loc, RT)[:, 2]

        def pool(a, channels):
            a = a.reshape(size_px, s, size_px, s, channels)
            return a.mean(axis=(1, 3))

        coverage = pool(hit.astype(np.float32), 1)[..., 0]
        color_sum = pool(color, 3)
        with np.errstate(invalid="ignore", divide="ignore"):
            straight = np.where(coverage[..., None] > 0, color_sum / coverage[..., None], 0)
        rgba = np.concatenate([straight, coverage[..., None]], axis=-1)
        rgba8 = np.round(np.clip(rgba, 0, 1) * 255).astype(np.uint8)

        # depth/normal/albedo: from the sample nearest the pixel centre that hit (first hit sample)
        hit_grid = hit.reshape(size_px, s, size_px, s)
        pick = np.argmax(hit_grid.transpose(0, 2, 1, 3).reshape(size_px, size_px, s * s), axis=2)
        sub = np.stack(np.unravel_index(pick, (s, s)), axis=-1)
        rows = np.arange(size_px)[:, None] * s + sub[..., 0]
        cols = np.arange(size_px)[None, :] * s + sub[..., 1]
        flat = (rows * size_px * s + cols).ravel()
        any_hit = coverage > 0
        depth_img = np.where(any_hit, depth[flat].reshape(size_px, size_px), 0).astype(np.float32)
        normal_img = (normals_cam[flat].reshape(size_px, size_px, 3) * any_hit[..., None]).astype(np.float32)
        albedo_img = (albedo[flat].reshape(size_px, size_px, 3) * any_hit[..., None]).astype(np.float32)
        return {"rgba": rgba8, "depth": depth_img, "normal": normal_img, "albedo": albedo_img}


def composite(rgba: np.ndarray, background_rgb=(1.0, 1.0, 1.0)) -> np.ndarray:
    """(H, W, 4) uint8 straight RGBA -> (H, W, 3) float32 0..1 over a background colour."""
    a = rgba[..., 3:4].astype(np.float32) / 255.0
    rgb = rgba[..., :3].astype(np.float32) / 255.0
    return rgb * a + np.asarray(background_rgb, np.float32) * (1 - a)


def touches_border(alpha: np.ndarray, margin_px: int = 1) -> bool:
    """True when any pixel within ``margin_px`` of the border has coverage (object cut off)."""
    m = margin_px
    return bool(alpha[:m].any() or alpha[-m:].any() or alpha[:, :m].any() or alpha[:, -m:].any())
