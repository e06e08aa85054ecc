"""The single ``waggle`` command.

``waggle <command> [args...]`` dispatches to the module that owns the
command. Modules are imported lazily, so ``waggle --help`` and light
commands never pay for heavy imports (onnxruntime, pymunk, mediapipe).
Every command module exposes ``main(argv: list[str]) -> int``.
"""

from __future__ import annotations

import importlib
import sys

#: command -> (module, one-line help). The module must define main(argv) -> int.
COMMANDS: dict[str, tuple[str, str]] = {
    # services: `waggle <service> --robot ID`
    "pose": ("services.pose.service", "service: human body pose -> debounced commands (mediapipe or sim landmarks)"),
    "detect": ("services.detect.service",
               "service: detect robots and people in RGB frames (builtin ONNX, darknet, onnx)"),
    "track": ("services.track.service", "service: depth + Kalman tracking on the ground plane, gesture segmentation"),
    "classify": ("services.classify.service",
                 "service: classify gesture traces; also `classify FILE` and `classify calibrate`"),
    "decode": ("services.decode.service", "service: decode triangle gestures into map goals"),
    "plan": ("services.plan.service",
             "service: behaviour state machine, A* + DWA; also `plan --map FILE --from X,Y --to X,Y`"),
    "dance": ("services.dance.service", "service (messenger): approach the package robot and draw gesture shapes"),
    "localize": ("services.localize.service", "service: the robot's odometry frame on the map, from its scans"),
    "camera": ("services.camera.service", "driver: an Intel RealSense as the robot's camera (`camera realsense`)"),
    "ros2": ("services.ros2.service", "bridge: a ROS 2 robot over rmw_zenoh as this robot's camera, odometry, base"),
    "record": ("services.record.service", "record a robot's domain into a rosbag2 MCAP file (Foxglove, rosbags)"),
    "replay": ("services.replay.service", "publish a recording back onto zenoh (debug a field run offline)"),
    # tools
    "status": ("shared.status", "list live services of each robot with their reject counters"),
    "sim": ("sim_bridge.cli", "run the pymunk simulator bridge for a scenario"),
    "up": ("shared.supervisor.cli", "run a robot's services as supervised local processes"),
    "demo": ("sim_bridge.demo", "run the whole simulated mission end to end (the main job)"),
    "trials": ("sim_bridge.trials.cli", "random missions on any map, judged as the demo is"),
    "eval": ("sim_bridge.evaluation.cli", "reproduce and beat the paper's experiment (Table 2)"),
    "detector": ("sim_bridge.detector", "train / evaluate / export the builtin detector"),
    "bench": ("shared.bench", "run the speed benchmarks and print their figures"),
}


def _usage() -> str:
    width = max(len(name) for name in COMMANDS)
    lines = [
        "usage: waggle <command> [args...]",
        "",
        "waggle: robots that talk by drawing shapes, over Eclipse Zenoh, without a network.",
        "",
        "commands:",
    ]
    lines += [f"  {name.ljust(width)}  {text}" for name, (_, text) in COMMANDS.items()]
    lines += ["", "Run `waggle <command> --help` for a command's options."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(_usage())
        return 0 if argv else 2
    if argv[0] == "--version":
        from importlib.metadata import version

        print(f"waggle {version('waggle')}")
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"waggle: unknown command {name!r}; run `waggle --help` for the list", file=sys.stderr)
        return 2
    module_name, _ = COMMANDS[name]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        print(f"waggle {name}: cannot load ({exc}); is an optional extra missing?", file=sys.stderr)
        return 2
    try:
        return int(module.main(rest) or 0)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
