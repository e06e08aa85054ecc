"""Draw the pose vocabulary as stick figures: ``python -m services.pose.draw_vocabulary [--out docs/poses]``.

Each pose of :data:`services.pose.vocabulary.POSES` (and its variants) is
built with the body model of :mod:`services.pose.skeleton`, seen by a
simulated camera 3 m in front of the person, turned into MediaPipe-format
landmarks and drawn from those landmarks (so the pictures show exactly what
the classifier reads). One PNG per pose, plus ``vocabulary.png`` with all of
them; each figure is titled with the command that the classifier returns for
it, and the script fails (exit 1) if that is not the pose's own command.
The person faces the camera: their left side (L, orange) is on the image's right.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import cv2
import numpy as np

from services.pose.skeleton import human_landmarks
from services.pose.vocabulary import (
    BONES,
    POSE_VARIANTS,
    POSES,
    UPPER_BODY,
    ClassifierParams,
    classify_frame,
    pose_label,
)
from shared.args import ArgumentParser
from shared.camera import intrinsics_from_fov
from shared.messages import PoseLandmarks

#: The camera used for the pictures: 640x480, 69 deg wide, 1.0 m high, level.
PICTURE_CAMERA = intrinsics_from_fov(640, 480, hfov_deg=69.0, mount_height_m=1.0, tilt_down_rad=0.0)
PERSON_DISTANCE_M = 3.0  # [m] camera to person

LEFT_COLOUR = (40, 110, 230)  # BGR orange-ish: the person's left side
RIGHT_COLOUR = (200, 120, 20)  # BGR blue-ish: the person's right side
MID_COLOUR = (60, 60, 60)


def draw_landmarks(lm: PoseLandmarks, title: str, size: tuple[int, int] = (320, 420),
                   scale: float = 1.05) -> np.ndarray:
    """Draw one landmark set as a stick figure; returns a BGR image.

    Every picture uses the same ``scale`` (output pixels per camera pixel),
    with the ankles' mid-point at the bottom centre, so poses compare at a glance.
    """
    pts = np.array(lm.points, dtype=float)
    px = pts[:, :2] * (lm.width, lm.height)
    out_w, out_h = size
    anchor = 0.5 * (px[27] + px[28])
    img = np.full((out_h, out_w, 3), 255, np.uint8)

    def to_img(i: int) -> tuple[int, int]:
        x, y = (px[i] - anchor) * scale + (out_w / 2, out_h - 28)
        return int(round(x)), int(round(y))

    cv2.line(img, (10, out_h - 16), (out_w - 10, out_h - 16), (200, 200, 200), 1, cv2.LINE_AA)
    for a, b in BONES:
        left = a % 2 == 1 and b % 2 == 1 and a > 10
        right = a % 2 == 0 and b % 2 == 0 and a > 10
        colour = LEFT_COLOUR if left else RIGHT_COLOUR if right else MID_COLOUR
        cv2.line(img, to_img(a), to_img(b), colour, 4 if a in UPPER_BODY and b in UPPER_BODY else 2, cv2.LINE_AA)
    px_per_m = np.linalg.norm(px[11] - px[12]) / 0.38 * scale
    ears = 0.5 * (px[7] + px[8])
    head = tuple(int(round(v)) for v in (ears - anchor) * scale + (out_w / 2, out_h - 28))
    cv2.circle(img, head, max(int(0.11 * px_per_m), 6), MID_COLOUR, 2, cv2.LINE_AA)
    for i in range(len(px)):
        if i > 10 or i == 0:
            cv2.circle(img, to_img(i), 3, (0, 0, 0), -1, cv2.LINE_AA)
    for k, line in enumerate(title.split("\n")):
        cv2.putText(img, line, (8, 22 + 20 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.55,
                    (0, 0, 0) if k == 0 else (90, 90, 90), 1, cv2.LINE_AA)
    lx, ly = to_img(11)
    rx, ry = to_img(12)
    cv2.putText(img, "L", (lx + 6, ly + 22), cv2.FONT_HERSHEY_SIMPLEX, 0.5, LEFT_COLOUR, 1, cv2.LINE_AA)
    cv2.putText(img, "R", (rx - 16, ry + 22), cv2.FONT_HERSHEY_SIMPLEX, 0.5, RIGHT_COLOUR, 1, cv2.LINE_AA)
    return img


def render_pose(name: str, heading_offset_rad: float = 0.0) -> tuple[PoseLandmarks, str]:
    """Landmarks of the named pose seen from the front, and the label the classifier gives them."""
    pose = {**POSES, **POSE_VARIANTS}[name]
    lm = human_landmarks(pose, PERSON_DISTANCE_M, 0.0, math.pi + heading_offset_rad, (0.0, 0.0, 0.0), PICTURE_CAMERA)
    return lm, classify_frame(np.array(lm.points), ClassifierParams()).label


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m services.pose.draw_vocabulary",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/poses", help="output folder (default docs/poses)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    tiles = []
    for name in list(POSES) + list(POSE_VARIANTS):
        lm, label = render_pose(name)
        expected = {**POSES, **POSE_VARIANTS}[name]
        want = "neutral" if expected.command == "none" else pose_label(expected.command, expected.package)
        if label != want:
            print(f"draw_vocabulary: {name} is classified as {label}, expected {want}", file=sys.stderr)
            return 1
        img = draw_landmarks(lm, f"{name}\n-> {'no command' if want == 'neutral' else want}")
        cv2.imwrite(str(out / f"{name}.png"), img)
        tiles.append(img)
        print(f"{out / (name + '.png')}: classified as {label}")
    cols = 4
    while len(tiles) % cols:
        tiles.append(np.full_like(tiles[0], 255))
    rows = [np.hstack(tiles[i:i + cols]) for i in range(0, len(tiles), cols)]
    sheet = np.vstack(rows)
    cv2.imwrite(str(out / "vocabulary.png"), sheet)
    print(f"{out / 'vocabulary.png'}: {len(POSES) + len(POSE_VARIANTS)} poses (camera view, person facing the camera)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
