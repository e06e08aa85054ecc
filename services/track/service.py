"""``waggle track --robot ID``: depth + Kalman tracking of the watched robot, and gesture segmentation.

Subscribes (all under ``waggle/<robot>/``):

* ``detect/detections`` -- a bounded queue: results of one or several detect
  workers, possibly out of order (the pipeline reorders them);
* ``camera/depth`` -- a bounded queue (``depth_buffer`` frames, so a
  starved step loses none that queued detections need) drained every step
  into a buffer of the last ``depth_buffer`` frames, so detections can be
  paired with the depth frame of the same ``frame_seq``;
* ``camera/info`` -- latest value only; ``base/odom`` -- a bounded queue, every
  message kept in a short pose history, so that each frame is placed at the
  odometry pose of its own stamp.

Publishes ``track/estimate`` (:class:`~shared.messages.TrackEstimate`, one
per handled frame while a track exists) and ``track/gesture``
(:class:`~shared.messages.GestureTrace`, when a gesture ends).

It also tracks, from the same frames, the classes it is told to follow
(``--follow``, default ``person``): their estimates go out on the same key
with their own label, and they are never cut into gestures. The package robot
follows a person on that depth track. Its camera cuts off her head at every
following distance, and box-size ranging alone read her with 0.45 m RMSE at
1.8-4 m, the depth reading with 0.03 m (``python -m
sim_bridge.checks.person_ranging``, docs/perception/person_ranging.json).

All the work is in :class:`services.track.pipeline.TrackPipeline`; this is
the thin wrapper. Bad input (undecodable messages, empty or out-of-image
boxes, all-zero or NaN depth, RGB/depth/camera-info size mismatch, missing
camera info or depth frame, stale results) is counted in the service's
rejects, logged rate-limited, and yields no measurement.
"""

from __future__ import annotations

import argparse
import dataclasses

from services.track.depth import METHODS, DepthParams
from services.track.pipeline import TrackParams, TrackPipeline
from shared import keys
from shared.localization import OdomOnMap
from shared.messages import CameraInfo, Detections, Image, Odometry, Pose2D
from shared.service import Service, Transport, pose_arg, run_service, service_parser, unit_interval_arg

#: Why the segmenter set aside a run of motion it had taken up: each is logged once, so a shape the robot saw
#: drawn but never read says why in the log. (It also counts motion without a still lead-in, which is every
#: start while the messenger drives; that one is only counted.)
LOGGED_DROPS = ("target lost", "too long", "too few points", "path too short", "too little motion",
                "not a closed shape")


