"""Where a detected target is from its detection box alone (no depth), with the full camera model.

Used by the package robot to follow without depth (:mod:`services.plan.follow`)
and by the messenger to range the package robot it approaches
(:mod:`services.dance.service`): one model of a tilted, offset camera for both.

Examples
--------
>>> from shared.camera import intrinsics_from_fov, project
>>> info = intrinsics_from_fov(640, 480, 62.2, mount_height_m=0.22, tilt_down_rad=math.radians(-12), mount_x_m=0.05)
>>> (u1, u2), (v_foot, v_top), _ = project(np.array([[2.3, 0.2, 0.0], [2.3, 0.2, 1.45]]), info)
>>> u = 0.5 * (u1 + u2)   # a box around a robot 1.45 m tall whose near face is at (2.3, 0.2) m
>>> where = box_range_bearing(Box(label="package_robot", x1=u - 40, x2=u + 40, y1=v_top, y2=v_foot), info,
...                           target_height_m=1.45, near_surface_m=0.2)
>>> where.method, round(where.range_m, 2), round(math.degrees(where.bearing_rad), 1)   # its centre: 2.51 m, 5.0 deg
('height', 2.51, 5.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shared.camera import camera_origin, floor_intersection, optical_axes, pixel_ray
from shared.messages import Box, CameraInfo


@dataclass(frozen=True)
class BoxRange:
    """A target's position from one detection box alone (no depth)."""

    range_m: float  # [m] from the robot's centre, on the ground plane; NaN if unknown
    bearing_rad: float  # [rad] counter-clockwise from straight ahead
    method: str  # "height" (box size), "floor" (box bottom on the floor) or "none"


def _vertical_line_u(u_mid: float, v_mid: float, v_row: float, info: CameraInfo) -> float:
    """Image column [px] at row ``v_row`` of the vertical world line seen at (u_mid, v_mid).

    A camera pitched down sees vertical lines converge to the nadir's
    vanishing point, so a target's feet are nearer the centre column than
    its box centre is. With no tilt vertical lines stay vertical.
    """
    axes = optical_axes(info.tilt_down_rad)
    d = axes @ np.array([0.0, 0.0, -1.0])  # world "down" in the optical frame
    if abs(d[2]) < 1e-9:
        return u_mid
    vp_u = info.fx * d[0] / d[2] + info.cx
    vp_v = info.fy * d[1] / d[2] + info.cy
    if abs(vp_v - v_mid) < 1e-9:
        return u_mid
    return u_mid + (vp_u - u_mid) * (v_row - v_mid) / (vp_v - v_mid)


def box_range_bearing(box: Box, info: CameraInfo, target_height_m: float, near_surface_m: float = 0.0,
                      target_width_m: float = math.nan, border_px: float = 2.0) -> BoxRange:
    """Where a detected target is, from its box alone (no depth), with the full camera model.

    The camera looks slightly down, so which box edge to trust depends on the target:

    * **height** (box size, the paper's method): for a target taller than
      the camera (a person) whose box is cut by neither image edge, the rays
      through the box's top and bottom edges span a vertical target
      ``target_height_m`` tall standing on the floor. With t = tan(elevation)
      of each ray, the horizontal distance from the camera is
      D = H / (t_top - t_bottom), exact for a vertical target whatever the
      camera's tilt (the pinhole Z = f_y H / h of :func:`range_from_box` is
      its untilted special case). A target lower than the camera shows its
      top face, which inflates its box, so it is not ranged by size:
    * **floor**: the ray through the box's bottom edge meets the floor where
      the target stands (its near face);
    * **top**: the bottom is cut (a low robot close by): the top edge's ray
      meets the plane at the target's height;
    * **width**: both cut (a person close by): pinhole Z = f_x W / w from the
      box width and ``target_width_m`` (rough: it depends on the target's
      orientation and how much of it is seen), never farther than where the
      image's bottom row meets the floor (its feet are nearer than that);
    * **none**: nothing usable (NaN range).

    The bottom edge (and the top edge of a target taller than the camera)
    is the target's near surface, so ``near_surface_m`` [m] (its radius) is
    added along the ray to reach the centre; the top edge of a lower target
    is taken as its centre. Range and bearing are from the robot's centre,
    on the ground plane.
    """
    u = 0.5 * (box.x1 + box.x2)
    v = 0.5 * (box.y1 + box.y2)
    centre_ray = pixel_ray(u, v, info)
    bearing = math.atan2(centre_ray[1], centre_ray[0])
    if not (math.isfinite(target_height_m) and target_height_m > 0 and box.y2 > box.y1):
        return BoxRange(math.nan, bearing, "none")
    cut_top = box.y1 <= border_px
    cut_bottom = box.y2 >= info.height - 1 - border_px
    origin = camera_origin(info)
    point = None
    method = "none"
    if target_height_m > origin[2] and not cut_top and not cut_bottom:
        top, bottom = pixel_ray(u, box.y1, info), pixel_ray(u, box.y2, info)
        t_top = top[2] / math.hypot(top[0], top[1])
        t_bottom = bottom[2] / math.hypot(bottom[0], bottom[1])
        if t_top - t_bottom > 1e-9:
            dist = target_height_m / (t_top - t_bottom)
            horiz = math.hypot(centre_ray[0], centre_ray[1])
            point = origin + dist * np.array([centre_ray[0] / horiz, centre_ray[1] / horiz, 0.0])
            method = "height"
    taller = target_height_m > origin[2]
    sign = 1.0  # 1: the edge is the near surface (add the radius); 0: the edge is over the centre
    if point is None and not cut_bottom:
        point, method = floor_intersection(_vertical_line_u(u, v, box.y2, info), box.y2, info), "floor"
    if point is None and not cut_top:
        point = floor_intersection(_vertical_line_u(u, v, box.y1, info), box.y1, info, height_m=target_height_m)
        method = "top"
        # A taller target's top edge is its near surface; a lower one's is the highest thing on it seen from
        # above (the far edge of a flat top, a mast near the centre): take its centre, off by at most a radius.
        sign = 1.0 if taller else 0.0
    cut_side = box.x1 <= border_px or box.x2 >= info.width - 1 - border_px
    if point is None and math.isfinite(target_width_m) and target_width_m > 0 and box.x2 > box.x1 and not cut_side:
        z = info.fx * target_width_m / (box.x2 - box.x1)  # optical depth ~ horizontal distance for a small tilt
        # its bottom is cut: it stands nearer than where the image's bottom row meets the floor. A box of a person
        # that close, partly seen, is narrow, and its width alone put a person 0.3 m from the messenger 3.7 m
        # away (development seed depot 451)
        edge = floor_intersection(u, info.height - 1, info) if cut_bottom else None
        if edge is not None:
            z = min(z, float(math.hypot(edge[0] - origin[0], edge[1] - origin[1])))
        point = origin + z * np.array([math.cos(bearing), math.sin(bearing), 0.0])
        method = "width"
    if point is None:
        return BoxRange(math.nan, bearing, "none")
    ray_xy = np.array([point[0] - origin[0], point[1] - origin[1]])
    norm = float(np.hypot(*ray_xy))
    if norm > 1e-9 and near_surface_m > 0:
        point = point[:2] + sign * ray_xy / norm * near_surface_m
    return BoxRange(math.hypot(point[0], point[1]), math.atan2(point[1], point[0]), method)
