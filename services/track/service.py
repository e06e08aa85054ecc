"""``waggle track --robot ID``: depth + Kalman tracking of the watched robot, and gesture segmentation.

Subscribes (all under ``waggle/<robot>/``):

* ``detect/detections`` -- a bounded queue: results of one or several detect
  workers, possibly out of order (the pipeline reorders them);
* ``camera/depth`` -- a small bounded queue drained every step into a buffer
  of the last ``depth_buffer`` frames, so detections can be paired with the
  depth frame of the same ``frame_seq``;
* ``camera/info`` and ``base/odom`` -- latest value only.

Publishes ``track/estimate`` (:class:`~shared.messages.TrackEstimate`, one
per handled frame while a track exists) and ``track/gesture``
(:class:`~shared.messages.GestureTrace`, when a gesture ends).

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


class TrackService(Service):
    """The track service for one robot's camera."""

    def __init__(self, transport: Transport, robot: str, params: TrackParams | None = None,
                 worker: str | None = None, status_period_s: float = 1.0) -> None:
        super().__init__(transport, robot=robot, name="track", worker=worker, status_period_s=status_period_s)
        self.params = params = params if params is not None else TrackParams()
        self.pipeline = TrackPipeline(params, reject=self.reject)
        self.detections = self.queue(keys.detections(self.robot), Detections, maxlen=64)
        self.depth_in = self.queue(keys.depth(self.robot), Image, maxlen=8, drives_clock=True)
        self.info_in = self.latest(keys.camera_info(self.robot), CameraInfo)
        self.odom_in = self.latest(keys.odom(self.robot), Odometry)
        # the odometry frame on the map: the start pose until the robot's localize service corrects it
        self.frame = OdomOnMap(params.odom_to_map, self.latest(keys.map_to_odom(self.robot), Pose2D))
        self.estimate_key = keys.track_estimate(self.robot)
        self.gesture_key = keys.gesture_trace(self.robot)
        self.gestures = 0

    def step(self) -> None:
        if self.frame.poll():
            self.pipeline.params = dataclasses.replace(self.pipeline.params, odom_to_map=self.frame.origin)
        if (info := self.info_in.take()) is not None:
            self.pipeline.on_camera_info(info)
        if (odom := self.odom_in.take()) is not None:
            self.pipeline.on_odom(odom)
        for image in self.depth_in.drain():
            self.pipeline.on_depth(image)
        results = []
        # The reorder wait (a detection waiting for its depth frame) runs on sim time, as in waggle eval, so that
        # a run in lock-step with the simulator is deterministic and the wait means the same at any sim rate.
        now = self.now()
        for det in self.detections.drain():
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
    return parser


def params_from_args(args: argparse.Namespace) -> TrackParams:
    return TrackParams(label=args.label, min_score=args.min_score, depth=DepthParams(method=args.depth_method),
                       odom_to_map=args.pose)


def build(transport: Transport, args: argparse.Namespace) -> TrackService:
    """The service for parsed flags (``waggle track`` runs it over zenoh, ``waggle trials`` in-process)."""
    return TrackService(transport, args.robot, params_from_args(args), worker=args.worker)


def main(argv: list[str] | None = None) -> int:
    return run_service(argv, build_parser(), build)