class TrackService(Service):
    """The track service for one robot's camera."""

    def __init__(self, transport: Transport, robot: str, params: TrackParams | None = None,
                 worker: str | None = None, status_period_s: float = 1.0, follow: tuple[str, ...] = ()) -> None:
        super().__init__(transport, robot=robot, name="track", worker=worker, status_period_s=status_period_s)
        self.params = params = params if params is not None else TrackParams()
        self.pipeline = TrackPipeline(params, reject=self.reject)
        # one more pipeline per followed class: the same frames, its own filter, no gestures
        self.followed = [TrackPipeline(dataclasses.replace(params, label=label, gestures=False),
                                       reject=self._reject_for(label))
                         for label in follow if label != params.label]
        self.detections = self.queue(keys.detections(self.robot), Detections, maxlen=64)
        # as deep as the pairing buffer: a step loop starved for a moment (a loaded CPU) must not lose the depth
        # frames that the detections still queued for it belong to
        self.depth_in = self.queue(keys.depth(self.robot), Image, maxlen=params.depth_buffer, drives_clock=True)
        self.info_in = self.latest(keys.camera_info(self.robot), CameraInfo)
        # every odometry message, not the latest: frames are placed at the pose of their own stamp
        self.odom_in = self.queue(keys.odom(self.robot), Odometry, maxlen=256)
        # the odometry frame on the map: the start pose until the robot's localize service corrects it
        self.frame = OdomOnMap(params.odom_to_map, self.latest(keys.map_to_odom(self.robot), Pose2D))
        self.estimate_key = keys.track_estimate(self.robot)
        self.gesture_key = keys.gesture_trace(self.robot)
        self.gestures = 0
        self._drops_logged = {why: 0 for why in LOGGED_DROPS}

    def _reject_for(self, label: str):
        """The reject counter of a followed class's pipeline: its reasons carry the label."""
        return lambda reason, detail: self.reject(f"{label}: {reason}", detail)

    def step(self) -> None:
        pipelines = [self.pipeline, *self.followed]
        if self.frame.poll():
            for pl in pipelines:
                pl.params = dataclasses.replace(pl.params, odom_to_map=self.frame.origin)
        info, odoms = self.info_in.take(), self.odom_in.drain()
        images = self.depth_in.drain()
        # The reorder wait (a detection waiting for its depth frame) runs on sim time, as in waggle eval, so that
        # a run in lock-step with the simulator is deterministic and the wait means the same at any sim rate.
        now = self.now()
        detections = self.detections.drain()
        for pl in pipelines:
            if info is not None:
                pl.on_camera_info(info)
            for odom in odoms:
                pl.on_odom(odom)
            for image in images:
                pl.on_depth(image)
        for pl in self.followed:  # estimates only: what it follows is never cut into gestures
            followed = [res for det in detections for res in pl.on_detections(det, now)] + pl.poll(now)
            for res in followed:
                if res.estimate is not None:
                    self.publish(self.estimate_key, res.estimate)
        results = []
        for det in detections:
            results += self.pipeline.on_detections(det, now)
        results += self.pipeline.poll(now)
        for res in results:
            self.processed += 1
            if res.estimate is not None:
                self.publish(self.estimate_key, res.estimate)
            if res.gesture is not None:
                self.gestures += 1
                self.log.info("gesture %d: T = %.2f s, %d points", self.gestures, res.gesture.duration_s,
                              len(res.gesture.t))
                self.publish(self.gesture_key, res.gesture)
        dropped = self.pipeline.segmenter.dropped
        for why, logged in self._drops_logged.items():
            if dropped[why] > logged:
                self._drops_logged[why] = dropped[why]
                self.log.info("a run of motion was not a gesture: %s (%d so far)", why, dropped[why])


def build_parser() -> argparse.ArgumentParser:
    parser = service_parser("track", "Track the watched robot on the ground plane and cut its motion into gestures.")
    parser.add_argument("--label", default="messenger", help="detection class to track (default messenger)")
    parser.add_argument("--depth-method", choices=METHODS, default="robust",
                        help="box depth estimator: robust (default) or the paper's mean")
    parser.add_argument("--min-score", type=unit_interval_arg, default=0.3,
                        help="ignore boxes below this score (default 0.3)")
    parser.add_argument("--pose", type=pose_arg, default=(0.0, 0.0, 0.0), metavar="X,Y,YAW",
                        help="map pose of the odometry origin (the robot's start pose) [m, m, rad] (default 0,0,0); "
                             "gesture traces carry the observer's map pose from it, so decoded goals are map goals")
    parser.add_argument("--follow", type=_labels_arg, default=("person",), metavar="LABEL[,LABEL]",
                        help="detection classes also tracked, never read as gestures: what the robot follows "
                             "(default person; '' for none)")
    return parser


def _labels_arg(text: str) -> tuple[str, ...]:
    """``person,cart`` -> ('person', 'cart'); '' -> ()."""
    labels = tuple(part.strip() for part in text.split(",") if part.strip())
    if any(not label.replace("_", "").isalnum() for label in labels):
        raise argparse.ArgumentTypeError(f"{text!r}: labels are comma-separated detector class names")
    return labels


def params_from_args(args: argparse.Namespace) -> TrackParams:
    return TrackParams(label=args.label, min_score=args.min_score, depth=DepthParams(method=args.depth_method),
                       odom_to_map=args.pose)


def build(transport: Transport, args: argparse.Namespace) -> TrackService:
    """The service for parsed flags (``waggle track`` runs it over zenoh, ``waggle trials`` in-process)."""
    return TrackService(transport, args.robot, params_from_args(args), worker=args.worker, follow=args.follow)


def main(argv: list[str] | None = None) -> int:
    return run_service(argv, build_parser(), build)
