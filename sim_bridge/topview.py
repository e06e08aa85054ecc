"""Looking at a run: top-view PNGs of the world, MP4/GIF of a run, camera frame dumps.

* :class:`TopView` draws the static world once (floor, 1 m grid, solid and
  non-solid boxes, stations) and, per call of :meth:`TopView.draw`, the robots
  (package robot blue disc, messenger green box, with heading ticks and names),
  humans (orange, with heading), packages, true trails, odometry trails (dashed
  look: thinner, lighter), and goals (red crosses). Images are RGB ``uint8``.
* :class:`RunRecorder` keeps top-view frames of a run (bounded) and writes them
  as ``.mp4`` (OpenCV ``mp4v``) or ``.gif`` (Pillow, if installed).
* :func:`save_camera_frame` writes a camera frame as PNGs: RGB (with ground-truth
  boxes drawn, optionally) and a colourised depth image.

Examples
--------
>>> from sim_bridge.world import World
>>> w = World.from_scenario({"robots": [{"name": "package", "kind": "package", "pose": [2, 3, 0]}]})
>>> img = TopView(w.static).draw(w, goals=[(5.0, 3.0)])
>>> img.shape[2], img.dtype.name
(3, 'uint8')
>>> del w
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import cv2
import numpy as np

from sim_bridge.static import StaticWorld

ROBOT_COLOURS = {"package": (40, 90, 220), "messenger": (30, 170, 80)}
HUMAN_COLOUR = (240, 140, 30)


class TopView:
    """A top-view renderer for one static world (see the module docstring)."""

    def __init__(self, static: StaticWorld, px_per_m: float | None = None, max_width_px: int = 1600) -> None:
        self.static = static
        width_m = static.x_max - static.x_min
        height_m = static.y_max - static.y_min
        self.s = float(px_per_m or min(50.0, max_width_px / max(width_m, 1e-6)))
        self.margin = 10
        self.W = int(math.ceil(width_m * self.s)) + 2 * self.margin
        self.H = int(math.ceil(height_m * self.s)) + 2 * self.margin
        self.background = self._background()

    def px(self, x, y) -> np.ndarray:
        """Map (x, y) [m] -> image pixel (col, row) float arrays; row 0 is the top (max y)."""
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        return np.stack([(x - self.static.x_min) * self.s + self.margin,
                         (self.static.y_max - y) * self.s + self.margin], axis=-1)

    def _ipx(self, x, y) -> tuple[int, int]:
        p = self.px(x, y)
        return int(round(float(p[0]))), int(round(float(p[1])))

    def _background(self) -> np.ndarray:
        img = np.full((self.H, self.W, 3), 236, np.uint8)
        st = self.static
        for gx in range(int(math.floor(st.x_min)), int(math.ceil(st.x_max)) + 1):
            c = self._ipx(gx, 0)[0]
            cv2.line(img, (c, 0), (c, self.H - 1), (222, 222, 222), 1)
        for gy in range(int(math.floor(st.y_min)), int(math.ceil(st.y_max)) + 1):
            r = self._ipx(0, gy)[1]
            cv2.line(img, (0, r), (self.W - 1, r), (222, 222, 222), 1)
        for poly, colour in st.floor_markings:
            cv2.fillConvexPoly(img, np.round(self.px(poly[:, 0], poly[:, 1]) * 16).astype(np.int32),
                               tuple(int(c) for c in colour), cv2.LINE_AA, 4)
        for b in sorted(st.boxes, key=lambda b: b.z1):
            pts = np.round(self.px(*b.footprint().T) * 16).astype(np.int32)
            colour = (70, 70, 70) if b.is_solid and b.name.startswith(("map:", "wall:")) else tuple(
                int(c * (1.0 if b.is_solid else 0.6) + (0 if b.is_solid else 100)) for c in b.colour)
            cv2.fillConvexPoly(img, pts, colour, cv2.LINE_AA, 4)
        for name, (x, y, _yaw) in st.stations.items():
            c = self._ipx(x, y)
            cv2.drawMarker(img, c, (150, 60, 150), cv2.MARKER_DIAMOND, 10, 2)
            cv2.putText(img, name, (c[0] + 6, c[1] - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (120, 40, 120), 1, cv2.LINE_AA)
        return img

    def draw(self, world, goals=None, trails: bool = True, odom_trails: dict | None = None,
             title: str | None = None) -> np.ndarray:
        """The world now: robots, humans, packages, trails and goals over the static background."""
        img = self.background.copy()
        s = self.s
        for p in world.packages:
            h = p["size"] / 2
            pts = self.px([p["x"] - h, p["x"] + h, p["x"] + h, p["x"] - h],
                          [p["y"] - h, p["y"] - h, p["y"] + h, p["y"] + h])
            cv2.fillConvexPoly(img, np.round(pts * 16).astype(np.int32), (165, 120, 75), cv2.LINE_AA, 4)
        if trails:
            for name in world.robot_names + world.human_names:
                tr = world.trail(name)
                if len(tr) > 1:
                    colour = (ROBOT_COLOURS.get(world.robot_kind(name), (0, 0, 0)) if name in world.robot_names
                              else HUMAN_COLOUR)
                    pts = np.round(self.px([t[0] for t in tr], [t[1] for t in tr]) * 16).astype(np.int32)
                    cv2.polylines(img, [pts], False, tuple(int(c * 0.6 + 100) for c in colour), 2, cv2.LINE_AA, 4)
        for tr in (odom_trails or {}).values():
            if len(tr) > 1:
                pts = np.round(self.px([t[0] for t in tr], [t[1] for t in tr]) * 16).astype(np.int32)
                cv2.polylines(img, [pts], False, (200, 60, 200), 1, cv2.LINE_AA, 4)
        for gx, gy in goals or []:
            cv2.drawMarker(img, self._ipx(gx, gy), (220, 30, 30), cv2.MARKER_TILTED_CROSS, 14, 2)
        for name in world.robot_names:
            x, y, yaw = world.true_pose(name)
            kind = world.robot_kind(name)
            colour = ROBOT_COLOURS.get(kind, (0, 0, 0))
            spec = world.robot_spec(name)
            c = self._ipx(x, y)
            if spec.radius_m > 0:
                cv2.circle(img, c, max(2, int(round(spec.radius_m * s))), colour, -1, cv2.LINE_AA)
                tip = spec.radius_m
            else:
                cs, sn = math.cos(yaw), math.sin(yaw)
                hx, hy = spec.length_m / 2, spec.width_m / 2
                corners = [(x + cs * a - sn * b, y + sn * a + cs * b)
                           for a, b in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))]
                pts = np.round(self.px([q[0] for q in corners], [q[1] for q in corners]) * 16).astype(np.int32)
                cv2.fillConvexPoly(img, pts, colour, cv2.LINE_AA, 4)
                tip = hx
            end = self._ipx(x + (tip + 0.15) * math.cos(yaw), y + (tip + 0.15) * math.sin(yaw))
            cv2.line(img, c, end, (20, 20, 20), 2, cv2.LINE_AA)
            cv2.putText(img, name, (c[0] + 8, c[1] + 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (20, 20, 20), 1, cv2.LINE_AA)
        for name in world.human_names:
            x, y, hd = world.true_pose(name)
            c = self._ipx(x, y)
            cv2.circle(img, c, max(2, int(round(0.22 * s))), HUMAN_COLOUR, -1, cv2.LINE_AA)
            end = self._ipx(x + 0.4 * math.cos(hd), y + 0.4 * math.sin(hd))
            cv2.line(img, c, end, (120, 60, 0), 2, cv2.LINE_AA)
            cv2.putText(img, name, (c[0] + 8, c[1] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (120, 60, 0), 1, cv2.LINE_AA)
        label = title if title is not None else f"t = {world.time:6.2f} s"
        cv2.putText(img, label, (self.margin + 4, self.H - self.margin - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                    (20, 20, 20), 1, cv2.LINE_AA)
        return img


def save_png(path: str | os.PathLike, rgb: np.ndarray) -> Path:
    """Write an RGB image as PNG (creating the folder)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(p), np.ascontiguousarray(rgb[..., ::-1])):
        raise OSError(f"{p}: cannot write PNG")
    return p


