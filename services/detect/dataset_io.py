"""The YOLO / Darknet text-label dataset format (read and write; no torch).

Layout written by :class:`DatasetWriter` (and read by :func:`read_dataset`)::

    DIR/
      images/000000.jpg ...        # RGB photos or renders, any size
      labels/000000.txt ...        # one line per object: "class cx cy w h"
      classes.names                # class names, one per line (line k = class k)
      train.txt, valid.txt         # image paths (relative to DIR), one per line
      obj.data                     # Darknet's index: classes=, train=, valid=, names=

Coordinates in a label line are the box centre and size divided by the
image width/height (all in [0, 1]), exactly what Darknet, YOLOv5 and YOLOv8
expect. To train on your own photos, put them in ``images/``, label them in
any YOLO labelling tool, list them in ``train.txt`` and run
``waggle detector train --data DIR``.

Examples
--------
>>> line = label_line(1, (100.0, 50.0, 300.0, 250.0), 640, 480)
>>> line
'1 0.312500 0.312500 0.312500 0.416667'
>>> parse_label_lines([line], "x.txt").round(6).tolist()
[[1.0, 0.3125, 0.3125, 0.3125, 0.416667]]
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp")


class DatasetError(ValueError):
    """A dataset folder or label file that does not follow the format."""


def label_line(class_id: int, box_xyxy: tuple[float, float, float, float], width: int, height: int) -> str:
    """One YOLO label line for a pixel box in an image of ``width x height`` [px]."""
    x1, y1, x2, y2 = (float(v) for v in box_xyxy)
    x1, x2 = np.clip([x1, x2], 0, width)
    y1, y2 = np.clip([y1, y2], 0, height)
    cx, cy = (x1 + x2) / 2 / width, (y1 + y2) / 2 / height
    bw, bh = (x2 - x1) / width, (y2 - y1) / height
    return f"{int(class_id)} {cx:.6f} {cy:.6f} {bw:.6f} {bh:.6f}"


def parse_label_lines(lines: Iterable[str], where: str) -> np.ndarray:
    """YOLO label lines -> (M, 5) float array ``class, cx, cy, w, h`` (normalised)."""
    rows = []
    for n, raw in enumerate(lines, 1):
        line = raw.strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) != 5:
            raise DatasetError(f"{where}:{n}: expected 'class cx cy w h', got {line!r}")
        try:
            cls = int(parts[0])
            vals = [float(p) for p in parts[1:]]
        except ValueError:
            raise DatasetError(f"{where}:{n}: not numbers: {line!r}") from None
        if cls < 0 or not all(np.isfinite(vals)) or not all(-1e-6 <= v <= 1 + 1e-6 for v in vals):
            raise DatasetError(f"{where}:{n}: class must be >= 0 and coordinates in [0, 1]: {line!r}")
        rows.append([cls, *vals])
    return np.asarray(rows, dtype=np.float64).reshape(-1, 5)


def label_path_for(image_path: Path) -> Path:
    """Darknet's rule: the label file is the image path with ``images`` -> ``labels`` and a ``.txt`` suffix."""
    parts = list(image_path.parts)
    for i in range(len(parts) - 1, -1, -1):
        if parts[i] == "images":
            parts[i] = "labels"
            break
    return Path(*parts).with_suffix(".txt")


@dataclass
class Sample:
    image_path: Path
    labels: np.ndarray  # (M, 5) class, cx, cy, w, h normalised


class DatasetWriter:
    """Writes a YOLO/Darknet dataset folder, sample by sample, then its index files."""

    def __init__(self, root: str | os.PathLike, names: Iterable[str], jpeg_quality: int = 95) -> None:
        self.root = Path(root)
        self.names = list(names)
        self.jpeg_quality = int(jpeg_quality)
        (self.root / "images").mkdir(parents=True, exist_ok=True)
        (self.root / "labels").mkdir(parents=True, exist_ok=True)
        self.stems: list[str] = []

    def add(self, rgb: np.ndarray, boxes: Iterable[tuple[str, float, float, float, float]],
            stem: str | None = None) -> Path:
        """Write one RGB image and its labels; ``boxes`` are ``(label, x1, y1, x2, y2)`` [px].

        Labels not in ``names`` are skipped.
        """
        stem = stem or f"{len(self.stems):06d}"
        h, w = rgb.shape[:2]
        image_path = self.root / "images" / f"{stem}.jpg"
        ok = cv2.imwrite(str(image_path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
                         [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
        if not ok:
            raise OSError(f"cannot write {image_path}")
        lines = [label_line(self.names.index(label), (x1, y1, x2, y2), w, h)
                 for label, x1, y1, x2, y2 in boxes if label in self.names and x2 > x1 and y2 > y1]
        (self.root / "labels" / f"{stem}.txt").write_text("".join(line + "\n" for line in lines), encoding="utf-8")
        self.stems.append(stem)
        return image_path

    def finish(self, valid_fraction: float = 0.0) -> Path:
        """Write ``classes.names``, ``train.txt``, ``valid.txt`` and ``obj.data``; returns ``obj.data``."""
        (self.root / "classes.names").write_text("".join(n + "\n" for n in self.names), encoding="utf-8")
        n_valid = int(round(len(self.stems) * valid_fraction))
        paths = [f"images/{s}.jpg" for s in self.stems]
        train, valid = paths[n_valid:], paths[:n_valid]
        (self.root / "train.txt").write_text("".join(p + "\n" for p in train), encoding="utf-8")
        (self.root / "valid.txt").write_text("".join(p + "\n" for p in valid), encoding="utf-8")
        data = self.root / "obj.data"
        data.write_text(f"classes = {len(self.names)}\ntrain = train.txt\nvalid = valid.txt\n"
                        f"names = classes.names\nbackup = backup/\n", encoding="utf-8")
        return data


def read_names(root: Path) -> list[str]:
    for name in ("classes.names", "obj.names", "classes.txt"):
        path = root / name
        if path.is_file():
            names = [n.strip() for n in path.read_text(encoding="utf-8").splitlines() if n.strip()]
            if names:
                return names
    raise DatasetError(f"{root}: no classes.names (or obj.names / classes.txt) with class names")


def read_dataset(root: str | os.PathLike, split: str = "train") -> tuple[list[str], Iterator[Sample]]:
    """Class names and the samples of ``split`` (``train.txt`` / ``valid.txt``; all of ``images/`` if absent).

    An image without a label file is a negative (no objects), as in Darknet.
    """
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"dataset folder {root} does not exist")
    names = read_names(root)
    index = root / f"{split}.txt"
    if index.is_file():
        entries = [e.strip() for e in index.read_text(encoding="utf-8").splitlines() if e.strip()]
        images = [Path(e) if Path(e).is_absolute() else root / e for e in entries]
    else:
        images = sorted(p for p in (root / "images").glob("*") if p.suffix.lower() in IMAGE_SUFFIXES)
    if not images:
        raise DatasetError(f"{root}: no images for split {split!r}")

    def samples() -> Iterator[Sample]:
        for image_path in images:
            label_path = label_path_for(image_path)
            lines = label_path.read_text(encoding="utf-8").splitlines() if label_path.is_file() else []
            labels = parse_label_lines(lines, str(label_path))
            if labels.size and labels[:, 0].max() >= len(names):
                raise DatasetError(f"{label_path}: class {int(labels[:, 0].max())} but only {len(names)} names")
            yield Sample(image_path, labels)

    return names, samples()


def load_rgb(path: Path) -> np.ndarray:
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise DatasetError(f"cannot read image {path}")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
