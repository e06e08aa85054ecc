"""Track's message-level core: detections + depth + camera info + odometry in, estimates and gestures out.

:class:`TrackPipeline` holds no transport; :mod:`services.track.service`
feeds it messages and publishes what it returns, and tests drive it
directly. Per camera frame it

1. pairs a :class:`~shared.messages.Detections` with the depth
   :class:`~shared.messages.Image` of the same ``frame_seq`` (a bounded
   buffer of recent depth frames);
2. puts detections back in frame order: several detect workers share the
   stream, so their results arrive out of order. A detection waits in a
   short reorder buffer until it is the next frame and its depth frame is
   there, or ``reorder_lag_frames`` newer results have come (the missing
   frame was dropped upstream), or ``reorder_wait_s`` passed; a result for
   a frame older than one already handled is stale and dropped (counted);
   one from far before (``restart_frames``) means the camera restarted, and
   the pipeline starts over. The very first result is handled at once;
3. picks the target's box (label, score), estimates its depth
   (:mod:`~services.track.depth`), puts it on the ground plane
   (:mod:`~services.track.ground`), and steps the Kalman filter
   (:mod:`~services.track.kalman`) -- predict-only when the frame gave no
   usable measurement. With odometry, the filter runs in the observer's
   (world-fixed) odom frame, so the observer's own turning and driving is not
   mistaken for target motion; each frame is put there with the odometry
   pose *of its own stamp* (:class:`~shared.pose_history.PoseHistory`, not
   the latest pose: a frame handled late while the robot turns would land
   off by the turn), and estimates are published back in the observer's
   frame at that pose;
4. feeds the gesture segmenter (:mod:`~services.track.segment`), unless ``TrackParams.gestures`` is off.

Every input is checked; bad input never raises, it calls ``reject(reason,
detail)`` and the frame yields no measurement.
"""

from __future__ import annotations

import collections
import dataclasses
import heapq
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from services.track.depth import DepthParams, DepthUnavailable, box_depth
from services.track.ground import GroundParams, ground_measurement, to_map
from services.track.kalman import KalmanParams, TargetTracker
from services.track.segment import GestureSegmenter, SegmentParams
from shared.camera import map_to_robot, robot_to_map
from shared.messages import CameraInfo, Detections, GestureTrace, Image, Odometry, TrackEstimate
from shared.pose_history import PoseHistory

Reject = Callable[[str, str], None]


@dataclass(frozen=True)
class TrackParams:
    """Parameters of :class:`TrackPipeline` (and, nested, of each algorithm)."""

    label: str = "messenger"  # the class to track
    min_score: float = 0.3  # boxes below this score are ignored
    depth_buffer: int = 30  # depth frames kept for pairing (~1 s at 30 Hz)
    reorder_wait_s: float = 0.15  # longest a detection waits for earlier frames [s, wall clock]
    reorder_lag_frames: int = 3  # a missing frame is given up once a detection this many frames newer is queued
    reorder_max: int = 16  # detections held at most; beyond, the oldest is processed
    restart_frames: int = 90  # a result this many frames before the last handled one means the camera restarted
    odom_to_map: tuple[float, float, float] = (0.0, 0.0, 0.0)  # pose of the odom frame in the map (x, y, yaw)
    depth: DepthParams = field(default_factory=DepthParams)
    ground: GroundParams = field(default_factory=GroundParams)
    kalman: KalmanParams = field(default_factory=KalmanParams)
    segment: SegmentParams = field(default_factory=SegmentParams)
    # cut the track into gestures: off for a target that is followed, not read (a person: her walking is no
    # gesture, and the segmenter's fit costs seconds of CPU per cut)
    gestures: bool = True


@dataclass
class FrameResult:
    """What one processed frame produced."""

    frame_seq: int
    estimate: TrackEstimate | None = None
    gesture: GestureTrace | None = None
    measured: bool = False


def _ignore(reason: str, detail: str) -> None:
    pass


def _into_observer(state, ego: tuple[float, float, float]) -> tuple[float, float, np.ndarray, np.ndarray]:
    """A filter state in the odom frame -> observer-frame position, velocity (world velocity in the
    observer's axes) and 4x4 covariance, for the observer at odom pose ``ego``."""
    x, y = map_to_robot(state.x, state.y, *ego)
    c, s = math.cos(ego[2]), math.sin(ego[2])
    rot_t = np.array([[c, s], [-s, c]])  # odom axes -> observer axes
    big = np.zeros((4, 4))
    big[:2, :2] = big[2:, 2:] = rot_t
    v = rot_t @ np.array([state.vx, state.vy])
    return float(x), float(y), v, big @ state.covariance @ big.T


