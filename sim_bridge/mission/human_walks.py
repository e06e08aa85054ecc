"""The judge's human walking: where she goes to be seen by a robot, for :class:`sim_bridge.mission.phases.
MissionRunner`, which mixes this class in (its judge, mission, static world and waits).

The walks themselves are pure functions of the world (:mod:`sim_bridge.mission.walks`); these methods make her
walk them through the judge and check, as a person would, that the robot still faces her when she gets there.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from sim_bridge.mission import walks
from sim_bridge.mission.errors import DemoError

ROOM_WAIT_S = 20.0  # [s] of sim time she waits for a robot with no room in front of it to turn round
VIEW_TRIES = 3  # walks into a robot's view, at most: she looks again when she gets there (it may have turned)
VIEW_SLACK_DEG = 5.0  # [deg] beyond the widest spot she would choose: the robot has turned away from her
# [m] from the messenger, where she stands when no spot is free nearer: the far end of the span the trials place
# her in for her first command (sim_bridge.trials.placement.PlacementParams.human_distance_m, 2.7-4.5 m)
FARTHER_READ_DISTANCES_M = (3.9, 4.3)
FOLLOW_VIEW_DEG = 28.0  # [deg] she is this near the package robot's heading when it is to follow her
#: [m] she stands this much farther than the nearest distance a robot's camera has her face in frame
FACE_MARGIN_M = 0.2
FOLLOW_ON_M = 1.0  # [m] she walks on to end this much beyond the package robot's follow distance, if the room lets her
FOLLOW_SETTLE_S = 10  # [s] at most, for the package robot to back off to its follow distance before she walks on


class HumanWalker:
    """The human's walks (mixed into :class:`~sim_bridge.mission.phases.MissionRunner`)."""

    def clearance(self) -> walks.Clearance:
        """The static world's wall-distance field (built on first use)."""
        if self._clearance is None:
            self._clearance = walks.clearance_field(self.static)
        return self._clearance

    def _robot_poses(self) -> list[tuple[float, float, float]]:
        """Where both robots truly are now (those with a truth pose yet)."""
        return [p for p in (self.judge.pose(self.m.package), self.judge.pose(self.m.messenger)) if p is not None]

    def _walk(self, phase: str, x: float, y: float, heading_rad: float = math.nan, speed_m_s: float = 0.8) -> None:
        """Walk to (x, y) and wait until there (and turned, if a heading is given)."""
        self.judge.human(body="neutral", x=x, y=y, heading_rad=heading_rad, walk_speed_m_s=speed_m_s)

        def there():
            h = self.judge.pose(self.m.human)
            if h is None or math.hypot(h[0] - x, h[1] - y) > 0.1:
                return False
            return math.isnan(heading_rad) or abs(math.remainder(h[2] - heading_rad, 2 * math.pi)) < math.radians(5)

        self.wait(phase, f"the human to walk to ({x:.1f}, {y:.1f})", there, 60.0)

    def human_walks_in_front_of_messenger(self, phase: str) -> None:
        """The human walks round the robots to where the messenger's camera sees her, and faces it."""
        # the messenger's low camera sees a person's shoulders only from about 2.6 m on; where shelves leave no
        # room that near, she stands farther, as far as the trials place her for her first command (development
        # seed depot 478)
        self.human_walks_in_front_of(phase, self.m.messenger, distances=(2.9, 3.2, 2.7, 3.5),
                                     offsets=(0, 8, -8, 15, -15, 22, -22, 26, -26),
                                     farther=FARTHER_READ_DISTANCES_M)

    def human_walks_in_front_of(self, phase: str, robot: str, distances, offsets, face_away: bool = False,
                                room_wait_s: float | None = ROOM_WAIT_S, farther=(),
                                half_width_m: float = walks.VIEW_HALF_WIDTH_M) -> bool:
        """The human walks round the robots into ``robot``'s camera view, facing it (or facing away).

        A robot may still be turning while she walks (it squares up, or turns to a person it sees): like a
        person, she looks again when she gets there and steps in front of it once more if it faces elsewhere
        (at most :data:`VIEW_TRIES` walks). With no room in front of it she waits up to ``room_wait_s`` for it
        to turn round, then fails the phase; with ``room_wait_s`` None she does not wait and returns False
        (the caller has her try again later). ``farther`` distances are tried only when none of ``distances``
        has a spot; ``half_width_m`` is how much of her either side must be in view (her arms out: the default).
        True once she has walked."""
        other = self.m.package if robot == self.m.messenger else self.m.messenger
        for _ in range(VIEW_TRIES):
            waited = 0.0
            while (walk := self._walk_in_front_of(robot, other, distances, offsets, face_away, farther,
                                                  half_width_m)) is None:
                # no room in front of it (it faces a wall, the other robot beside it): she waits for it to turn
                # round, as an idle messenger facing a wall does, then looks again
                if room_wait_s is None:
                    return False
                if waited >= room_wait_s:
                    raise DemoError(phase, f"a spot in front of the {robot} the human can walk to",
                                    f"none in {room_wait_s:.0f} s; {robot}: {self.judge.state(robot)}; "
                                    f"{self.where()}")
                self.hold(2.0)
                waited += 2.0
            for wx, wy in walk.route[:-1]:
                self._walk(phase, wx, wy)
            x, y = walk.route[-1]
            self._walk(phase, x, y, heading_rad=walk.heading_rad)
            self.hold(1.0)
            if self._in_view_of(robot, max(abs(o) for o in offsets) + VIEW_SLACK_DEG):
                return True
        return True

    def _walk_in_front_of(self, robot: str, other: str, distances, offsets, face_away: bool, farther,
                          half_width_m: float = walks.VIEW_HALF_WIDTH_M):
        """Her best walk into ``robot``'s view at ``distances``, else at ``farther`` ones (None: no spot)."""
        for ds in (distances, farther):
            if not ds:
                continue
            walk = walks.walk_in_front_of(self.judge.pose(robot), self.judge.pose(other), self.judge.pose(self.m.human),
                                          self.static, self.clearance(), ds, offsets, face_away=face_away,
                                          half_width_m=half_width_m)
            if walk is not None:
                return walk
        return None

    def _in_view_of(self, robot: str, within_deg: float) -> bool:
        """Whether the human stands within ``within_deg`` of ``robot``'s heading (truth; the judge plays her)."""
        r, h = self.judge.pose(robot), self.judge.pose(self.m.human)
        off = math.remainder(math.atan2(h[1] - r[1], h[0] - r[0]) - r[2], 2 * math.pi)
        return abs(math.degrees(off)) <= within_deg


