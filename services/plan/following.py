"""The package robot's two follow states (``following_messenger``, ``following_human``) for
:class:`services.plan.behaviour.Behaviour`, which mixes this class in: the same state, tracks and boxes.

Following uses the depth track (:class:`~shared.messages.TrackEstimate`) when there is one and otherwise the
detection box (box-size ranging, as in the paper); every command is checked like a DWA sample. A target out
of view is looked for where it was last seen, and given up after ``follow_lost_s``. Following a human who
stopped, a messenger that comes up to gesture ends it.
"""

from __future__ import annotations

import math

import numpy as np

from .astar import nearest_free_xy
from .behaviour_params import FOLLOW_MESSENGER, WATCHING
from .dwa import dwa_step, safe_command
from .follow import follow_command


class Following:
    """The follow states' step (:meth:`_follow`); mixed into :class:`~services.plan.behaviour.Behaviour`."""

    def _messenger_came_to_gesture(self, now: float) -> bool:
        """Following a person who stopped, a messenger came up to this robot and stopped: it is about to gesture.

        It has to have moved ``head_on_moved_m`` from where its last gesture was read (a messenger that stayed
        where it drew is not coming), to rest within ``head_on_range_m``, while this robot holds still, and
        ``came_to_gesture_after_s`` after that gesture was read (before, it is stepping out of the way).
        """
        p = self.params
        pose = self.pose(now)
        if (pose is None or self._messenger_at_gesture is None or abs(pose.v) > p.gesture_speed_m_s
                or now - self._gesture_read_at < p.came_to_gesture_after_s):
            return False
        c, s_ = math.cos(pose.yaw), math.sin(pose.yaw)
        for t in self._fresh_tracks(now):
            if t.msg.label not in p.messenger_labels or not t.msg.valid:
                continue
            moving = math.hypot(t.msg.vx, t.msg.vy) >= p.gesture_speed_m_s
            if moving or math.hypot(t.msg.x, t.msg.y) > p.head_on_range_m:
                continue
            at = (pose.x + c * t.msg.x - s_ * t.msg.y, pose.y + s_ * t.msg.x + c * t.msg.y)
            if math.dist(at, self._messenger_at_gesture) >= p.head_on_moved_m:
                return True
        return False

    def _on_free_floor(self, x: float, y: float) -> bool:
        """Whether a follow target at map (x, y) [m] can stand there: not inside a mapped wall or shelf
        (``follow_min_clearance_m``). Unknown (no map, no map position): yes."""
        if self.navigator is None or not (math.isfinite(x) and math.isfinite(y)):
            return True
        return float(self.navigator.static.clearance_at(x, y)) >= self.params.follow_min_clearance_m

    def _follow_route(self, now: float, pose, target_xy: tuple[float, float], set_distance_m: float,
                      dynamic, discs) -> tuple[float, float] | None:
        """(v, w) along an A* route to the follow target at map ``target_xy`` [m], round the map and ``discs``
        (what it tracks and its scan shows), to the first route point within ``set_distance_m`` of her; None
        with no map, no route or no admissible velocity. The route is kept ``follow_replan_s`` and replanned
        sooner when she moved ``follow_replan_moved_m``.

        The straight line to a person who walked on past a shelf's corner runs into the shelf, and to one who
        walked on past the messenger, into the messenger; there the P-law stands still ("obstacle ahead,
        slowed"), and DWA aimed past the obstacle alone stalls beside it (development seed testbed 364: 4.4 m
        behind her, the messenger that had stepped aside 0.3 m in front of it)."""
        p = self.params
        if self.navigator is None:
            return None
        cached = self._follow_path
        if (cached is None or now - cached[0] >= p.follow_replan_s
                or math.dist(cached[1], target_xy) >= p.follow_replan_moved_m):
            costmap = self.navigator.costmap_with(discs)
            goal = nearest_free_xy(costmap, *target_xy, radius_m=p.follow_goal_snap_m)
            result = self.navigator.route((pose.x, pose.y), goal, costmap) if goal is not None else None
            path = result.path_xy if result is not None and result.ok else None
            self._follow_path = cached = (now, target_xy, path)
        path = cached[2]
        if path is None or len(path) < 2:
            return None
        near = np.hypot(path[:, 0] - target_xy[0], path[:, 1] - target_xy[1]) <= set_distance_m
        if not near.any():
            return None
        end = int(np.argmax(near))  # the first route point within the set distance of her
        if end == 0:
            return None
        out = dwa_step(pose, tuple(path[end]), path[:end + 1], self.navigator.static, dynamic, p.nav.limits,
                       p.nav.dwa)
        return (out.v, out.w) if out.status == "ok" else None

    def _follow(self, now: float) -> tuple[float, float, bool]:
        p = self.params
        messenger = self.state == FOLLOW_MESSENGER
        labels = p.messenger_labels if messenger else p.human_labels
        fparams = p.follow_messenger if messenger else p.follow_human
        who = "messenger" if messenger else "human"
        if not messenger and self._messenger_came_to_gesture(now):
            self._enter(WATCHING, "the messenger came up to gesture: stopped following the human, watching it", now)
            return 0.0, 0.0, False
        targets, inside = [], []  # tracks on free floor; bearings [rad] of those inside a wall or shelf
        for t in self._fresh_tracks(now):
            if t.msg.label in labels:
                if self._on_free_floor(t.msg.map_x, t.msg.map_y):
                    targets.append(t)
                else:
                    inside.append(math.atan2(t.msg.y, t.msg.x))
        # a box where a track stood inside a shelf is that same false target (its box range is too rough to say)
        boxes = [b for label, b in self._boxes.items() if label in labels and now - b.received <= p.track_timeout_s
                 and not any(abs(math.remainder(b.where.bearing_rad - a, 2 * math.pi)) < p.follow_same_bearing_rad
                             for a in inside)]
        if not targets and not boxes:
            lost_for = now - self._last_target_seen
            if lost_for > p.follow_lost_s:
                self._enter(WATCHING, f"lost the {who} for {lost_for:.0f} s: stopped following", now)
                return 0.0, 0.0, False
            # turn (in place) to where it last saw one: it may have turned away after the messenger meanwhile
            pose = self.pose(now)
            seen = [self._seen_heading[label] for label in labels if label in self._seen_heading]
            error = math.remainder(seen[-1] - pose.yaw, 2 * math.pi) if seen and pose is not None else 0.0
            if abs(error) > p.follow_turn_tolerance_rad:
                w = max(-p.search_rate_rad_s, min(p.search_rate_rad_s, error))
                self.detail = (f"following the {who}: target lost {lost_for:.1f} s, turning to where it was seen "
                               f"({math.degrees(error):+.0f} deg)")
                return 0.0, w, False
            self.detail = f"following the {who}: target lost {lost_for:.1f} s, holding still"
            return 0.0, 0.0, False
        self._last_target_seen = now
        pose = self.pose(now)
        speed_ff = 0.0
        if targets:  # a depth track: range and bearing from it, target velocity from its map positions
            source = "depth"
            target = min(targets, key=lambda t: math.hypot(t.msg.x, t.msg.y))
            rng = math.hypot(target.msg.x, target.msg.y)
            bearing = math.atan2(target.msg.y, target.msg.x)
            if pose is not None and math.isfinite(target.msg.map_x):
                ux, uy = target.msg.map_x - pose.x, target.msg.map_y - pose.y
                norm = math.hypot(ux, uy)
                if norm > 1e-6:
                    speed_ff = (target.vx_map * ux + target.vy_map * uy) / norm
        else:  # no depth: box-size ranging; the target's speed along the line of sight = ours + range rate
            source = "box"
            box = min(boxes, key=lambda b: b.where.range_m)
            rng, bearing = box.where.range_m, box.where.bearing_rad
            if pose is not None:
                speed_ff = pose.v * math.cos(bearing) + box.range_rate
        v, w = follow_command(rng, bearing, fparams, p.nav.limits, target_speed_m_s=speed_ff)
        if pose is None:
            self.detail = f"following the {who}: no fresh odometry, holding still"
            return 0.0, 0.0, False
        # its scan too: a robot beside it, or too near and low for its camera (the messenger it drove up to while
        # following her), is in no track; the returns where it sees the target are the target
        aim_at = (pose.x + rng * math.cos(pose.yaw + bearing), pose.y + rng * math.sin(pose.yaw + bearing))
        dynamic, discs = self._with_scan(now, *self._obstacles(now, exclude=labels), target_xy=aim_at)
        costmap = self.navigator.static if self.navigator is not None else None
        v, w, ok = safe_command(pose, v, w, costmap, dynamic, p.nav.limits, p.nav.dwa)
        how = "" if ok else "; obstacle ahead, slowed"
        if not ok and rng > fparams.set_distance_m + p.follow_detour_m:
            # something stands between it and the target (a shelf's corner she walked past, the messenger that
            # drew): along the route A* finds round it, else with DWA alone towards the place set_distance short
            # of the target
            routed = self._follow_route(now, pose, aim_at, fparams.set_distance_m, dynamic, discs)
            if routed is not None and routed[0] > v:
                v, w, how = routed[0], routed[1], "; following the route round an obstacle"
            else:
                reach = rng - fparams.set_distance_m
                aim = (pose.x + reach * math.cos(pose.yaw + bearing), pose.y + reach * math.sin(pose.yaw + bearing))
                out = dwa_step(pose, aim, None, costmap, dynamic, p.nav.limits, p.nav.dwa)
                if out.status == "ok" and out.v > v:
                    v, w, how = out.v, out.w, "; steering round an obstacle"
        self.detail = f"following the {who} at {rng:.2f} m ({source}; set {fparams.set_distance_m:.2f} m)" + how
        return v, w, False