class TrackPipeline:
    """Stateful per-target tracking pipeline; see the module docstring."""

    def __init__(self, params: TrackParams = TrackParams(), reject: Reject = _ignore) -> None:
        self.params = params
        self.reject = reject
        self.tracker = TargetTracker(params.kalman)
        self.segmenter = GestureSegmenter(params.segment)
        self.info: CameraInfo | None = None
        self.odom: Odometry | None = None
        self.odom_history = PoseHistory()  # odometry poses by stamp: each frame is placed at its own moment's pose
        self.depth: collections.OrderedDict[int, Image] = collections.OrderedDict()
        self._pending: list[tuple[int, float, Detections]] = []  # heap of (frame_seq, arrival wall time, msg)
        self._pending_seqs: set[int] = set()
        self._filter_in_odom = False  # the filter runs in the odom frame once odometry is known
        self.last_seq: int | None = None  # last frame handled
        self.last_stamp: float | None = None

    def restart(self, frame_seq: int) -> None:
        """Forget the frame order, the track and the gesture in progress: the camera
        stream began again at ``frame_seq``.

        Depth frames of the old stream are dropped; those of the new one (numbers
        near ``frame_seq``; the old ones were ``restart_frames`` higher) are kept.
        """
        self.tracker.reset(forget_time=True)
        self.segmenter.reset()
        self._pending.clear()
        self._pending_seqs.clear()
        self.last_seq = None
        self.last_stamp = None
        for seq in [q for q in self.depth if q > frame_seq + self.params.depth_buffer]:
            del self.depth[seq]

    # ---- inputs ------------------------------------------------------------
    def on_camera_info(self, info: CameraInfo) -> None:
        self.info = info

    def on_odom(self, odom: Odometry) -> None:
        self.odom = odom
        self.odom_history.add(odom.stamp, odom.x, odom.y, odom.yaw)

    def on_depth(self, image: Image) -> None:
        if image.encoding != "depth_mm":
            self.reject("bad depth image", f"encoding {image.encoding!r}, expected depth_mm")
            return
        self.depth[image.frame_seq] = image
        self.depth.move_to_end(image.frame_seq)
        while len(self.depth) > self.params.depth_buffer:
            self.depth.popitem(last=False)

    def on_detections(self, det: Detections, now_wall: float) -> list[FrameResult]:
        """Queue one detector result; returns the frames that became ready."""
        if self.last_seq is not None and det.frame_seq < self.last_seq - self.params.restart_frames:
            self.reject("camera restarted", f"frame {det.frame_seq} after frame {self.last_seq}: starting over")
            self.restart(det.frame_seq)
        if self.last_seq is not None and det.frame_seq <= self.last_seq:
            self.reject("stale detections", f"frame {det.frame_seq} arrived after frame {self.last_seq}")
            return self.poll(now_wall)
        if det.frame_seq in self._pending_seqs:
            self.reject("duplicate detections", f"frame {det.frame_seq} already queued")
            return self.poll(now_wall)
        heapq.heappush(self._pending, (det.frame_seq, now_wall, det))
        self._pending_seqs.add(det.frame_seq)
        return self.poll(now_wall)

    def poll(self, now_wall: float) -> list[FrameResult]:
        """Process every queued detection that is ready, in frame order."""
        out = []
        while self._pending:
            seq, arrived, det = self._pending[0]
            in_order = self.last_seq is None or seq == self.last_seq + 1
            have_depth = seq in self.depth
            waited = now_wall - arrived >= self.params.reorder_wait_s
            full = len(self._pending) > self.params.reorder_max
            newest = max(q for q, _, _ in self._pending)
            overtaken = newest - seq >= self.params.reorder_lag_frames and have_depth
            # in order with its depth: go. Out of order (an earlier frame may still come) or
            # without depth: wait, up to reorder_wait_s or while the buffer has room.
            if not ((in_order and have_depth) or overtaken or waited or full):
                break
            heapq.heappop(self._pending)
            self._pending_seqs.discard(seq)
            out.append(self._process(det))
        return out

    # ---- one frame ---------------------------------------------------------
    def _measure(self, det: Detections, depth_img: Image, info: CameraInfo):
        p = self.params
        boxes = [b for b in det.boxes if b.label == p.label and b.score >= p.min_score]
        if not boxes:
            return None
        box = max(boxes, key=lambda b: b.score)
        arr = depth_img.to_array()
        try:
            est = box_depth(arr, (box.x1, box.y1, box.x2, box.y2), p.depth)
        except DepthUnavailable as exc:
            self.reject(exc.reason, f"frame {det.frame_seq}: {exc}")
            return None
        try:
            m = ground_measurement(est.u_px, est.v_px, est.z_m, info, p.ground.radius_for(p.label), p.ground)
        except ValueError as exc:
            self.reject("no valid depth", f"frame {det.frame_seq}: {exc}")
            return None
        if not (math.isfinite(m.x_m) and math.isfinite(m.y_m) and np.all(np.isfinite(m.covariance))):
            self.reject("no valid depth", f"frame {det.frame_seq}: non-finite ground point")
            return None
        return m

    def _frame_ok(self, det: Detections, depth_img: Image | None, info: CameraInfo) -> bool:
        if depth_img is None:
            self.reject("no depth frame", f"frame {det.frame_seq} has no depth image (buffer holds {len(self.depth)})")
            return False
        h, w = depth_img.shape
        if (det.width, det.height) != (w, h):
            self.reject("size mismatch", f"frame {det.frame_seq}: RGB {det.width}x{det.height} vs depth {w}x{h}")
            return False
        if (info.width, info.height) != (w, h):
            self.reject("size mismatch",
                        f"frame {det.frame_seq}: camera info {info.width}x{info.height} vs depth {w}x{h}")
            return False
        return True

    def _observer_map_pose(self, ego: tuple[float, float, float]) -> tuple[float, float, float] | None:
        """The observer's map pose at odometry pose ``ego`` (None without odometry)."""
        if self.odom is None:
            return None
        ox, oy, oyaw = self.params.odom_to_map
        mx, my = robot_to_map(ego[0], ego[1], ox, oy, oyaw)
        return float(mx), float(my), float(oyaw + ego[2])

    def _process(self, det: Detections) -> FrameResult:
        result = FrameResult(det.frame_seq)
        self.last_seq = det.frame_seq if self.last_seq is None else max(self.last_seq, det.frame_seq)
        info = self.info
        if info is None:
            self.reject("no camera info", f"frame {det.frame_seq}: no camera/info received yet")
            return result
        stamp = det.frame_stamp
        if self.last_stamp is not None and stamp < self.last_stamp:
            self.reject("stale detections", f"frame {det.frame_seq} stamp {stamp} older than {self.last_stamp}")
            return result
        depth_img = self.depth.get(det.frame_seq)
        m = self._measure(det, depth_img, info) if self._frame_ok(det, depth_img, info) else None
        if (self.odom is not None) != self._filter_in_odom:
            # odometry appeared (or went): the filter's frame changes, start the track over
            self._filter_in_odom = self.odom is not None
            self.tracker.reset()
            self.segmenter.reset()
        # The filter and the segmenter work in the odom frame (world-fixed), so the observer's own
        # motion does not look like target motion; without odometry the odom frame is the observer's.
        ego = (0.0, 0.0, 0.0)
        if self.odom is not None:
            ego = self.odom_history.at(stamp) or (self.odom.x, self.odom.y, self.odom.yaw)
        z = r = None
        if m is not None:
            zx, zy, r = to_map(m.x_m, m.y_m, *ego, covariance=m.covariance)
            z = np.array([float(zx), float(zy)])
        state = self.tracker.step(stamp, z, r)
        if state is None:
            return result
        self.last_stamp = stamp
        result.measured = state.updated
        if state.gated:
            self.reject("gated measurement", f"frame {det.frame_seq}: measurement far from the prediction")
        x_obs, y_obs, v_obs, cov_obs = _into_observer(state, ego)
        pose = self._observer_map_pose(ego)
        map_x = map_y = math.nan
        if pose is not None:
            map_x, map_y = (float(v) for v in to_map(x_obs, y_obs, *pose))
        result.estimate = TrackEstimate(
            label=self.params.label, x=x_obs, y=y_obs, vx=float(v_obs[0]), vy=float(v_obs[1]),
            covariance=[float(v) for v in cov_obs.ravel()], map_x=map_x, map_y=map_y,
            range_m=0.0 if m is None else m.range_m, valid=state.valid, stamp=stamp)
        if not self.params.gestures:
            return result
        gesture = self.segmenter.feed(stamp, state.x, state.y, state.valid and state.updated,
                                      None if z is None else (float(z[0]), float(z[1])), r)
        if gesture is not None:
            # the trace goes out in the observer's frame at the gesture's end (it stands still while watching)
            gx, gy = map_to_robot(gesture.x, gesture.y, *ego)
            gesture = dataclasses.replace(gesture, x=np.asarray(gx), y=np.asarray(gy))
            ox, oy, oyaw = pose if pose is not None else (math.nan, math.nan, math.nan)
            result.gesture = gesture.to_message(ox, oy, oyaw)
        return result
