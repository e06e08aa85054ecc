"""What robots, humans and packages look like to the renderer (body-frame face sets).

The two robot kinds are meant to be told apart by a detector:

* **package robot** (TurtleBot 2 with the paper's extra plates): a black
  0.354 m base with a blue bumper band, white plates at 0.14, 0.28, 0.90 and
  1.20 m on a grey mast, an orange band round the mast, the D435 on the 0.90 m
  plate and a brown package box on top; about 1.45 m tall;
* **messenger** (TurtleBot 3 Burger): a small dark stack about 0.18 m wide with
  a bright green band, black wheels, a round lidar and a red camera plate on top;
  about 0.26 m tall.

Their sizes (heights, footprints) come from :mod:`shared.bodies`, the table
the robots range and avoid each other with.

Humans are boxy articulated figures (:func:`human_faces`): torso, head, neck
and the limb boxes of :data:`sim_bridge.humans.LIMBS`, following the skeleton
of :func:`sim_bridge.humans.skeleton_body`, with per-person shirt/trouser colours.
"""

from __future__ import annotations

import functools

import numpy as np

from shared.bodies import MESSENGER, PACKAGE_ROBOT
from sim_bridge.faces import FaceSet, concat, oriented_box, prism, rectangle, regular_polygon, segment_box
from sim_bridge.humans import LIMBS, BodyDims, PoseAngles, body_to_map, skeleton_body

# The robots' sizes are shared.bodies' (the robots range and avoid each other with the same numbers).
PACKAGE_HEIGHT_M = PACKAGE_ROBOT.height_m  # [m] 1.45
MESSENGER_HEIGHT_M = MESSENGER.height_m  # [m] 0.26


def package_robot_faces(radius: float = PACKAGE_ROBOT.footprint_radius_m) -> FaceSet:
    """Body-frame faces of the package robot (x forward, y left, z up; origin under the centre)."""
    black, blue, white, grey, orange = (38, 38, 42), (30, 80, 200), (228, 228, 224), (120, 120, 125), (240, 120, 20)
    parts = [
        prism(regular_polygon(radius, 16), 0.0, 0.045, black),
        prism(regular_polygon(radius + 0.002, 16), 0.045, 0.085, blue),
        prism(regular_polygon(radius - 0.004, 16), 0.085, 0.11, black),
    ]
    for z in (0.14, 0.28, 0.90, 1.20):
        parts.append(prism(regular_polygon(radius - 0.01, 12), z, z + 0.015, white))
    parts.append(prism(rectangle(0.07, 0.07), 0.11, 1.20, grey))
    parts.append(prism(regular_polygon(0.055, 8), 0.50, 0.62, orange))
    for a in (np.pi / 4, 3 * np.pi / 4, 5 * np.pi / 4, 7 * np.pi / 4):  # thin posts between the plates
        cx, cy = 0.13 * np.cos(a), 0.13 * np.sin(a)
        parts.append(prism(rectangle(0.014, 0.014, cx, cy), 0.11, 1.20, (180, 180, 185)))
    parts.append(prism(rectangle(0.025, 0.09, radius - 0.04, 0.0), 0.915, 0.94, (25, 25, 28)))  # D435
    parts.append(prism(rectangle(0.24, 0.22), 1.215, PACKAGE_HEIGHT_M, (160, 115, 70), top_colour=(175, 130, 85)))
    return concat(parts)


def messenger_faces(length: float = MESSENGER.length_m, width: float = MESSENGER.width_m) -> FaceSet:
    """Body-frame faces of the messenger (TurtleBot 3 Burger-like)."""
    dark, green, black, red = (45, 45, 50), (40, 200, 90), (15, 15, 15), (220, 40, 40)
    parts = [
        prism(rectangle(length, width - 0.04), 0.01, 0.07, dark),
        prism(rectangle(length + 0.004, width - 0.036), 0.07, 0.11, green),
        prism(rectangle(length, width - 0.04), 0.11, 0.17, dark),
        prism(regular_polygon(0.035, 10), 0.17, 0.205, black, top_colour=(60, 60, 60)),
        prism(rectangle(0.05, 0.10, 0.035, 0.0), 0.205, 0.225, red),
        prism(rectangle(0.03, 0.03, 0.05, 0.0), 0.225, MESSENGER_HEIGHT_M, (30, 30, 30)),
    ]
    for sgn in (1.0, -1.0):  # wheels
        parts.append(prism(rectangle(0.066, 0.018, 0.0, sgn * (width / 2 - 0.009)), 0.0, 0.066, black))
    return concat(parts)


