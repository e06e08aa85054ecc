"""Random rendered training frames for the detector: ``random_scene_frames(n, seed, ...)``.

Each frame is rendered by :class:`sim_bridge.render.Renderer` from a robot camera
at a random free pose in the built-in testbed (and in the depot map when the
team folder is present and ``maps`` asks for it), with 0-4 objects -- messenger,
package robot, person (random clothes, random pose of
:data:`sim_bridge.humans.POSES`, random heading) -- at 0.8-6 m in front of the
camera, random crates as occluders between the camera and the objects,
lighting and colour jitter, and mild camera mounting variation (D435 on the
package robot, or the messenger's low camera).

Yields ``(rgb, depth_mm, boxes)``: (H, W, 3) uint8, (H, W) uint16 (0 = none),
and a list of :class:`sim_bridge.render.GroundTruthBox` (``label`` in
``messenger``, ``package_robot``, ``person``; tight box of the visible pixels;
``visible_fraction``). Deterministic for a seed.

Examples
--------
>>> rgb, depth, boxes = next(random_scene_frames(1, seed=3, width=160, height=120))
>>> rgb.shape, depth.dtype.name, all(b.label in ("messenger", "package_robot", "person") for b in boxes)
((120, 160, 3), 'uint16', True)
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import cv2
import numpy as np

from shared.camera import intrinsics_from_fov
from sim_bridge.faces import prism, rectangle
from sim_bridge.humans import POSES
from sim_bridge.models import MESSENGER_HEIGHT_M, PACKAGE_HEIGHT_M, human_faces, robot_faces, shadow_faces
from sim_bridge.render import DynamicObject, GroundTruthBox, Renderer, RenderParams
from sim_bridge.static import StaticWorld, testbed_world

#: (hfov_deg, mount_height_m, tilt_down_deg, weight): package robot D435 variants and the messenger's camera
CAMERA_VARIANTS = ((69.4, 0.90, 15.0, 0.45), (69.4, 0.86, 12.0, 0.2), (69.4, 0.95, 18.0, 0.2),
                   (62.2, 0.22, -12.0, 0.15))
SHIRTS = ((60, 90, 160), (200, 60, 40), (40, 120, 60), (230, 230, 230), (30, 30, 30), (240, 200, 40), (120, 60, 140),
          (250, 120, 30), (90, 90, 90))
TROUSERS = ((50, 50, 70), (30, 30, 30), (90, 80, 60), (40, 60, 110), (120, 120, 120))
LABEL_WEIGHTS = {"messenger": 0.45, "package_robot": 0.25, "person": 0.30}


def _free_grid(static: StaticWorld, res: float = 0.05) -> tuple[np.ndarray, float, float, float]:
    """(occupied mask (rows, cols), x0, y0, res) of the solid boxes."""
    x0, y0 = static.x_min, static.y_min
    cols = int(math.ceil((static.x_max - x0) / res))
    rows = int(math.ceil((static.y_max - y0) / res))
    mask = np.zeros((rows, cols), np.uint8)
    for b in static.boxes:
        if b.is_solid:
            fp = b.footprint()
            pts = np.stack([(fp[:, 0] - x0) / res, (fp[:, 1] - y0) / res], axis=1)
            cv2.fillConvexPoly(mask, np.round(pts * 16).astype(np.int32), 1, cv2.LINE_8, 4)
    return mask.astype(bool), x0, y0, res


def _is_free(grid, x: float, y: float, radius: float) -> bool:
    mask, x0, y0, res = grid
    r = int(math.ceil(radius / res))
    c, rr = int((x - x0) / res), int((y - y0) / res)
    if rr - r < 0 or c - r < 0 or rr + r >= mask.shape[0] or c + r >= mask.shape[1]:
        return False
    return not mask[rr - r:rr + r + 1, c - r:c + r + 1].any()


def random_scene_frames(n: int, seed: int, width: int = 640, height: int = 480, maps: tuple[str, ...] = ("testbed",),
                        max_objects: int = 4, occluder_prob: float = 0.35, jitter: float = 0.6,
                        distance_m: tuple[float, float] = (0.8, 6.0), empty_prob: float = 0.05
                        ) -> Iterator[tuple[np.ndarray, np.ndarray, list[GroundTruthBox]]]:
    """``n`` random frames ``(rgb, depth_mm, boxes)``; see the module docstring.

    ``maps``: any of ``"testbed"`` and ``"depot"`` (the depot needs the team folder; skipped if absent).
    """
    rng = np.random.default_rng(seed)
    worlds: list[StaticWorld] = []
    for m in maps:
        if m == "testbed":
            worlds.append(testbed_world())
        elif m == "depot":
            from shared.maps import load_map
            from sim_bridge.scenario import team_shared_dir
            from sim_bridge.static import map_world

            team = team_shared_dir()
            if team is not None:
                worlds.append(map_world(load_map(team / "maps" / "depot.yaml")))
        else:
            raise ValueError(f"unknown map {m!r}; use testbed or depot")
    if not worlds:
        raise ValueError("no usable map")
    grids = [_free_grid(w) for w in worlds]
    renderers: dict[tuple[int, int], Renderer] = {}
    weights = np.array([v[3] for v in CAMERA_VARIANTS])
    weights /= weights.sum()
    faces = {"messenger": robot_faces("messenger"), "package_robot": robot_faces("package")}
    labels = list(LABEL_WEIGHTS)
    label_p = np.array(list(LABEL_WEIGHTS.values()))
    label_p /= label_p.sum()
    pose_names = sorted(POSES)
    for _ in range(n):
        wi = int(rng.integers(len(worlds)))
        ci = int(rng.choice(len(CAMERA_VARIANTS), p=weights))
        key = (wi, ci)
        if key not in renderers:
            hfov, h, tilt, _w = CAMERA_VARIANTS[ci]
            info = intrinsics_from_fov(width, height, hfov, mount_height_m=h, tilt_down_rad=math.radians(tilt),
                                       mount_x_m=0.1, has_depth=True)
            renderers[key] = Renderer(info, RenderParams(jitter=jitter), worlds[wi], seed=seed * 31 + 7 * wi + ci)
        rend = renderers[key]
        st, grid = worlds[wi], grids[wi]
        hfov = math.radians(CAMERA_VARIANTS[ci][0])
        for _try in range(200):  # a free spot with at least 1.5 m of free floor ahead
            cx = rng.uniform(st.x_min + 0.5, st.x_max - 0.5)
            cy = rng.uniform(st.y_min + 0.5, st.y_max - 0.5)
            cyaw = rng.uniform(-math.pi, math.pi)
            ahead = [(cx + d * math.cos(cyaw), cy + d * math.sin(cyaw)) for d in (0.0, 0.5, 1.0, 1.5)]
            if all(_is_free(grid, px, py, 0.3) for px, py in ahead):
                break
        objects: list[DynamicObject] = []
        k_obj = 0 if rng.random() < empty_prob else int(rng.integers(1, max_objects + 1))
        placed: list[tuple[float, float]] = []
        for _k in range(k_obj):
            label = labels[int(rng.choice(len(labels), p=label_p))]
            for _try in range(30):
                r = distance_m[0] + (distance_m[1] - distance_m[0]) * rng.random() ** 1.3
                bearing = rng.uniform(-0.5, 0.5) * hfov * 0.95
                ox, oy = cx + r * math.cos(cyaw + bearing), cy + r * math.sin(cyaw + bearing)
                if _is_free(grid, ox, oy, 0.25) and all(math.hypot(ox - px, oy - py) > 0.45 for px, py in placed):
                    break
            else:
                continue
            placed.append((ox, oy))
            objects.append(DynamicObject("", f"shadow{len(objects)}",
                                         shadow_faces(ox, oy, 0.22 if label == "messenger" else 0.3), (ox, oy, 0.0)))
            yaw = rng.uniform(-math.pi, math.pi)
            oid = len(objects) + 1
            if label == "person":
                pose = pose_names[int(rng.integers(len(pose_names)))]
                f = human_faces(pose, ox, oy, yaw, oid, shirt=SHIRTS[int(rng.integers(len(SHIRTS)))],
                                trousers=TROUSERS[int(rng.integers(len(TROUSERS)))])
                objects.append(DynamicObject("person", f"person{oid}", f, (ox, oy, 0.93)))
            else:
                hgt = MESSENGER_HEIGHT_M if label == "messenger" else PACKAGE_HEIGHT_M
                objects.append(DynamicObject(label, f"{label}{oid}", faces[label].transformed(ox, oy, yaw),
                                             (ox, oy, hgt / 2)))
            if rng.random() < occluder_prob:
                s = rng.uniform(0.35, 0.8)
                mx, my = cx + s * (ox - cx), cy + s * (oy - cy)
                lateral = rng.normal(0.0, 0.25)
                mx -= lateral * math.sin(cyaw + bearing)
                my += lateral * math.cos(cyaw + bearing)
                size = rng.uniform(0.25, 0.8)
                tall = rng.uniform(0.25, 1.4)
                col = tuple(int(c) for c in rng.integers(60, 200, 3))
                crate = prism(rectangle(size, size * rng.uniform(0.6, 1.4), mx, my, rng.uniform(0, math.pi)),
                              0.0, tall, col)
                objects.append(DynamicObject("", f"crate{oid}", crate, (mx, my, tall / 2)))
        frame = rend.render((cx, cy, cyaw), objects, rng)
        yield frame.rgb, frame.depth_mm, frame.boxes