def depth_colour(depth_mm: np.ndarray, max_m: float = 8.0) -> np.ndarray:
    """A colourised depth image (RGB); no-reading pixels black."""
    d = np.clip(depth_mm.astype(np.float32) / (max_m * 1000.0), 0, 1)
    img = cv2.applyColorMap((255 - d * 255).astype(np.uint8), cv2.COLORMAP_JET)[..., ::-1].copy()
    img[depth_mm == 0] = 0
    return img


def draw_boxes(rgb: np.ndarray, boxes) -> np.ndarray:
    """A copy of ``rgb`` with boxes (objects with label, x1, y1, x2, y2) drawn."""
    out = rgb.copy()
    colours = {"messenger": (30, 200, 80), "package_robot": (40, 90, 230), "person": (240, 140, 30)}
    for b in boxes:
        c = colours.get(b.label, (255, 0, 0))
        cv2.rectangle(out, (int(b.x1), int(b.y1)), (int(b.x2) - 1, int(b.y2) - 1), c, 1)
        cv2.putText(out, b.label, (int(b.x1), max(10, int(b.y1) - 3)), cv2.FONT_HERSHEY_SIMPLEX, 0.4, c, 1, cv2.LINE_AA)
    return out


def save_camera_frame(folder: str | os.PathLike, robot: str, index: int, frame, with_boxes: bool = True) -> list[Path]:
    """Write ``<robot>_<index>_rgb.png`` (and ``_depth.png`` if the frame has depth) into ``folder``."""
    folder = Path(folder)
    rgb = draw_boxes(frame.rgb, frame.boxes) if with_boxes else frame.rgb
    out = [save_png(folder / f"{robot}_{index:06d}_rgb.png", rgb)]
    if frame.depth_mm is not None and frame.depth_mm.any():
        out.append(save_png(folder / f"{robot}_{index:06d}_depth.png", depth_colour(frame.depth_mm)))
    return out


