"""MediaPipe's envelope: where BlazePose finds a person, and where it finds nobody.

``python -m services.pose.envelope [--json docs/pose/envelope.json]`` runs
MediaPipe 0.10.14 (``model_complexity=1``, still-image mode) on real photos
that ship inside installed wheels (nothing is downloaded), varied the way a
robot's camera varies them, and prints a table of found / not found with the
landmark error where found. The simulator's stand-in for MediaPipe
(:mod:`sim_bridge.landmark_envelope`) cites the summary figures this writes.

Photos
------
* ``astronaut``: scikit-image's ``data.astronaut()`` (Eileen Collins, NASA,
  public domain), head to waist, facing the camera;
* ``grace_hopper``: matplotlib's sample ``grace_hopper.jpg`` (US Navy, public
  domain), head and shoulders, facing the camera;
* ``cameraman``: scikit-image's ``data.camera()`` (grey), head to knees, his
  face half behind the camera he holds up. He is in the tables but not in the
  face-cut figure: his face is already hidden in the full photo.

Variants (what a robot's camera does to a person)
-------------------------------------------------
* ``top_cut``: the frame's top edge moves down through the face (a camera too
  low or too near): rows cut off the top in 4 px steps;
* ``small_frame``: the person shrunk into a 640x480 frame (far away, the whole
  frame given to MediaPipe), by shoulder width [px];
* ``small_crop``: the person shrunk to a shoulder width and scaled back up (far
  away, a person box cropped and enlarged before MediaPipe: the detail is lost,
  the size is not);
* ``face_covered``: a grey patch over the face (a face turned away or hidden);
* ``dim``: brightness times a factor (a dark aisle);
* ``washed_out``: blended with white (backlight, glare);
* ``occluded``: grey over the left half, the right half, or all below the
  shoulders (a shelf, a robot in front of her).

Seen from the side and from behind cannot be made from frontal photos; the
stand-in's turn rule is geometric and says so.

The landmark error is the median, over the upper-body landmarks MediaPipe saw
in the full photo (nose, shoulders, elbows, wrists, hips with visibility
>= 0.5) that are still in the variant's frame, of the distance to where it
found them in the full photo, in units of the full photo's shoulder width.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from shared.args import ArgumentParser
from shared.machine import machine_info

DEFAULT_JSON = Path("docs/pose/envelope.json")
UPPER_BODY = (0, 11, 12, 13, 14, 15, 16, 23, 24)  # nose, shoulders, elbows, wrists, hips
LEFT_EYE, RIGHT_EYE, NOSE = 2, 5, 0
LEFT_SHOULDER, RIGHT_SHOULDER = 11, 12
#: Photos whose face is unobstructed in the full photo: the face-cut figure is taken over these.
FACE_PHOTOS = ("astronaut", "grace_hopper")
FRAME = (480, 640)  # (rows, cols) of the robots' cameras
SHOULDER_SWEEP_PX = (200, 160, 120, 100, 80, 70, 60, 50, 40, 32, 26, 20, 16, 12, 10, 8)
TOP_CUT_STEP_PX = 4
GREY = 128


def photos() -> dict[str, np.ndarray]:
    """The real photos, (H, W, 3) uint8 RGB, from inside the scikit-image and matplotlib wheels."""
    import matplotlib.cbook  # noqa: PLC0415 - only the measurement needs them
    import skimage.data  # noqa: PLC0415
    from PIL import Image as PILImage  # noqa: PLC0415

    with matplotlib.cbook.get_sample_data("grace_hopper.jpg") as f:
        hopper = np.asarray(PILImage.open(f).convert("RGB"))
    return {"astronaut": skimage.data.astronaut(), "grace_hopper": hopper,
            "cameraman": np.repeat(skimage.data.camera()[:, :, None], 3, axis=2)}


@dataclass
class Row:
    """One variant of one photo."""

    photo: str
    variant: str
    value: float  # the variant's amount (px cut, shoulder px, factor, or 0)
    found: bool
    error: float | None  # [shoulder widths] median landmark error, None if not found or nothing to compare


def _pixels(points: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """(33, 4) normalised landmarks -> (33, 2) pixel coordinates of an image of ``shape``."""
    return points[:, :2] * np.array([shape[1], shape[0]], float)


class Measurement:
    """MediaPipe on one photo's variants, compared with its landmarks in the full photo."""

    def __init__(self, backend, name: str, image: np.ndarray) -> None:
        self.backend, self.name, self.image = backend, name, image
        ref = backend.process(image)
        if ref is None:
            raise RuntimeError(f"MediaPipe finds nobody in the full {name} photo: the envelope needs a reference")
        self.ref_points = np.asarray(ref.points, float)
        self.ref_px = _pixels(self.ref_points, image.shape)
        self.shoulder_px = float(np.linalg.norm(self.ref_px[LEFT_SHOULDER] - self.ref_px[RIGHT_SHOULDER]))
        self.eye_y = float(self.ref_px[[LEFT_EYE, RIGHT_EYE], 1].mean())
        self.nose_y = float(self.ref_px[NOSE, 1])

    def run(self, variant: str, value: float, image: np.ndarray, to_photo=None) -> Row:
        """MediaPipe on ``image``; ``to_photo`` maps its (N, 2) pixels back to the full photo's."""
        lm = self.backend.process(np.ascontiguousarray(image))
        if lm is None:
            return Row(self.name, variant, value, False, None)
        px = _pixels(np.asarray(lm.points, float), image.shape)
        px = to_photo(px) if to_photo is not None else px
        h, w = self.image.shape[:2]
        keep = [i for i in UPPER_BODY if self.ref_points[i, 3] >= 0.5]
        keep = [i for i in keep if to_photo is None or _inside(self.ref_px[i], image.shape, to_photo)]
        if not keep:
            return Row(self.name, variant, value, True, None)
        err = np.linalg.norm(px[keep] - self.ref_px[keep], axis=1)
        return Row(self.name, variant, value, True, round(float(np.median(err)) / self.shoulder_px, 3))

    def top_cut(self) -> list[Row]:
        rows = []
        stop = int(self.ref_px[[LEFT_SHOULDER, RIGHT_SHOULDER], 1].mean())
        for cut in range(0, max(stop, TOP_CUT_STEP_PX), TOP_CUT_STEP_PX):
            rows.append(self.run("top_cut", cut, self.image[cut:], lambda p, c=cut: p + [0.0, c]))
        return rows

    def small(self, crop: bool) -> list[Row]:
        import cv2  # noqa: PLC0415 - in the human extra with mediapipe

        rows = []
        h, w = self.image.shape[:2]
        for target in SHOULDER_SWEEP_PX:
            s = target / self.shoulder_px
            if s > 1.0:
                continue
            size = (max(1, round(w * s)), max(1, round(h * s)))
            small = cv2.resize(self.image, size, interpolation=cv2.INTER_AREA)
            if crop:  # the box enlarged again: MediaPipe sees the photo's size with the small photo's detail
                rows.append(self.run("small_crop", target, cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR)))
                continue
            small = small[:FRAME[0], :FRAME[1]]
            frame = np.full((*FRAME, 3), GREY, np.uint8)
            y0, x0 = (FRAME[0] - small.shape[0]) // 2, (FRAME[1] - small.shape[1]) // 2
            frame[y0:y0 + small.shape[0], x0:x0 + small.shape[1]] = small
            sx, sy = small.shape[1] / w, small.shape[0] / h
            rows.append(self.run("small_frame", target, frame, lambda p, a=(x0, y0, sx, sy):
                                 (p - [a[0], a[1]]) / [a[2], a[3]]))
        return rows

    def covered(self) -> list[Row]:
        h, w = self.image.shape[:2]
        face = self.ref_px[:11]  # nose, eyes, ears, mouth
        pad = 0.3 * float(np.ptp(face[:, 0]))
        rows = []
        masks = {
            "face_covered": (slice(max(0, int(face[:, 1].min() - 1.5 * pad)), int(face[:, 1].max() + pad)),
                             slice(max(0, int(face[:, 0].min() - pad)), int(face[:, 0].max() + pad))),
            "occluded_left_half": (slice(None), slice(0, w // 2)),
            "occluded_right_half": (slice(None), slice(w // 2, None)),
            "occluded_below_shoulders": (slice(int(self.ref_px[[LEFT_SHOULDER, RIGHT_SHOULDER], 1].mean()), None),
                                         slice(None)),
        }
        for variant, (rs, cs) in masks.items():
            img = self.image.copy()
            img[rs, cs] = GREY
            rows.append(self.run(variant, 0.0, img))
        for f in (0.5, 0.25, 0.12, 0.06, 0.03):
            rows.append(self.run("dim", f, (self.image * f).astype(np.uint8)))
        for a in (0.3, 0.5, 0.7, 0.85):
            rows.append(self.run("washed_out", a, (self.image * (1 - a) + 255 * a).astype(np.uint8)))
        return rows


def _inside(point: np.ndarray, shape, to_photo) -> bool:
    """Whether a full-photo pixel lies inside a variant frame of ``shape`` (mapped by ``to_photo``)."""
    corners = to_photo(np.array([[0.0, 0.0], [shape[1] - 1.0, shape[0] - 1.0]]))
    return bool(np.all(point >= corners[0]) and np.all(point <= corners[1]))


def first_lost(rows: list[Row], variant: str) -> Row | None:
    """The first row of ``variant`` (in sweep order) where nobody was found."""
    return next((r for r in rows if r.variant == variant and not r.found), None)


def summarise(measurements: list[Measurement], rows: list[Row]) -> dict:
    """The figures the stand-in cites (see the module docstring for what each variant is)."""
    per_photo = {}
    for m in measurements:
        mine = [r for r in rows if r.photo == m.name]
        cut = first_lost(mine, "top_cut")
        smallest = {}
        for variant in ("small_frame", "small_crop"):
            lost = first_lost(mine, variant)
            found = [r.value for r in mine
                     if r.variant == variant and r.found and (lost is None or r.value > lost.value)]
            smallest[variant] = min(found) if found else None
        per_photo[m.name] = {
            "shoulder_px": round(m.shoulder_px, 1), "eye_y_px": round(m.eye_y, 1), "nose_y_px": round(m.nose_y, 1),
            # where the frame's top edge lost her, in eye-to-nose heights below her eyes (0: at the eyes)
            "top_cut_lost_px": None if cut is None else cut.value,
            "top_cut_lost_below_eyes": None if cut is None else round((cut.value - m.eye_y) / (m.nose_y - m.eye_y), 2),
            "min_shoulder_px_frame": smallest["small_frame"], "min_shoulder_px_crop": smallest["small_crop"],
            "face_covered_found": next(r.found for r in mine if r.variant == "face_covered"),
        }
    face = [per_photo[n]["top_cut_lost_below_eyes"] for n in FACE_PHOTOS if n in per_photo]
    frame = [p["min_shoulder_px_frame"] for p in per_photo.values()]
    crop = [p["min_shoulder_px_crop"] for p in per_photo.values()]
    return {
        "per_photo": per_photo,
        # the strictest photo decides: the stand-in must fail wherever any of them failed
        "top_cut_lost_below_eyes_min": min((f for f in face if f is not None), default=None),
        "min_shoulder_px_frame": max((v for v in frame if v is not None), default=None),
        "min_shoulder_px_crop": max((v for v in crop if v is not None), default=None),
        "face_covered_found_any": any(p["face_covered_found"] for p in per_photo.values()),
    }


def measure(names: tuple[str, ...] | None = None, progress=print) -> dict:
    """Every variant of every photo (or of ``names``); the JSON document :func:`main` writes."""
    import mediapipe  # noqa: PLC0415

    from services.pose.backends import MediaPipeBackend  # noqa: PLC0415 - needs the human extra

    t0 = time.monotonic()
    all_photos = photos()
    chosen = names or tuple(all_photos)
    measurements, rows = [], []
    with MediaPipeBackend(static_image_mode=True) as backend:
        for name in chosen:
            m = Measurement(backend, name, all_photos[name])
            mine = m.top_cut() + m.small(crop=False) + m.small(crop=True) + m.covered()
            progress(f"envelope: {name}: {len(mine)} variants, found {sum(r.found for r in mine)}")
            measurements.append(m)
            rows.extend(mine)
    return {"mediapipe": mediapipe.__version__, "model_complexity": 1, "static_image_mode": True,
            "machine": machine_info(),
            "wall_s": round(time.monotonic() - t0, 1), "summary": summarise(measurements, rows),
            "rows": [asdict(r) for r in rows]}


def table(doc: dict) -> str:
    """The found / not found table, one line per photo and variant family."""
    lines = [f"MediaPipe {doc['mediapipe']} pose (complexity {doc['model_complexity']}): found (1) / nobody (0), "
             "median landmark error [shoulder widths] where found"]
    rows = doc["rows"]
    for photo in dict.fromkeys(r["photo"] for r in rows):
        for variant in dict.fromkeys(r["variant"] for r in rows if r["photo"] == photo):
            mine = [r for r in rows if r["photo"] == photo and r["variant"] == variant]
            cells = " ".join(f"{r['value']:g}:{int(r['found'])}" + (f"({r['error']:.2f})" if r["error"] is not None
                                                                      else "") for r in mine)
            lines.append(f"{photo:13s} {variant:25s} {cells}")
    s = doc["summary"]
    lines += ["", f"lost once the top edge is {s['top_cut_lost_below_eyes_min']} eye-to-nose heights below the eyes "
                  f"(strictest of {', '.join(FACE_PHOTOS)})",
              f"smallest shoulder width found, whole 640x480 frame: {s['min_shoulder_px_frame']} px; "
              f"person crop enlarged: {s['min_shoulder_px_crop']} px (strictest photo)",
              f"found with the face covered: {'yes, in some photo' if s['face_covered_found_any'] else 'never'}"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m services.pose.envelope", description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON, help=f"where to write (default {DEFAULT_JSON})")
    parser.add_argument("--photo", action="append", choices=("astronaut", "grace_hopper", "cameraman"),
                        help="only these photos (repeatable; default all)")
    args = parser.parse_args(argv)
    from services.pose.backends import HumanExtraMissing, mediapipe_available  # noqa: PLC0415

    if not mediapipe_available():
        print(f"envelope: needs the human extra: {HumanExtraMissing.__doc__}", file=sys.stderr)
        return 2
    doc = measure(tuple(args.photo) if args.photo else None, progress=lambda s: print(s, file=sys.stderr))
    print(table(doc))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {args.json}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
