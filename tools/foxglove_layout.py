"""Write Foxglove layouts for a ``waggle record`` file of each robot: ``docs/foxglove/<robot>.json``.

    python tools/foxglove_layout.py [--check]

The layouts are built with Foxglove's own SDK (``foxglove-sdk``'s ``foxglove.layouts``, in the dev extra), so
their format is Foxglove's, not a guess at it. The topic names come from the mapping the recorder uses
(:func:`shared.ros.mapping.to_ros`): a renamed topic changes the layout with it. Each layout has the robot's
camera with the detector's boxes drawn on it, a top view in the map frame (both robots' frames, the
localisation's map -> odom, the scan, the gesture trace, the decoded goal and the tracked robot) and the
robot's state as it changed. In Foxglove: open the .mcap file, then Layouts -> Import from file.
``--check`` exits 1 when the committed files differ from what this script writes (the tests run it).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
OUT = REPO / "docs" / "foxglove"
ROBOTS = {"package": "plan/state", "messenger": "dance/progress"}  # each robot's state worth watching


def topics(robot: str) -> dict[str, str]:
    """The recorder's ROS topic names for what the layout shows."""
    import numpy as np

    from shared import keys
    from shared.messages import Detections, Image, LaserScan
    from shared.ros.mapping import to_ros

    image = to_ros(keys.rgb(robot), Image.from_array(np.zeros((2, 2, 3), np.uint8), "rgb8"), "jpeg")[0].topic
    boxes = [m.topic for m in to_ros(keys.detections(robot), Detections()) if m.msgtype.startswith("foxglove")][0]
    scan = to_ros(keys.scan(robot), LaserScan())[0].topic
    return {"image": image, "annotations": boxes, "scan": scan, "viz": f"/{robot}/viz",
            "state": f"/{robot}/{ROBOTS[robot]}"}


def layout(robot: str) -> str:
    """The layout of one robot's recording, as Foxglove's JSON."""
    import foxglove.layouts as fl

    t = topics(robot)
    camera = fl.ImagePanel(title=f"{robot}: camera and detections", config=fl.ImageConfig(
        image_mode=fl.ImageModeConfig(image_topic=t["image"],
                                      annotations={t["annotations"]: fl.ImageAnnotationSettings(visible=True)})))
    markers = {f"{t['viz']}/{name}": fl.BaseRendererRosMarkerTopicSettings(visible=True)
               for name in ("gesture", "goal", "track")}
    top = fl.ThreeDeePanel(title=f"{robot}: top view (map frame)", config=fl.ThreeDeeConfig(
        fixed_frame="map", follow_tf=f"{robot}/base_link",
        topics={**markers, t["scan"]: fl.BaseRendererLaserScanTopicSettings(visible=True)}))
    state = fl.RawMessagesPanel(title=f"{robot}: state", config=fl.RawMessagesConfig(topic_path=f"{t['state']}.data"))
    right = fl.SplitContainer(direction="column", items=[fl.SplitItem(proportion=2, content=top),
                                                         fl.SplitItem(proportion=1, content=state)])
    content = fl.SplitContainer(direction="row", items=[fl.SplitItem(proportion=1, content=camera),
                                                        fl.SplitItem(proportion=1, content=right)])
    return fl.Layout(content=content).to_json() + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if the committed layouts are stale")
    args = parser.parse_args(argv)
    stale = []
    for robot in ROBOTS:
        path, text = OUT / f"{robot}.json", layout(robot)
        if args.check:
            if not path.is_file() or path.read_text() != text:
                stale.append(str(path.relative_to(REPO)))
        else:
            OUT.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
            print(f"wrote {path.relative_to(REPO)}")
    if stale:
        print(f"stale: {', '.join(stale)} (run python tools/foxglove_layout.py)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