class RunRecorder:
    """Top-view frames of a run (every ``every_s`` of sim time, at most ``max_frames``), written as MP4 or GIF."""

    def __init__(self, view: TopView, every_s: float = 0.2, max_frames: int = 3000, scale: float = 1.0) -> None:
        self.view = view
        self.every_s = every_s
        self.max_frames = max_frames
        self.scale = scale
        self.frames: list[np.ndarray] = []
        self._next = 0.0

    def maybe_add(self, world, **draw_kw) -> None:
        if world.time + 1e-9 >= self._next and len(self.frames) < self.max_frames:
            self._next = world.time + self.every_s
            img = self.view.draw(world, **draw_kw)
            if self.scale != 1.0:
                img = cv2.resize(img, None, fx=self.scale, fy=self.scale, interpolation=cv2.INTER_AREA)
            self.frames.append(img)

    def write(self, path: str | os.PathLike, fps: float | None = None) -> Path:
        """Write the frames to ``path`` (``.mp4`` or ``.gif``)."""
        p = Path(path)
        if not self.frames:
            raise ValueError("no frames recorded")
        p.parent.mkdir(parents=True, exist_ok=True)
        fps = fps or 1.0 / self.every_s
        if p.suffix.lower() == ".gif":
            try:
                from PIL import Image as PILImage
            except ImportError as exc:  # pragma: no cover - Pillow is optional
                raise OSError("writing GIF needs Pillow; use .mp4") from exc
            imgs = [PILImage.fromarray(f) for f in self.frames]
            imgs[0].save(p, save_all=True, append_images=imgs[1:], duration=int(1000 / fps), loop=0)
            return p
        if p.suffix.lower() != ".mp4":
            raise ValueError(f"{p}: video must be .mp4 or .gif")
        h, w = self.frames[0].shape[:2]
        writer = cv2.VideoWriter(str(p), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
        if not writer.isOpened():
            raise OSError(f"{p}: cannot open an mp4v video writer")
        try:
            for f in self.frames:
                writer.write(np.ascontiguousarray(f[..., ::-1]))
        finally:
            writer.release()
        return p
