"""Vectorised RGB-D rendering of a robot's camera: z-buffered convex faces, noise, boxes, landmarks.

One piece on purpose (about 680 lines): the steps below share one camera model, one face batch and one
z-buffer per frame, and :class:`Renderer` keeps the precomputed floor and static faces between frames; the
faces themselves are built in :mod:`sim_bridge.faces` and :mod:`sim_bridge.models`.

How a frame is made (:meth:`Renderer.render`)
---------------------------------------------
1. **Floor**: the floor is a plane, so its image is a homography of a top-view
   floor texture (:func:`floor_texture`): one ``cv2.warpPerspective``. Its
   inverse depth per pixel depends only on the camera mounting and is
   precomputed.
2. **Faces**: every convex planar face (walls, props, robots, human limbs; see
   :mod:`sim_bridge.faces`) is transformed into the optical frame in one batch,
   back-face and frustum culled, clipped at the near plane, and filled with
   ``cv2.fillConvexPoly`` inside its bounding box. On a plane the inverse depth
   ``1/z`` is an affine function of the pixel (u, v), so every face gets an exact
   per-pixel depth and a z-buffer test with a few numpy operations on its box.
   Map-derived walls are first culled by a 2D ray cast on the occupancy grid
   (they are taller than the camera, so nothing behind them is visible).
3. **Depth** (optical z, ``uint16`` mm, 0 = no reading, like a RealSense):
   Gaussian noise with the D435 model RMS(z) = z^2 * s / (f * b)
   (:class:`RenderParams` ``subpixel`` s = 0.08, ``baseline_m`` b = 0.050 m,
   f = fx [px]), zero dropouts on depth edges and outside ``min_range_m`` ..
   ``max_range_m``. Noise comes from a seeded bank, cropped at a random offset
   per frame, so frames are cheap and deterministic for a seed.
4. **RGB**: flat Lambert shading from a light direction, optional per-frame
   brightness/white-balance jitter, a light blur and sensor noise.
5. **Ground truth**: a per-pixel object id buffer gives each visible dynamic
   object's tight box and its visible fraction (:class:`GroundTruthBox`).

Pixel convention: pixel column i has its centre at u = i (OpenCV's), with the
projection of :mod:`shared.camera`.

Landmarks: :func:`project_landmarks` turns the 3D BlazePose points of
:func:`sim_bridge.humans.human_landmarks_3d` into MediaPipe-style normalised
``[x, y, z, visibility]`` rows for a camera, using the rendered depth for
occlusion, with configurable noise (:class:`LandmarkNoise`).

Examples
--------
>>> from shared.camera import intrinsics_from_fov
>>> info = intrinsics_from_fov(160, 120, 69.4, mount_height_m=0.9, tilt_down_rad=0.26)
>>> r = Renderer(info, RenderParams(depth_noise=False, rgb_noise_std=0.0, blur=False))
>>> frame = r.render((0.0, 0.0, 0.0), [])
>>> frame.rgb.shape, frame.depth_mm.dtype.name, bool(frame.depth_mm[-1, 80] > 0)
((120, 160, 3), 'uint16', True)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from shared.camera import camera_origin, optical_axes
from shared.messages import CameraInfo
from sim_bridge import landmark_envelope
from sim_bridge.faces import FaceSet, concat, prism
from sim_bridge.static import StaticWorld

LABELS = ("messenger", "package_robot", "person")
WALL_TILE_M = 1.5  # [m] map walls are z-buffered in groups of this size


@dataclass
class RenderParams:
    """Rendering and sensor-noise settings (units in the names)."""

    max_range_m: float = 10.0  # depth beyond reads 0 (D435 practical range)
    min_range_m: float = 0.2  # depth nearer reads 0
    depth_noise: bool = True
    subpixel: float = 0.08  # D435 subpixel disparity RMS
    baseline_m: float = 0.050  # stereo baseline
    edge_dropout: float = 0.5  # probability that a pixel on a depth edge reads 0
    edge_rel_jump: float = 0.05  # relative inverse-depth jump that makes a depth edge
    rgb_noise_std: float = 3.0  # [grey levels]
    blur: bool = True  # 3x3 Gaussian blur of RGB (optics)
    ambient: float = 0.6
    diffuse: float = 0.45
    light_dir: tuple[float, float, float] = (0.35, 0.2, 0.9)  # map frame, towards the light
    jitter: float = 0.0  # 0..1: per-frame brightness/white-balance/light jitter amplitude
    background_rgb: tuple[int, int, int] = (105, 108, 115)  # above the horizon, nothing modelled
    near_m: float = 0.05  # near clipping plane (optical z)
    cull_range_m: float = 20.0  # map walls farther than this are not drawn
    cull_rays: int = 320
    min_box_pixels: int = 30  # ground-truth boxes with fewer visible pixels are dropped
    min_visible_fraction: float = 0.05

    def __post_init__(self) -> None:
        _check_numbers(self, "render", skip=("depth_noise", "blur", "light_dir", "background_rgb"))
        if not 0 < self.min_range_m < self.max_range_m <= 65.0:
            raise ValueError("render: need 0 < min_range_m < max_range_m <= 65")
        if not 0.0 <= self.edge_dropout <= 1.0 or not 0.0 <= self.jitter <= 1.0:
            raise ValueError("render: edge_dropout and jitter must lie in [0, 1]")
        if self.subpixel < 0 or self.baseline_m <= 0 or self.rgb_noise_std < 0 or self.near_m <= 0:
            raise ValueError("render: subpixel, rgb_noise_std >= 0 and baseline_m, near_m > 0 needed")
        if len(tuple(self.light_dir)) != 3 or len(tuple(self.background_rgb)) != 3:
            raise ValueError("render: light_dir and background_rgb need 3 values")
        if int(self.cull_rays) < 8:
            raise ValueError("render: cull_rays must be >= 8")


def _check_numbers(obj, what: str, skip: tuple[str, ...] = ()) -> None:
    """Every field of a parameter dataclass (but ``skip``) must be a finite number."""
    import dataclasses

    for f in dataclasses.fields(obj):
        if f.name in skip:
            continue
        v = getattr(obj, f.name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{what}: {f.name} must be a finite number, not {v!r}")


@dataclass
class GroundTruthBox:
    """A visible dynamic object in a frame: tight box of its visible pixels [px]."""

    label: str
    name: str
    x1: float
    y1: float
    x2: float
    y2: float
    visible_fraction: float  # visible pixels / pixels it would cover unoccluded (approx.)
    pixels: int
    distance_m: float  # optical depth of the object's centre


@dataclass
class CameraFrame:
    rgb: np.ndarray  # (H, W, 3) uint8
    depth_mm: np.ndarray | None  # (H, W) uint16, 0 = no reading; None for an RGB-only camera
    boxes: list[GroundTruthBox] = field(default_factory=list)
    object_ids: np.ndarray | None = None  # (H, W) uint8, 0 = static/background, k = objects[k-1]
    depth_true_m: np.ndarray | None = None  # (H, W) float32, noiseless optical depth (inf = none)


@dataclass
class DynamicObject:
    """A robot or person to draw this frame: its faces (map frame), label and name."""

    label: str  # one of LABELS (or "" for clutter that gets no box)
    name: str
    faces: FaceSet
    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)  # map frame [m], for the box's distance


def world_to_optical(pose: tuple[float, float, float], info: CameraInfo) -> tuple[np.ndarray, np.ndarray]:
    """(A, t) with ``p_optical = A @ (p_map - t)`` for a robot at map pose (x, y, yaw)."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    axes = optical_axes(info.tilt_down_rad)
    return axes @ rz.T, np.array([x, y, 0.0]) + rz @ camera_origin(info)