def robot_faces(kind: str) -> FaceSet:
    if kind == "package":
        return package_robot_faces()
    if kind == "messenger":
        return messenger_faces()
    raise ValueError(f"unknown robot kind {kind!r}")


def human_faces(pose: str | PoseAngles | dict, x: float, y: float, heading: float, obj: int,
                shirt=(60, 90, 160), trousers=(50, 50, 70), skin=(200, 160, 130),
                dims: BodyDims | None = None) -> FaceSet:
    """Map-frame faces of a person in ``pose`` at (x, y) facing ``heading`` [rad]."""
    dims = dims or BodyDims()
    colours = (tuple(shirt), tuple(trousers), tuple(skin))
    if isinstance(pose, dict):
        body = _human_body_faces(pose, obj, colours, dims)
    else:  # a walking person keeps her pose for many frames: her body-frame faces are built once per pose
        body = _cached_human_body_faces(pose, obj, colours, dims)
    verts = body_to_map(body.verts.reshape(-1, 3), x, y, heading).reshape(body.verts.shape)
    c, s = np.cos(heading), np.sin(heading)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return FaceSet(verts, body.colours, body.obj, body.normals @ rot.T)


def _human_body_faces(pose: str | PoseAngles | dict, obj: int, colours: tuple, dims: BodyDims) -> FaceSet:
    """Body-frame faces of a person in ``pose`` (at the origin, facing +x)."""
    shirt, trousers, skin = colours
    j = skeleton_body(pose, dims)
    fwd = np.array([1.0, 0.0, 0.0])
    parts = []
    hip_c = (j["left_hip"] + j["right_hip"]) / 2
    sh_c = (j["left_shoulder"] + j["right_shoulder"]) / 2
    torso_w = 2 * dims.shoulder_half_width + 0.04
    # torso from just below the hips to the shoulders
    parts.append(oriented_box((hip_c + sh_c) / 2 + np.array([0, 0, 0.02]), np.eye(3),
                              np.array([dims.torso_depth / 2, torso_w / 2, (sh_c[2] - hip_c[2]) / 2 + 0.06]),
                              shirt, obj))
    parts.append(oriented_box(np.array([0.0, 0.0, hip_c[2] - 0.02]), np.eye(3),
                              np.array([dims.torso_depth / 2 - 0.01, dims.hip_half_width + 0.07, 0.07]), trousers, obj))
    parts.append(oriented_box(np.array([0.0, 0.0, sh_c[2] + 0.07]), np.eye(3), np.array([0.05, 0.05, 0.05]), skin, obj))
    parts.append(oriented_box(np.array([0.01, 0.0, dims.head_z]), np.eye(3), np.array([0.10, 0.08, 0.115]), skin, obj))
    parts.append(oriented_box(np.array([-0.005, 0.0, dims.head_z + 0.08]), np.eye(3), np.array([0.1, 0.085, 0.045]),
                              (40, 30, 25), obj))  # hair
    for name, a, b, w, d in LIMBS:
        if "arm" in name:
            colour = shirt if "upper" in name else skin
        elif "hand" in name:
            colour = skin
        elif "foot" in name:
            colour = (30, 30, 30)
        else:
            colour = trousers
        parts.append(segment_box(j[a], j[b], w, d, fwd, colour, obj))
    return concat(parts)


_cached_human_body_faces = functools.lru_cache(maxsize=256)(_human_body_faces)


def shadow_faces(x: float, y: float, radius: float, colour=(85, 84, 80)) -> FaceSet:
    """A soft-looking contact shadow: a dark disc just above the floor under a robot or person."""
    from sim_bridge.faces import _fan

    ring = regular_polygon(radius, 12, x, y)
    return FaceSet.build(_fan(np.column_stack([ring, np.full(len(ring), 0.003)])), colour, 0)


def package_box_faces(x: float, y: float, z0: float = 0.0, size: float = 0.3, yaw: float = 0.0,
                      colour=(165, 120, 75)) -> FaceSet:
    """A cardboard package as static faces."""
    return prism(rectangle(size, size, x, y, yaw), z0, z0 + size * 0.8, colour, 0,
                 top_colour=tuple(min(255, int(c * 1.1)) for c in colour))


__all__ = ["package_robot_faces", "messenger_faces", "robot_faces", "human_faces", "package_box_faces", "shadow_faces",
           "oriented_box", "PACKAGE_HEIGHT_M", "MESSENGER_HEIGHT_M"]
