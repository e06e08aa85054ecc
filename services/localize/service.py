"""``waggle localize --robot ID --map FILE|testbed --pose X,Y,YAW``: the robot's odometry frame on the map.

Inputs: ``base/odom`` (a short history, newest drives the clock) and ``base/scan`` (LaserScan, latest).
Output: ``localize/map_to_odom`` (Pose2D): where the odometry frame lies on the map, after each scan that
fits the map (:func:`services.localize.matcher.match_scan`) and once a second regardless (late subscribers).
Every service that puts the robot on the map composes its odometry with it (:mod:`shared.localization`).

It matches at most ``--rate`` times a second (the scanners give 5), using the
odometry sample nearest the scan's stamp as the prior, and only once odometry has moved ``UPDATE_MIN_D`` or
turned ``UPDATE_MIN_A`` since the last match (a turn on the spot corrects the heading alone). A scan with too
few returns, or one that fits nowhere near the prior, changes nothing and is counted; a bad message is
rejected. After ``LOST_AFTER`` misses in a row, each from a scan of ``LOST_MIN_POINTS`` returns or more
(odometry that jumped: a robot pushed, or wheels spinning against an obstacle), it searches a window twice
and then four times as wide, on a grid as much coarser, before the usual fine match; after ``RELOCATE_AFTER``
it also searches every heading within ``RELOCATE_M`` of where it believes it is, and takes only a fit that
scores ``RELOCATE_SCORE`` or better (a scanner that sees all round only). A good fit on the search window's
border (odometry that drifted more than a window since the last match, across floor where too little was in view
to match) is sought once more in the same window centred on it.

Between matches it takes odometry's systematic heading drift and turn error off as the robot moves
(:mod:`services.localize.drift`, fitted from the matches themselves): across open floor, where no wall is in
range, dead reckoning then bends far less. ``--no-drift`` turns that off.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import math
import sys

from services.localize.drift import HeadingDrift
from services.localize.matcher import MatchParams, distance_field, match_scan, scan_points
from shared import keys
from shared.localization import OdomOnMap, odom_frame_from
from shared.messages import LaserScan, Odometry, Pose2D
from shared.service import Service, Transport, parse_pose, pose_arg, run_service, service_parser

NAME = "localize"
ODOM_HISTORY = 200  # samples kept to find the one nearest a scan's stamp (4 s at 50 Hz)
REPUBLISH_S = 1.0  # [s] the frame goes out at least this often
#: Each match moves the frame this fraction of the way: one scan's fit is good to a few centimetres and about
#: half a degree, so a few are averaged, while the frame must keep up with a turning robot's odometry (0.6 and
#: 5 matches a second: the lowest heading error of 0.35/0.6/1.0 at 2 and 5 Hz on the drives of
#: ``python -m sim_bridge.checks.localize_drive`` seeds 100-101, development seeds)
BLEND = 0.6
LOST_AFTER = 5  # misses in a row before the search window widens
# A miss counts towards being lost only from a scan with this many returns, and only such a scan is searched
# wider: a few returns on open floor (the messenger's lidar reaching one rack end, or the package robot's body)
# say nothing of where the robot is, and a wide search fits them anywhere. Counted as misses, they sent a
# messenger crossing a depot's open floor into the wide search, which jumped it 0.8 m and 16 deg onto a wrong fit
# of 12 returns (development seed 443). A tenth of the messenger's 360 beams, a quarter of the package robot's 140.
LOST_MIN_POINTS = 36
# A match moves the robot's map position only once odometry says it moved UPDATE_MIN_D since the last match that
# did, and a scan is matched at all only once it moved that far or turned UPDATE_MIN_A (a turn on the spot
# corrects the heading alone). Standing still, every scan sees the same thing, and averaging each one's fit pulled
# a messenger that stood aligning (turning a few degrees to and fro) 1.4 m off over 50 s (development seed 443 of
# the depot: few walls in range, the package robot's body among the returns); odometry that does not move is
# better than repeated fits of one view. (Nav2's AMCL gates its updates so, at 0.25 m and 0.2 rad: that left
# the messenger on the depot's development drives, seeds 100-101, too few matches where it passed walls.)
UPDATE_MIN_D = 0.1  # [m]
UPDATE_MIN_A = 0.05  # [rad]
MAX_WIDEN = 4  # widest window: 4 x (0.2 m, 4 deg)
# Lost for good (a robot pushed or spun by a collision, its wheels slipping while odometry counted): after this
# many misses in a row, every few scans a search all round in heading and RELOCATE_M either way, a match kept
# only at RELOCATE_SCORE or better (a wider search finds more wrong fits that score well)
RELOCATE_AFTER = 4 * LOST_AFTER
RELOCATE_EVERY = LOST_AFTER
RELOCATE_M = 1.0  # [m]
RELOCATE_SCORE = 0.75
# [rad] and only with a scan this wide: the package robot's 69 deg depth-camera scan fitted a wrong heading
# ~100 deg off while it stood watching (a decoded goal 12 m off in the first try of this session's report runs)
RELOCATE_MIN_SPAN_RAD = math.radians(300.0)
# [rad] of drift taken off the frame since it was last sent that make it go out before the next match: a
# consumer composing its odometry with an old frame would miss the correction
DRIFT_SEND_RAD = math.radians(0.05)


class LocalizeService(Service):
    """Thin wrapper: odometry and scans in, the matcher's correction out."""

    def __init__(self, transport: Transport, robot: str, occupancy, start: tuple[float, float, float],
                 rate_hz: float = 5.0, params: MatchParams | None = None, worker: str | None = None,
                 learn_drift: bool = True) -> None:
        super().__init__(transport, robot, NAME, worker)
        self.field = distance_field(occupancy)
        self.params = params or MatchParams()
        self.frame = OdomOnMap(start)
        self.period_s = 1.0 / rate_hz
        self.odom_in = self.queue(keys.odom(robot), Odometry, maxlen=64, drives_clock=True)
        self.scan_in = self.latest(keys.scan(robot), LaserScan)
        # (odometry, odometry's signed travel [m], its unwrapped turn [rad] since start) for the scans' stamps
        self.history: collections.deque[tuple[Odometry, float, float]] = collections.deque(maxlen=ODOM_HISTORY)
        self.travel_m = 0.0  # odometry's signed travel [m]
        self.turn_rad = 0.0  # odometry's unwrapped turn [rad]
        self.drift = HeadingDrift() if learn_drift else None  # None: odometry's heading as it is between matches
        self._drift_unsent = 0.0  # [rad] taken off since the frame was last sent
        self.counts = {"matched": 0, "no fit": 0, "no odometry": 0, "too few returns": 0, "not moved": 0}
        self.misses = 0  # in a row
        self.last_why = ""
        self._matched_at = -math.inf
        self._moved_at: tuple[float, float] | None = None  # odometry's position at the last match that moved it
        self._turned_at = 0.0  # [rad] odometry's heading at the last match
        self._sent_at = -math.inf

    def _odom_at(self, stamp: float) -> tuple[Odometry, float, float] | None:
        if not self.history:
            return None
        best = min(self.history, key=lambda entry: abs(entry[0].stamp - stamp))
        return best if abs(best[0].stamp - stamp) <= 0.1 else None

    def handle_scan(self, scan: LaserScan) -> bool:
        """Match one scan; True if the frame was corrected."""
        found = self._odom_at(scan.stamp)
        if found is None:
            self.counts["no odometry"] += 1
            return False
        odom, travel, turn = found
        moved = turned = True
        if self._moved_at is not None and self.misses < LOST_AFTER:
            moved = math.hypot(odom.x - self._moved_at[0], odom.y - self._moved_at[1]) >= UPDATE_MIN_D
            turned = abs(math.remainder(odom.yaw - self._turned_at, 2 * math.pi)) >= UPDATE_MIN_A
            if not (moved or turned):
                self.counts["not moved"] += 1
                return False
        points = scan_points(scan.angle_min_rad, scan.angle_increment_rad, scan.ranges, self.params.max_points)
        if len(points) < self.params.min_points or self.misses >= LOST_AFTER and len(points) < LOST_MIN_POINTS:
            self.counts["too few returns"] += 1
            self.last_why = f"{len(points)} returns (< {self.params.min_points}; {LOST_MIN_POINTS} when lost)"
            return False
        prior = self.frame.to_map(odom.x, odom.y, odom.yaw)
        widen = min(MAX_WIDEN, 2 ** (self.misses // LOST_AFTER)) if self.misses >= LOST_AFTER else 1
        # only a scan all round can tell its heading on its own: a camera's narrow scan fits many headings
        all_round = abs(scan.angle_increment_rad) * len(scan.ranges) >= RELOCATE_MIN_SPAN_RAD
        relocate = all_round and self.misses >= RELOCATE_AFTER and self.misses % RELOCATE_EVERY == 0
        if relocate:
            p = self.params
            wide = dataclasses.replace(p, window_m=RELOCATE_M, step_m=0.1, window_rad=math.pi,
                                       step_rad=math.radians(3.0))
            found = match_scan(self.field, points, prior, wide)
            if found.ok and found.score >= RELOCATE_SCORE:
                prior = found.pose
                self.counts["relocated"] = self.counts.get("relocated", 0) + 1
        elif widen > 1:  # lost: a coarse search over a wider window first, then the usual one round its best
            p = self.params
            wide = dataclasses.replace(p, window_m=p.window_m * widen, step_m=p.step_m * widen,
                                       window_rad=p.window_rad * widen, step_rad=p.step_rad * widen)
            coarse = match_scan(self.field, points, prior, wide)
            if coarse.ok:
                prior = coarse.pose
        match = match_scan(self.field, points, prior, self.params)
        if not match.ok and match.on_edge and match.score >= self.params.min_score:
            # a good fit on the window's border: odometry drifted further than one window since the last match
            # (a package robot driving 9 m down a depot aisle, its narrow scan seeing too little to match on the
            # way, came 5 deg and then 12 deg off; development seed 456). The same window once more, centred on
            # that fit, looks just past the border; a fit inside it counts like any other.
            again = match_scan(self.field, points, match.pose, self.params)
            if again.ok:
                match = again
                self.counts["window slid"] = self.counts.get("window slid", 0) + 1
        if not match.ok:
            self.counts["no fit"] += 1
            if len(points) >= LOST_MIN_POINTS:  # enough of the map in view that not fitting it means something
                self.misses += 1
            self.last_why = match.why
            return False
        found_again = self.misses >= LOST_AFTER
        self.misses = 0
        if self.drift is not None:
            if found_again:  # odometry may have jumped while it was lost: no pair across that
                self.drift.break_chain()
            self.drift.add_match(match.pose[2], odom.yaw, travel, turn)
        # the first match, and the first after being lost: all the way
        a = BLEND if self.counts["matched"] and not found_again else 1.0
        if moved:
            x, y, yaw = odom_frame_from(match.pose, (odom.x, odom.y, odom.yaw))
            ox, oy, oyaw = self.frame.origin
            self.frame.update(Pose2D(x=ox + a * (x - ox), y=oy + a * (y - oy),
                                     yaw=oyaw + a * math.remainder(yaw - oyaw, 2 * math.pi)))
            self._moved_at = (odom.x, odom.y)
        else:  # turned on the spot: its heading only, about where it stands
            _, _, yaw_now = self.frame.to_map(odom.x, odom.y, odom.yaw)
            self._turn_frame(odom, a * math.remainder(match.pose[2] - yaw_now, 2 * math.pi))
        self._turned_at = odom.yaw
        self.counts["matched"] += 1
        self.processed += 1
        return True

    def _turn_frame(self, odom: Odometry, turn: float) -> None:
        """Turn the frame by ``turn`` [rad] about the robot's map position at ``odom``: it stays where it is on
        the map and goes on along the turned heading."""
        px, py, _ = self.frame.to_map(odom.x, odom.y, odom.yaw)
        ox, oy, oyaw = self.frame.origin
        c, s = math.cos(turn), math.sin(turn)
        self.frame.update(Pose2D(x=px + c * (ox - px) - s * (oy - py), y=py + s * (ox - px) + c * (oy - py),
                                 yaw=oyaw + turn))

    def step(self) -> None:
        for odom in self.odom_in.drain():
            if not all(math.isfinite(v) for v in (odom.x, odom.y, odom.yaw)):
                self.reject("bad Odometry", "non-finite pose")
                continue
            if self.history and odom.stamp < self.history[-1][0].stamp:
                self.history.clear()  # time went back (a restarted simulator): start again
                if self.drift is not None:
                    self.drift.break_chain()
            if self.history:
                self._advance(self.history[-1][0], odom)
            self.history.append((odom, self.travel_m, self.turn_rad))
        now = self.clock.now()
        if now - self._matched_at >= self.period_s:
            scan = self.scan_in.take()
            if scan is not None:
                self._matched_at = now
                if self.handle_scan(scan):
                    self._send(now)
        if now - self._sent_at >= REPUBLISH_S or abs(self._drift_unsent) >= DRIFT_SEND_RAD:
            self._send(now)

    def _advance(self, before: Odometry, after: Odometry) -> None:
        """Count odometry's signed travel and turn from ``before`` to ``after`` and take the drift and turn error
        over them off the frame."""
        dx, dy = after.x - before.x, after.y - before.y
        ds = dx * math.cos(before.yaw) + dy * math.sin(before.yaw)  # [m] along the heading: backwards is negative
        dpsi = math.remainder(after.yaw - before.yaw, 2 * math.pi)  # [rad] (its samples lie far less than pi apart)
        self.travel_m += ds
        self.turn_rad += dpsi
        if self.drift is None:
            return
        # odometry turned rate * ds + scale * dpsi more than the robot did: turn the frame back by that about the
        # robot's map position, so that the robot stays where it is on the map and goes on along the corrected
        # heading
        rate, scale = self.drift.fit()  # one solve per odometry sample
        turn = -(rate * ds + scale * dpsi)
        if turn == 0.0:
            return
        self._turn_frame(after, turn)
        self._drift_unsent += turn

    def _send(self, now: float) -> None:
        x, y, yaw = self.frame.origin
        self.publish(keys.map_to_odom(self.robot), Pose2D(x=x, y=y, yaw=yaw, name=self.robot, stamp=max(0.0, now)))
        self._sent_at = now
        self._drift_unsent = 0.0


def build_parser() -> argparse.ArgumentParser:
    """``waggle localize --robot ID --map FILE|testbed [--pose X,Y,YAW] [--rate HZ]``."""
    parser = service_parser(NAME, "the robot's odometry frame on the map, from its scans")
    parser.add_argument("--map", default=None, help="map_server YAML or 'testbed' (required)")
    parser.add_argument("--pose", type=pose_arg, default="0,0,0", help="start pose on the map X,Y,YAW [m, m, rad]")
    parser.add_argument("--rate", type=float, default=5.0, help="matches per second at most (default 5)")
    parser.add_argument("--no-drift", action="store_true",
                        help="do not learn and take off odometry's heading drift between matches")
    return parser


def build(transport: Transport, args: argparse.Namespace) -> LocalizeService:
    """The service for parsed flags (``waggle localize`` over zenoh, ``waggle trials`` in-process)."""
    from shared.maps import MapError, load_any_map

    if not args.map:
        raise ValueError("--map: required (a map_server YAML or 'testbed')")
    if not (math.isfinite(args.rate) and 0.1 <= args.rate <= 20.0):
        raise ValueError(f"--rate {args.rate}: expected Hz in [0.1, 20]")
    try:
        occupancy = load_any_map(args.map)
    except (MapError, OSError) as exc:
        raise ValueError(str(exc)) from None
    start = args.pose if isinstance(args.pose, tuple) else parse_pose(args.pose)
    return LocalizeService(transport, args.robot, occupancy, start, rate_hz=args.rate, worker=args.worker,
                           learn_drift=not args.no_drift)


def main(argv: list[str] | None = None) -> int:
    return run_service(argv, build_parser(), build)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