def floor_texture(static: StaticWorld, res_m: float = 0.02,
                  seed: int = 0) -> tuple[np.ndarray, tuple[float, float, float]]:
    """Top-view RGB floor texture of the world and its placement (x_min, y_max, res_m).

    Concrete with low-frequency mottling, 1 m tile seams, and the world's floor markings.
    Texture row 0 is at ``y_max`` (image convention).
    """
    rng = np.random.default_rng(seed)
    margin = 2.0
    x0, y0 = static.x_min - margin, static.y_min - margin
    x1, y1 = static.x_max + margin, static.y_max + margin
    w, h = int(math.ceil((x1 - x0) / res_m)), int(math.ceil((y1 - y0) / res_m))
    small = rng.normal(0.0, 1.0, (max(2, h // 40), max(2, w // 40))).astype(np.float32)
    mottle = cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)
    fine = cv2.resize(rng.normal(0.0, 1.0, (max(2, h // 4), max(2, w // 4))).astype(np.float32), (w, h))
    base = np.array([150.0, 148.0, 140.0], dtype=np.float32)
    grey = (1.0 + 0.06 * mottle + 0.03 * fine)[..., None] * base
    tex = np.clip(grey, 0, 255).astype(np.uint8)
    # tile seams every metre
    xs = x0 + (np.arange(w) + 0.5) * res_m
    ys = y1 - (np.arange(h) + 0.5) * res_m
    seam_x = np.abs(xs - np.round(xs)) < res_m * 0.75
    seam_y = np.abs(ys - np.round(ys)) < res_m * 0.75
    tex[:, seam_x] = (tex[:, seam_x] * 0.8).astype(np.uint8)
    tex[seam_y, :] = (tex[seam_y, :] * 0.8).astype(np.uint8)
    for poly, colour in static.floor_markings:
        pts = np.stack([(poly[:, 0] - x0) / res_m, (y1 - poly[:, 1]) / res_m], axis=1)
        cv2.fillConvexPoly(tex, np.round(pts * 16).astype(np.int32), tuple(int(c) for c in colour), cv2.LINE_AA, 4)
    return tex, (x0, y1, res_m)


def static_faces(static: StaticWorld) -> tuple[FaceSet, np.ndarray, FaceSet, np.ndarray]:
    """Faces of a static world: grid-culled map walls (with per-box face offsets) and the other props
    with a z-buffer group id per face. Parts of one named object (``rack:shelf0``, ``rack:bin00`` ...)
    share a group (painter's order inside it); each wall is its own group."""
    walls, props, offsets, groups = [], [], [0], []
    group_ids: dict[str, int] = {}
    for b in static.boxes:
        fs = prism(b.footprint(), b.z0, b.z1, b.colour)
        if static.box_index_grid is not None and b.name.startswith("map:"):
            # map walls are drawn in groups of nearby boxes (tiles of WALL_TILE_M): far fewer
            # z-buffer passes, and painter's order inside a small tile is right in practice
            fs.obj[:] = 0
            walls.append(fs)
            offsets.append(offsets[-1] + fs.count)
        else:
            key = b.name if b.name.startswith("wall:") else b.name.split(":")[0]
            gid = group_ids.setdefault(key, len(group_ids))
            props.append(fs)
            groups.append(np.full(fs.count, gid, np.int64))
    group = np.concatenate(groups) if groups else np.zeros(0, np.int64)
    return concat(walls), np.asarray(offsets, dtype=np.int64), concat(props), group


class Renderer:
    """Renders one camera (fixed intrinsics and mounting) in a given static world.

    Parameters
    ----------
    info : CameraInfo
        Intrinsics and mounting (``shared.camera`` frames).
    params : RenderParams
    static : StaticWorld, optional
        Static geometry; ``None`` renders an endless floor only.
    seed : int
        Seed of the noise banks (frames are deterministic for a seed and frame rng).
    extra_static : FaceSet, optional
        More static faces (e.g. packages).
    """

    def __init__(self, info: CameraInfo, params: RenderParams | None = None, static: StaticWorld | None = None,
                 seed: int = 0, extra_static: FaceSet | None = None, texture=None) -> None:
        self.info = info
        self.p = params or RenderParams()
        self.static = static
        self.W, self.H = int(info.width), int(info.height)
        self.u = np.arange(self.W, dtype=np.float32)
        self.v = np.arange(self.H, dtype=np.float32)
        # rays (optical frame, z = 1) and the floor's inverse depth
        axes = optical_axes(info.tilt_down_rad)
        h = camera_origin(info)[2]
        ray_y = (self.v - info.cy) / info.fy  # optical y of the z=1 ray, per row
        # robot-frame z component of each ray direction: axes.T @ [rx, ry, 1]; axes[:,2] are the z parts
        dz = axes[0, 2] * ((self.u - info.cx) / info.fx)[None, :] + axes[1, 2] * ray_y[:, None] + axes[2, 2]
        # a ray point at optical depth z has height h + z*dz; it meets the floor at z = -h/dz
        with np.errstate(divide="ignore"):
            self.floor_inv = np.where(dz < -1e-6, -dz / max(h, 1e-6), 0.0).astype(np.float32)
        floor_rows = np.flatnonzero(self.floor_inv[:, 0] > 0)
        self.horizon_row = int(floor_rows[0]) if floor_rows.size else self.H
        self.floor_inv[: self.horizon_row] = 0.0
        # noise banks (cropped at random offsets per frame)
        rng = np.random.default_rng(seed)
        self._pad = 64
        self._k3 = np.ones((3, 3), np.uint8)
        bank_shape = (self.H + self._pad, self.W + self._pad)
        self._gauss = rng.standard_normal(bank_shape, dtype=np.float32)
        self._gauss *= self.p.subpixel / (info.fx * self.p.baseline_m)  # D435: RMS(z) = z^2 * s / (f * b)
        self._dropout = np.where(rng.random(bank_shape, dtype=np.float32) < self.p.edge_dropout,
                                 255, 0).astype(np.uint8)
        self._zeros = np.zeros((self.H, self.W), np.float32)
        self._template = np.empty((self.H, self.W, 3), np.uint8)
        self._template[:] = np.asarray(self.p.background_rgb, np.uint8)
        self._rgb_noise = np.clip(rng.normal(128.0, max(self.p.rgb_noise_std, 1e-6), bank_shape + (3,)),
                                  0, 255).astype(np.uint8)
        # static geometry
        if static is not None:
            self.walls, self.wall_offsets, props, groups = static_faces(static)
        else:
            self.walls, self.wall_offsets, props, groups = (FaceSet.empty(), np.zeros(1, np.int64),
                                                            FaceSet.empty(), np.zeros(0, np.int64))
        if extra_static is not None and extra_static.count:
            # extra static faces come in blocks of whole prisms; group them by their object field
            groups = np.concatenate([groups, 5_000_000 + extra_static.obj.astype(np.int64)])
            props = concat([props, FaceSet(extra_static.verts, extra_static.colours,
                                           np.zeros(extra_static.count, np.int32), extra_static.normals)])
        self.props, self.prop_groups = props, groups
        self.wall_tile = np.zeros(0, np.int64)
        if static is not None and static.box_index_grid is not None:
            centres = np.array([[b.cx, b.cy] for b in static.boxes if b.name.startswith("map:")]).reshape(-1, 2)
            tiles = np.floor(centres / WALL_TILE_M).astype(np.int64)
            self.wall_tile = tiles[:, 0] * 100_000 + tiles[:, 1]
        if texture is None and static is not None:
            texture = floor_texture(static, seed=seed)
        self.texture = texture
        self.profile: dict[str, list[float]] | None = None
        self._cull: tuple[np.ndarray, int, int] | None = None
        self._cull_steps = np.zeros(0, np.float32)
        self._lap_t = 0.0

    # -- helpers ------------------------------------------------------------------------------

    def _shade(self, faces: FaceSet, light: np.ndarray) -> np.ndarray:
        lam = np.clip(faces.normals @ light, 0.0, 1.0)
        # faces facing away from the light still get some sky light from above
        k = self.p.ambient + self.p.diffuse * lam + 0.08 * faces.normals[:, 2]
        return np.clip(faces.colours * k[:, None].astype(np.float32), 0, 255)

    def _visible_walls(self, pose, A, t) -> tuple[FaceSet, np.ndarray]:
        """Faces of the map walls hit by a fan of 2D rays from the camera (others are hidden), and their groups."""
        st = self.static
        none = (FaceSet.empty(), np.zeros(0, np.int64))
        if st is None or st.box_index_grid is None or self.walls.count == 0:
            return none
        occ = st.occupancy
        res = occ.resolution
        # azimuth span of the image in the map frame (the corners of a tilted camera reach widest)
        info = self.info
        us = np.array([0, info.width - 1, 0, info.width - 1, 0, info.width - 1], dtype=float)
        vs = np.array([0, 0, info.height - 1, info.height - 1, info.cy, info.cy], dtype=float)
        rays = np.stack([(us - info.cx) / info.fx, (vs - info.cy) / info.fy, np.ones_like(us)], axis=1) @ A
        az = np.arctan2(rays[:, 1], rays[:, 0])
        rel = (az - pose[2] + np.pi) % (2 * np.pi) - np.pi
        lo, hi = rel.min() - 0.05, rel.max() + 0.05
        angles = (pose[2] + np.linspace(lo, hi, self.p.cull_rays)).astype(np.float32)
        # march in cell units on a zero-padded copy of the grid (no bounds checks); the padding
        # is as wide as the cull range, so every sample lands inside it
        flat, wp, pad = self._cull_grid()
        c0 = (t[0] - occ.origin_x) / res + pad
        r0 = (t[1] - occ.origin_y) / res + pad
        steps = self._cull_steps
        cols = (np.cos(angles)[:, None] * steps[None, :] + np.float32(c0)).astype(np.int32)
        rows = (np.sin(angles)[:, None] * steps[None, :] + np.float32(r0)).astype(np.int32)
        rows *= wp
        rows += cols
        ids = np.take(flat, rows)
        hit = ids > 0
        first = np.argmax(hit, axis=1)
        pick = ids[np.arange(len(angles)), first]
        boxes = np.unique(pick[pick > 0])
        if boxes.size == 0:
            return none
        starts, ends = self.wall_offsets[boxes - 1], self.wall_offsets[boxes]
        counts = ends - starts
        first_out = np.cumsum(counts) - counts  # where each box's faces start in the output
        idx = np.arange(int(counts.sum())) + np.repeat(starts - first_out, counts)
        grp = np.repeat(1_000_000 + self.wall_tile[boxes - 1], counts)
        w = self.walls
        return FaceSet(w.verts[idx], w.colours[idx], w.obj[idx], w.normals[idx]), grp

    def _cull_grid(self) -> tuple[np.ndarray, int, int]:
        if self._cull is None:
            grid = self.static.box_index_grid
            res = self.static.occupancy.resolution
            pad = int(math.ceil(self.p.cull_range_m / res)) + 2
            padded = np.zeros((grid.shape[0] + 2 * pad, grid.shape[1] + 2 * pad), np.int32)
            padded[pad:pad + grid.shape[0], pad:pad + grid.shape[1]] = grid
            self._cull = (padded.ravel(), padded.shape[1], pad)
            self._cull_steps = np.arange(0.5, self.p.cull_range_m / res, 0.9, dtype=np.float32)
        return self._cull

    # -- main ------------------------------------------------------------------------------

    def _lap(self, name: str | None) -> None:
        """Per-section timing when ``self.profile`` is a dict (the benchmark's breakdown) [ms of thread CPU]."""
        if self.profile is None:
            return
        now = time.thread_time()
        if name is not None:
            self.profile.setdefault(name, []).append((now - self._lap_t) * 1000.0)
        self._lap_t = now

    def render(self, pose: tuple[float, float, float], objects: list[DynamicObject],
               rng: np.random.Generator | None = None, want_truth_depth: bool = False,
               want_depth: bool = True) -> CameraFrame:
        """Render the camera of a robot at map pose ``(x, y, yaw)`` with ``objects`` in view.

        ``want_depth=False`` (an RGB-only camera) skips the depth image (``depth_mm`` is None).
        """
        p, info, W, H = self.p, self.info, self.W, self.H
        rng = rng if rng is not None else np.random.default_rng(0)
        A, t = world_to_optical(pose, info)
        light = np.asarray(p.light_dir, dtype=float)
        gain = np.ones(3)
        if p.jitter > 0:
            light = light + rng.normal(0.0, 0.4 * p.jitter, 3)
            light[2] = abs(light[2]) + 0.2
            gain = (1.0 + rng.normal(0.0, 0.15 * p.jitter)) * (1.0 + rng.normal(0.0, 0.05 * p.jitter, 3))
        light /= np.linalg.norm(light)

        self._lap(None)
        # 1. floor (rows below the horizon; the camera has no roll, so the horizon is a row)
        inv = self.floor_inv.copy()
        h0 = self.horizon_row
        rgb = self._template.copy()  # background above the horizon
        if h0 < H:
            if self.texture is not None:
                # warped at half resolution and scaled up: the floor is the blurriest part of a frame anyway
                tex, (tx0, ty1, tres) = self.texture
                fh, fw = (H - h0 + 1) // 2, (W + 1) // 2
                sy = (H - h0) / fh  # ~2; half-res pixel j covers full-res rows h0 + sy*j ...
                hmg = self._floor_homography(pose, tx0, ty1, tres) @ np.array(
                    [[W / fw, 0, 0.5 * (W / fw - 1)], [0, sy, h0 + 0.5 * (sy - 1)], [0, 0, 1]])
                half = cv2.warpPerspective(tex, hmg, (fw, fh), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                           borderMode=cv2.BORDER_CONSTANT, borderValue=(120, 118, 112))
                cv2.resize(half, (W, H - h0), dst=rgb[h0:], interpolation=cv2.INTER_LINEAR)
            else:
                rgb[h0:] = (150, 148, 140)
        ids = np.zeros((H, W), np.uint8)

        self._lap("floor")
        # 2. faces
        labelled = [o for o in objects]
        dyn = []
        for k, o in enumerate(labelled, start=1):
            f = o.faces
            dyn.append(FaceSet(f.verts, f.colours, np.full(f.count, min(k, 255), np.int32), f.normals))
        walls, wall_groups = self._visible_walls(pose, A, t)
        self._lap("cull")
        faces = concat([self.props, walls] + dyn)
        group = np.concatenate([self.prop_groups, wall_groups] +
                               [np.full(f.count, 10_000_000 + k, np.int64) for k, f in enumerate(dyn)])
        own = np.zeros(len(labelled) + 1, np.int64)
        bbox = np.array([[W, H, -1, -1]] * (len(labelled) + 1), dtype=np.int64)
        if faces.count:
            self._draw_faces(faces, group, A, t, light, inv, rgb, ids, own, bbox)

        self._lap("raster")
        # 3. depth
        with np.errstate(divide="ignore"):
            z = 1.0 / inv  # inf where nothing was hit
        z_true = z.copy() if want_truth_depth else None
        oy, ox = int(rng.integers(0, self._pad)), int(rng.integers(0, self._pad))
        np.minimum(z, 1000.0, out=z)
        if not want_depth:
            pass
        elif p.depth_noise:
            zn = z * z
            zn *= self._gauss[oy:oy + H, ox:ox + W]  # the bank is pre-scaled: RMS(z) = z^2 s / (f b)
            zn += z
            # dropouts where depth jumps (stereo occlusion shadows, mixed pixels): the 3x3 min of the
            # inverse depth is below (1 - jump) times its max
            hi = cv2.dilate(inv, self._k3)
            hi *= 1.0 - p.edge_rel_jump
            edge = cv2.compare(cv2.erode(inv, self._k3), hi, cv2.CMP_LT)
            edge = cv2.bitwise_and(edge, self._dropout[oy:oy + H, ox:ox + W])
            cv2.copyTo(self._zeros, edge, zn)
        else:
            zn = z
        if want_depth:
            zn = cv2.threshold(zn, p.max_range_m, 0.0, cv2.THRESH_TOZERO_INV)[1]
            zn = cv2.threshold(zn, p.min_range_m, 0.0, cv2.THRESH_TOZERO)[1]
            depth_mm = cv2.multiply(zn, 1000.0, dtype=cv2.CV_16U)  # [mm], rounded
        else:
            depth_mm = None

        self._lap("depth")
        # 4. rgb post
        if p.blur:
            rgb = cv2.GaussianBlur(rgb, (3, 3), 0)
        if not np.allclose(gain, 1.0):
            rgb = cv2.multiply(rgb, (float(gain[0]), float(gain[1]), float(gain[2]), 0.0))
        if p.rgb_noise_std > 0:
            noise = self._rgb_noise[oy:oy + H, ox:ox + W]
            rgb = cv2.addWeighted(rgb, 1.0, noise, 1.0, -128.0)

        self._lap("rgb")
        # 5. ground truth boxes
        boxes = []
        for k, o in enumerate(labelled, start=1):
            if not o.label or k > 255 or bbox[k, 2] < 0:
                continue
            x0, y0, x1, y1 = bbox[k]
            sub = ids[y0:y1, x0:x1] == k
            n = int(np.count_nonzero(sub))
            if n < p.min_box_pixels:
                continue
            frac = min(1.0, n / max(own[k], 1))
            if frac < p.min_visible_fraction:
                continue
            rows = np.flatnonzero(sub.any(axis=1))
            cols = np.flatnonzero(sub.any(axis=0))
            c_opt = A @ (np.asarray(o.centre, float) - t)
            boxes.append(GroundTruthBox(o.label, o.name, float(x0 + cols[0]), float(y0 + rows[0]),
                                        float(x0 + cols[-1] + 1), float(y0 + rows[-1] + 1), frac, n, float(c_opt[2])))
        self._lap("boxes")
        return CameraFrame(rgb=rgb, depth_mm=depth_mm, boxes=boxes, object_ids=ids, depth_true_m=z_true)

    def _floor_homography(self, pose, tx0: float, ty1: float, tres: float) -> np.ndarray:
        """Homography from image pixels to floor-texture pixels."""
        info = self.info
        axes = optical_axes(info.tilt_down_rad)
        kinv = np.array([[1 / info.fx, 0, -info.cx / info.fx], [0, 1 / info.fy, -info.cy / info.fy], [0, 0, 1]])
        a = axes.T @ kinv  # pixel -> robot-frame ray direction
        ox, _, oz = camera_origin(info)
        hr = np.array([[oz, 0, -ox], [0, oz, 0], [0, 0, -1.0]]) @ np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1.0]]) @ a
        # rows of a: d_x, d_y, d_z; floor point = o - oz/d_z * d  ->  homogeneous (oz*d_x - ox*d_z, oz*d_y, -d_z)
        x, y, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        wm = np.array([[c, -s, x], [s, c, y], [0, 0, 1.0]])
        tm = np.array([[1 / tres, 0, -tx0 / tres - 0.5], [0, -1 / tres, ty1 / tres - 0.5], [0, 0, 1.0]])
        return tm @ wm @ hr

    def _draw_faces(self, faces: FaceSet, group: np.ndarray, A, t, light, inv, rgb, ids, own, bbox) -> None:
        """Z-buffer the faces into ``inv``/``rgb``/``ids``, one bounding box per group of faces.

        Faces of a group (one static box, one robot, one person) are labelled into a
        small label image far-to-near (painter's order inside the group), then the whole
        group is depth-tested against the buffer at once with per-pixel plane depths.
        """
        p, info, W, H = self.p, self.info, self.W, self.H
        vc = (faces.verts - t) @ A.T  # (F, 4, 3) optical
        nc = faces.normals @ A.T
        facing = np.einsum("ij,ij->i", nc, vc[:, 0]) < -1e-9
        z = vc[..., 2]
        keep = facing & (z.max(axis=1) > p.near_m)
        if not keep.any():
            return
        vc, nc, z = vc[keep], nc[keep], z[keep]
        colours = self._shade(FaceSet(faces.verts[keep], faces.colours[keep], faces.obj[keep], faces.normals[keep]),
                              light)
        obj, group = faces.obj[keep], group[keep]
        zc = np.maximum(z, p.near_m)
        u = info.fx * vc[..., 0] / zc + info.cx
        v = info.fy * vc[..., 1] / zc + info.cy
        clipped = z.min(axis=1) < p.near_m
        outside = ((u < 0).all(1) | (u > W - 1).all(1) | (v < 0).all(1) | (v > H - 1).all(1)) & ~clipped
        sel = np.flatnonzero(~outside)
        if sel.size == 0:
            return
        # far to near inside each group
        order = sel[np.lexsort((-z[sel].mean(axis=1), group[sel]))]
        vc, nc, u, v, clipped = vc[order], nc[order], u[order], v[order], clipped[order]
        colours, obj, group = colours[order], obj[order], group[order]
        n = len(order)
        d = np.einsum("ij,ij->i", nc, vc[:, 0])
        # 1/z = (n_x*(u-cx)/fx + n_y*(v-cy)/fy + n_z) / d, as LUTs indexed by label (0 = none)
        lut_a = np.zeros(n + 1, np.float32)
        lut_b = np.zeros(n + 1, np.float32)
        lut_c = np.zeros(n + 1, np.float32)
        lut_a[1:] = nc[:, 0] / (info.fx * d)
        lut_b[1:] = nc[:, 1] / (info.fy * d)
        lut_c[1:] = (nc[:, 2] - nc[:, 0] * info.cx / info.fx - nc[:, 1] * info.cy / info.fy) / d
        lut_rgb = np.zeros((n + 1, 3), np.uint8)
        lut_rgb[1:] = colours.astype(np.uint8)
        polys: list[np.ndarray | None] = list(np.round(np.stack([u, v], axis=2) * 16.0).astype(np.int32))
        umin, umax, vmin, vmax = u.min(1), u.max(1), v.min(1), v.max(1)
        for i in np.flatnonzero(clipped):
            poly = _clip_near(vc[i], p.near_m)
            if poly is None:
                polys[i] = None
                continue
            pu = info.fx * poly[:, 0] / poly[:, 2] + info.cx
            pv = info.fy * poly[:, 1] / poly[:, 2] + info.cy
            # (no clamping near the image: that would bend edges; just keep the fixed-point coordinates in range)
            pu, pv = np.clip(pu, -2e5, 2e5), np.clip(pv, -2e5, 2e5)
            polys[i] = np.round(np.stack([pu, pv], axis=1) * 16.0).astype(np.int32)
            umin[i], umax[i], vmin[i], vmax[i] = pu.min(), pu.max(), pv.min(), pv.max()
        bx0 = np.clip(np.floor(umin), 0, W).astype(np.int64)
        bx1 = np.clip(np.ceil(umax) + 1, 0, W).astype(np.int64)
        by0 = np.clip(np.floor(vmin), 0, H).astype(np.int64)
        by1 = np.clip(np.ceil(vmax) + 1, 0, H).astype(np.int64)
        drawable = [q is not None and ok for q, ok in zip(polys, ((bx1 > bx0) & (by1 > by0)).tolist(), strict=True)]
        # groups, cut into chunks of at most 255 faces (labels inside a chunk are uint8 for cv2.LUT)
        cuts = np.flatnonzero(np.diff(group)) + 1
        bounds = np.concatenate([[0], cuts, [n]]).tolist()
        chunks = [(c, min(c + 255, e)) for b0, e in zip(bounds[:-1], bounds[1:], strict=True)
                  for c in range(b0, e, 255)]
        uu, vv = self.u, self.v
        self._lap("setup")
        loc_a, loc_b, loc_c = (np.zeros(256, np.float32) for _ in range(3))
        loc_rgb = np.zeros((256, 1, 3), np.uint8)
        for s0, s1 in chunks:
            x0, x1 = int(bx0[s0:s1].min()), int(bx1[s0:s1].max())
            y0, y1 = int(by0[s0:s1].min()), int(by1[s0:s1].max())
            if x1 <= x0 or y1 <= y0:
                continue
            h, w = y1 - y0, x1 - x0
            lab = np.zeros((h, w), np.uint8)
            off = (-16 * x0, -16 * y0)
            for j in range(s0, s1):
                if drawable[j]:
                    cv2.fillPoly(lab, [polys[j]], j - s0 + 1, cv2.LINE_8, 4, off)
            sub = inv[y0:y1, x0:x1]
            rsub = rgb[y0:y1, x0:x1]
            m = s1 - s0
            if m == 1:  # one face: its plane and colour are scalars
                i = s0 + 1
                iz = (lut_a[i] * uu[x0:x1] + lut_c[i]) + (lut_b[i] * vv[y0:y1])[:, None]
                colour = np.empty((h, w, 3), np.uint8)
                colour[:] = lut_rgb[i]
            else:
                loc_a[1:m + 1], loc_b[1:m + 1], loc_c[1:m + 1] = (lut_a[s0 + 1:s1 + 1], lut_b[s0 + 1:s1 + 1],
                                                                  lut_c[s0 + 1:s1 + 1])
                loc_rgb[1:m + 1, 0] = lut_rgb[s0 + 1:s1 + 1]
                iz = cv2.LUT(lab, loc_a)
                iz *= uu[x0:x1]
                ivb = cv2.LUT(lab, loc_b)
                ivb *= vv[y0:y1, None]
                iz += ivb
                iz += cv2.LUT(lab, loc_c)
                colour = cv2.LUT(cv2.merge((lab, lab, lab)), loc_rgb)
            # OpenCV's masked ops are much faster than numpy's where= (and write into the views in place)
            win = cv2.bitwise_and(cv2.compare(iz, sub, cv2.CMP_GT), cv2.compare(lab, 0, cv2.CMP_GT))
            cv2.copyTo(iz, win, sub)
            cv2.copyTo(colour, win, rsub)
            k = int(obj[s0])
            if k:
                cv2.copyTo(np.full((h, w), min(k, 255), np.uint8), win, ids[y0:y1, x0:x1])
                own[k] += int(cv2.countNonZero(lab))
                bb = bbox[k]
                bb[0], bb[1], bb[2], bb[3] = min(bb[0], x0), min(bb[1], y0), max(bb[2], x1), max(bb[3], y1)


def _clip_near(poly: np.ndarray, near: float) -> np.ndarray | None:
    """Sutherland-Hodgman clip of a (k, 3) optical-frame polygon to z >= near."""
    out = []
    n = len(poly)
    for j in range(n):
        a, b = poly[j], poly[(j + 1) % n]
        ina, inb = a[2] >= near, b[2] >= near
        if ina:
            out.append(a)
        if ina != inb:
            s = (near - a[2]) / (b[2] - a[2])
            out.append(a + s * (b - a))
    return np.array(out) if len(out) >= 3 else None


# --------------------------------------------------------------------------------------------
# Landmarks
# --------------------------------------------------------------------------------------------


@dataclass
class LandmarkNoise:
    """Noise on simulated MediaPipe landmarks."""

    pixel_std: float = 2.0  # [px] image-plane noise
    z_std: float = 0.02  # [normalised units] depth noise
    dropout: float = 0.02  # probability that a landmark is reported with low visibility at a random spot
    # [m] a landmark behind the rendered depth by more than this is occluded. Joints lie inside the body: the
    # torso box's front is 0.11 m before the shoulders, and more once she turns; at 0.12 m a person turned 15 deg
    # lost her far shoulder (python -m sim_bridge.checks.pointing_view), which a pose estimator still finds
    occlusion_tolerance_m: float = 0.25

    def __post_init__(self) -> None:
        _check_numbers(self, "landmark_noise")
        if min(self.pixel_std, self.z_std, self.occlusion_tolerance_m) < 0 or not 0.0 <= self.dropout <= 1.0:
            raise ValueError("landmark_noise: stds and tolerance must be >= 0, dropout in [0, 1]")


def project_landmarks(points_map: np.ndarray, pose: tuple[float, float, float], info: CameraInfo,
                      depth_true_m: np.ndarray | None = None, noise: LandmarkNoise | None = None,
                      rng: np.random.Generator | None = None, envelope: bool = True,
                      misses: dict[str, int] | None = None) -> np.ndarray | None:
    """MediaPipe-style (33, 4) rows ``[x, y, z, visibility]`` of 3D landmarks seen by a camera.

    ``x``, ``y`` are normalised by image width/height; ``z`` is depth relative to the
    hips' midpoint in roughly the same scale as ``x`` (MediaPipe's convention: smaller is
    nearer); ``visibility`` is high for landmarks in the image and not occluded
    (checked against ``depth_true_m`` when given). Returns None if the hips are behind
    the camera or the person is entirely outside the image, and, with ``envelope``, where
    MediaPipe would find nobody (:mod:`sim_bridge.landmark_envelope`; the rule that lost her
    is counted in ``misses``).
    """
    A, t = world_to_optical(pose, info)
    opt = (np.asarray(points_map, float) - t) @ A.T
    z = opt[:, 2]
    hip_z = (z[23] + z[24]) / 2.0
    if hip_z <= 0.1:
        return None
    zs = np.maximum(z, 0.05)
    u = info.fx * opt[:, 0] / zs + info.cx
    v = info.fy * opt[:, 1] / zs + info.cy
    inside = (z > 0.05) & (u >= 0) & (u <= info.width - 1) & (v >= 0) & (v <= info.height - 1)
    if not inside.any():
        return None
    vis = np.where(inside, 0.95, 0.05)
    occluded = np.zeros(33, bool)
    if depth_true_m is not None:
        iu = np.clip(np.round(u).astype(int), 0, info.width - 1)
        iv = np.clip(np.round(v).astype(int), 0, info.height - 1)
        tol = (noise or LandmarkNoise()).occlusion_tolerance_m
        occluded = inside & (z > depth_true_m[iv, iu] + tol)
        vis = np.where(occluded, 0.2, vis)
    if envelope:
        turn = landmark_envelope.face_turn_deg(np.asarray(points_map, float), (float(t[0]), float(t[1])))
        miss = landmark_envelope.mediapipe_would_find(opt, v, occluded | ~inside, turn, info.fx)
        if miss is not None:
            if misses is not None:
                misses[miss] = misses.get(miss, 0) + 1
            return None
        face = list(landmark_envelope.FACE)
        vis[face] = vis[face] * landmark_envelope.face_visibility(turn)
    zn = (z - hip_z) * info.fx / (hip_z * info.width)
    if noise is not None:
        rng = rng if rng is not None else np.random.default_rng(0)
        u = u + rng.normal(0.0, noise.pixel_std, 33)
        v = v + rng.normal(0.0, noise.pixel_std, 33)
        zn = zn + rng.normal(0.0, noise.z_std, 33)
        vis = np.clip(vis + rng.normal(0.0, 0.03, 33), 0.0, 1.0)
        drop = rng.random(33) < noise.dropout
        vis = np.where(drop, np.minimum(vis, 0.3), vis)
    out = np.stack([u / info.width, v / info.height, zn, vis], axis=1)
    out[:, :3] = np.clip(out[:, :3], -50.0, 50.0)
    return out
