"""Planar faces: the one primitive the renderer draws.

A :class:`FaceSet` is ``F`` convex planar faces of at most four corners, stored
as an ``(F, 4, 3)`` array of map-frame points [m] (triangles repeat their last
corner), with a base RGB colour and an object id per face (0 = static world,
k > 0 = the k-th dynamic object of a frame). Corners run counter-clockwise seen
from outside, so the outward normal is ``(v1 - v0) x (v2 - v0)``.

Builders: :func:`prism` (a convex footprint extruded from z0 to z1: walls,
boxes, cylinder-like robot parts), :func:`oriented_box` (human limbs),
:func:`regular_polygon` footprints, and :func:`concat`.

Examples
--------
>>> fs = prism(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float), 0.0, 2.0, (200, 0, 0))
>>> fs.count, fs.normals[-1].tolist()   # four sides and the top
(5, [0.0, 0.0, 1.0])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class FaceSet:
    """``verts`` (F, 4, 3) [m], ``colours`` (F, 3) RGB 0-255, ``obj`` (F,) int, ``normals`` (F, 3) unit."""

    verts: np.ndarray
    colours: np.ndarray
    obj: np.ndarray
    normals: np.ndarray

    @property
    def count(self) -> int:
        return int(self.verts.shape[0])

    @classmethod
    def empty(cls) -> FaceSet:
        return cls(np.zeros((0, 4, 3)), np.zeros((0, 3), np.float32), np.zeros(0, np.int32), np.zeros((0, 3)))

    @classmethod
    def build(cls, verts: np.ndarray, colours, obj: int | np.ndarray = 0) -> FaceSet:
        verts = np.asarray(verts, dtype=float).reshape(-1, 4, 3)
        n = np.cross(verts[:, 1] - verts[:, 0], verts[:, 2] - verts[:, 0])
        # a triangle stored as (a, b, c, c) or a quad whose first three corners are collinear
        bad = np.linalg.norm(n, axis=1) < 1e-12
        if bad.any():
            n[bad] = np.cross(verts[bad, 2] - verts[bad, 0], verts[bad, 3] - verts[bad, 0])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        colours = np.broadcast_to(np.asarray(colours, dtype=np.float32), (verts.shape[0], 3)).copy()
        obj = np.broadcast_to(np.asarray(obj, dtype=np.int32), (verts.shape[0],)).copy()
        return cls(verts, colours, obj, n)

    def transformed(self, x: float, y: float, yaw: float, obj: int | None = None) -> FaceSet:
        """This set (in a body frame) placed at map pose (x, y, yaw)."""
        c, s = np.cos(yaw), np.sin(yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        verts = self.verts @ rot.T + np.array([x, y, 0.0])
        o = self.obj if obj is None else np.full_like(self.obj, obj)
        return FaceSet(verts, self.colours, o, self.normals @ rot.T)


def concat(sets: list[FaceSet]) -> FaceSet:
    sets = [s for s in sets if s.count]
    if not sets:
        return FaceSet.empty()
    return FaceSet(np.concatenate([s.verts for s in sets]), np.concatenate([s.colours for s in sets]),
                   np.concatenate([s.obj for s in sets]), np.concatenate([s.normals for s in sets]))


def regular_polygon(radius: float, sides: int = 12, cx: float = 0.0, cy: float = 0.0, phase: float = 0.0) -> np.ndarray:
    """(sides, 2) counter-clockwise footprint of a regular polygon."""
    a = phase + np.arange(sides) * 2 * np.pi / sides
    return np.stack([cx + radius * np.cos(a), cy + radius * np.sin(a)], axis=1)


def rectangle(sx: float, sy: float, cx: float = 0.0, cy: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.array([[-sx, -sy], [sx, -sy], [sx, sy], [-sx, sy]]) / 2.0
    return local @ np.array([[c, -s], [s, c]]).T + np.array([cx, cy])


def _fan(poly3: np.ndarray) -> np.ndarray:
    """Split a convex polygon (n, 3) into quads (a fan sharing corner 0)."""
    n = len(poly3)
    quads = []
    i = 1
    while i < n - 1:
        j, k = i + 1, min(i + 2, n - 1)
        quads.append([poly3[0], poly3[i], poly3[j], poly3[k]])
        i += 2
    return np.array(quads)


def prism(footprint: np.ndarray, z0: float, z1: float, colour, obj: int = 0, top_colour=None,
          bottom: bool | None = None) -> FaceSet:
    """Vertical extrusion of a convex counter-clockwise footprint (n, 2) from z0 to z1 [m].

    The bottom face is included only when the prism floats (``z0 > 0.01``) unless ``bottom`` says.
    """
    fp = np.asarray(footprint, dtype=float)
    n = len(fp)
    nxt = np.roll(fp, -1, axis=0)
    lo0 = np.column_stack([fp, np.full(n, z0)])
    lo1 = np.column_stack([nxt, np.full(n, z0)])
    hi1 = np.column_stack([nxt, np.full(n, z1)])
    hi0 = np.column_stack([fp, np.full(n, z1)])
    sides = np.stack([lo0, lo1, hi1, hi0], axis=1)
    top = _fan(np.column_stack([fp, np.full(n, z1)]))
    parts = [FaceSet.build(sides, colour, obj), FaceSet.build(top, colour if top_colour is None else top_colour, obj)]
    if bottom or (bottom is None and z0 > 0.01):
        parts.append(FaceSet.build(_fan(np.column_stack([fp[::-1], np.full(n, z0)])), colour, obj))
    return concat(parts)


def oriented_box(centre: np.ndarray, axes: np.ndarray, half: np.ndarray, colour, obj: int = 0) -> FaceSet:
    """A box with centre (3,), axes (3, 3) whose *rows* are unit axes (right-handed), half sizes (3,)."""
    c = np.asarray(centre, float)
    ex, ey, ez = (np.asarray(axes, float)[i] * half[i] for i in range(3))
    p = [c + sx * ex + sy * ey + sz * ez for sz in (-1, 1) for sy in (-1, 1) for sx in (-1, 1)]
    # corner index = (sz>0)*4 + (sy>0)*2 + (sx>0)
    quads = [
        [p[0], p[2], p[6], p[4]],  # -x
        [p[1], p[5], p[7], p[3]],  # +x
        [p[0], p[4], p[5], p[1]],  # -y
        [p[2], p[3], p[7], p[6]],  # +y
        [p[0], p[1], p[3], p[2]],  # -z
        [p[4], p[6], p[7], p[5]],  # +z
    ]
    quads = np.array(quads)
    # make every face wind outwards whatever the handedness of ``axes``
    normal = np.cross(quads[:, 1] - quads[:, 0], quads[:, 2] - quads[:, 0])
    inward = np.einsum("ij,ij->i", normal, quads.mean(axis=1) - c) < 0
    quads[inward] = quads[inward][:, ::-1]
    return FaceSet.build(quads, colour, obj)


def segment_box(p0: np.ndarray, p1: np.ndarray, width: float, depth: float, facing: np.ndarray, colour,
                obj: int = 0) -> FaceSet:
    """A box around the segment p0 -> p1, ``width`` across and ``depth`` along ``facing`` (roughly)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    if length < 1e-6:
        return FaceSet.empty()
    a = axis / length
    f = np.asarray(facing, float) - a * float(np.dot(facing, a))
    if np.linalg.norm(f) < 1e-6:
        f = np.cross(a, [0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.cross(a, [1.0, 0.0, 0.0])
    f /= np.linalg.norm(f)
    w = np.cross(a, f)
    # rows: x = f (depth), y = w (width), z = a (length)
    axes = np.stack([f, w, a])
    return oriented_box((p0 + p1) / 2.0, axes, np.array([depth / 2, width / 2, length / 2]), colour, obj)
