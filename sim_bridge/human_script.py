"""A scripted person of the simulated world: where she walks, where she faces and which pose her limbs take.

Positions and headings move linearly between the keyframes of her script (a scenario's ``script:``, or the
demo's orders at run time); body poses blend over :data:`BODY_BLEND_S`. :class:`sim_bridge.world.World` owns
her physics body and steps her.
"""

from __future__ import annotations

import collections
import math

import pymunk

from shared.equations import wrap_angle
from sim_bridge.humans import BodyDims, PoseAngles

#: [s] a human's body pose blends into the next one over this long (limbs move, they do not jump)
BODY_BLEND_S = 0.5


class ScriptedHuman:
    """A scripted person: x/y and heading move linearly from the previous keyframe's time (any
    keyframe, or 0) to each keyframe's t; the body pose switches at t, blended over 0.5 s."""

    def __init__(self, entry, dims: BodyDims) -> None:
        self.entry, self.name, self.dims = entry, entry.name, dims
        x0, y0, h0 = entry.pose
        self.start = (x0, y0, h0)
        self.pos_keys: list[tuple[float, float, float, float]] = []  # (t0, t1, x, y)
        self.head_keys: list[tuple[float, float, float]] = []  # (t0, t1, heading)
        prev_t = 0.0
        for k in entry.script:
            if k.x is not None:
                self.pos_keys.append((prev_t, k.t, k.x, k.y))
            if k.heading is not None:
                self.head_keys.append((prev_t, k.t, k.heading))
            prev_t = k.t
        self.body_keys = [(0.0, entry.body)] + [(k.t, k.body) for k in entry.script if k.body is not None]
        self.x, self.y, self.heading = x0, y0, h0
        self.angles: PoseAngles = entry.body
        self.distance = 0.0  # walked [m], drives the gait
        self.body: pymunk.Body | None = None
        self.trail: collections.deque[tuple[float, float, float]] = collections.deque(maxlen=50_000)

    def position_at(self, t: float) -> tuple[float, float]:
        x, y = self.start[0], self.start[1]
        for t0, t1, xk, yk in self.pos_keys:
            if t >= t1:
                x, y = xk, yk
                continue
            if t > t0:
                s = (t - t0) / (t1 - t0)
                x, y = x + s * (xk - x), y + s * (yk - y)
            break
        return x, y

    def heading_at(self, t: float) -> float:
        h = self.start[2]
        for t0, t1, hk in self.head_keys:
            if t >= t1:
                h = hk
                continue
            if t > t0:
                h = h + (t - t0) / (t1 - t0) * wrap_angle(hk - h)
            break
        return h

    def order(self, now: float, body: PoseAngles | None, x: float | None, y: float | None,
              heading: float | None, walk_speed_m_s: float) -> None:
        """Replace the rest of the script from ``now``: walk to (x, y), then turn to ``heading``.

        While walking the person faces where she goes, as people do.
        """
        cur_x, cur_y = self.position_at(now)
        cur_h = self.heading_at(now)
        self.start = (cur_x, cur_y, cur_h)
        self.pos_keys = [(now, now, cur_x, cur_y)]
        self.head_keys = [(now, now, cur_h)]
        t = now
        if x is not None and y is not None and math.hypot(x - cur_x, y - cur_y) > 1e-3:
            walk_dir = math.atan2(y - cur_y, x - cur_x)
            turn_s = max(0.3, abs(float(wrap_angle(walk_dir - cur_h))) / 2.0)
            self.head_keys.append((t, t + turn_s, walk_dir))
            t_arrive = t + turn_s + math.hypot(x - cur_x, y - cur_y) / walk_speed_m_s
            self.pos_keys.append((t + turn_s, t_arrive, x, y))
            t, cur_h = t_arrive, walk_dir
        if heading is not None:
            self.head_keys.append((t, t + max(0.3, abs(float(wrap_angle(heading - cur_h))) / 2.0), heading))
        self.body_keys = [(tk, a) for tk, a in self.body_keys if tk <= now]
        if body is not None:
            self.body_keys.append((now, body))

    def angles_at(self, t: float, blend_s: float = BODY_BLEND_S) -> PoseAngles:
        prev, cur, t_cur = self.body_keys[0][1], self.body_keys[0][1], 0.0
        for tk, angles in self.body_keys[1:]:
            if t >= tk:
                prev, cur, t_cur = cur, angles, tk
        if t - t_cur < blend_s:
            return prev.lerp(cur, (t - t_cur) / blend_s)
        return cur