@functools.lru_cache(maxsize=64)
def nearest_read_m(robot_kind: str, height_m: float, body: str = "stop_crossed") -> float:
    """[m] the nearest distance, straight ahead of a ``robot_kind`` robot's default camera, at which a person of
    ``height_m`` facing it gives landmarks under MediaPipe's envelope (sim_bridge.landmark_envelope): where
    she knows to stand to be read, as a person learns where a robot sees her.

    >>> 3.5 < nearest_read_m("package", 1.75) < 3.8 and 1.9 < nearest_read_m("messenger", 1.75) < 2.3
    True
    """
    from sim_bridge.humans import BodyDims, human_landmarks_3d  # noqa: PLC0415 - the judge only
    from sim_bridge.render import project_landmarks  # noqa: PLC0415
    from sim_bridge.robot_specs import ROBOT_KINDS  # noqa: PLC0415

    info = ROBOT_KINDS[robot_kind].camera.info()
    dims = BodyDims().scaled(height_m / 1.75)
    for d in np.arange(0.5, 10.0, 0.05):
        lm = project_landmarks(human_landmarks_3d(body, float(d), 0.0, math.pi, dims), (0.0, 0.0, 0.0), info)
        if lm is not None and (lm[:, 3] > 0.5).sum() >= 8:
            return float(d)
    return math.inf


def stop_distances(height_m: float) -> tuple[float, ...]:
    """[m] where she stands in front of the package robot to give the stop, best first: near its follow
    distance, never nearer than its camera has her face in frame (plus :data:`FACE_MARGIN_M`)."""
    least = nearest_read_m("package", height_m) + FACE_MARGIN_M
    return tuple(d for d in (4.5, 4.8, 4.3, 4.0, 3.8, 5.2) if d >= least - 1e-6)

