"""Detector backends behind one interface: ``detect(rgb) -> list[Box]``.

* :class:`BuiltinDetector` -- the small YOLO-style CNN shipped in
  ``services/detect/models/builtin.onnx`` (trained on simulator renders by
  ``waggle detector train``), run by onnxruntime.
* :class:`DarknetDetector` -- a user's YOLOv4 / YOLOv4-tiny ``.cfg`` +
  ``.weights`` (the paper's model family), run by OpenCV DNN.
* :class:`OnnxDetector` -- a YOLOv5 (``(1, N, 5+C)``) or YOLOv8
  (``(1, 4+C, N)``) model exported to ONNX, run by onnxruntime.

Every backend applies the same :class:`~services.detect.postprocess.PostParams`:
confidence threshold, per-class NMS and a class filter. Boxes come back in
the pixel coordinates of the image passed in.

A file that is not a loadable model raises :class:`ModelLoadError` (a
``ValueError``) at construction, never later; an unusable image raises
:class:`~services.detect.postprocess.InvalidImage` from :meth:`Detector.detect`.
Torch is never imported here.

Examples
--------
>>> det = BuiltinDetector()                                   # doctest: +SKIP
>>> boxes = det.detect(rgb)                                   # doctest: +SKIP
>>> [(b.label, round(b.score, 2)) for b in boxes]             # doctest: +SKIP
[('messenger', 0.97)]
"""

from __future__ import annotations

import ast
import os
from abc import ABC, abstractmethod
from pathlib import Path

import cv2
import numpy as np

from services.detect.postprocess import (
    PostParams,
    check_rgb,
    decode_yolo_rows,
    letterbox,
    select,
    to_nchw_float,
    xywh_to_xyxy,
    yolo_output_rows,
)
from shared.messages import Box

MODELS_DIR = Path(__file__).resolve().parent / "models"
BUILTIN_MODEL = MODELS_DIR / "builtin.onnx"
#: Classes of the builtin model (also stored in the ONNX metadata ``names``).
BUILTIN_CLASSES = ("messenger", "package_robot", "person")
BACKENDS = ("builtin", "darknet", "onnx")
#: Refuse absurd "model" files before handing them to a parser.
MAX_MODEL_BYTES = 2 * 1024**3


class ModelLoadError(ValueError):
    """A model file that is missing, unreadable or not a model of the expected kind."""


class Detector(ABC):
    """One object detector: an image in, boxes out."""

    names: list[str]
    params: PostParams

    @abstractmethod
    def detect(self, rgb: np.ndarray) -> list[Box]:
        """Detect objects in an (H, W, 3) uint8 RGB image.

        Returns boxes in the image's pixel coordinates, best first within
        each class, after threshold, class filter and NMS. Raises
        :class:`~services.detect.postprocess.InvalidImage` for an unusable image.
        """

    def describe(self) -> str:
        return f"{type(self).__name__}(classes={self.names})"


# --------------------------------------------------------------------------
# Class names
# --------------------------------------------------------------------------


def read_names_file(path: str | os.PathLike) -> list[str]:
    """Class names, one per line (Darknet ``.names``; blank lines and ``#`` comments skipped)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelLoadError(f"cannot read class names file {path}: {exc}") from exc
    names = [line.strip() for line in text.splitlines() if line.strip() and not line.strip().startswith("#")]
    if not names:
        raise ModelLoadError(f"class names file {path} is empty")
    return names


def parse_names_metadata(text: str) -> list[str] | None:
    """Class names from ONNX metadata: ``"{0: 'a', 1: 'b'}"`` (ultralytics), ``"['a', 'b']"`` or ``"a,b"``.

    >>> parse_names_metadata("{0: 'person', 1: 'bicycle'}")
    ['person', 'bicycle']
    >>> parse_names_metadata("messenger,package_robot")
    ['messenger', 'package_robot']
    """
    text = (text or "").strip()
    if not text:
        return None
    try:
        value = ast.literal_eval(text)
    except (ValueError, SyntaxError):
        value = [part.strip() for part in text.split(",") if part.strip()]
    if isinstance(value, dict):
        try:
            return [str(value[k]) for k in sorted(value, key=int)]
        except (TypeError, ValueError):
            return None
    if isinstance(value, (list, tuple)):
        return [str(v) for v in value]
    return None


def _check_file(path: str | os.PathLike, what: str) -> Path:
    p = Path(path)
    if not p.is_file():
        raise ModelLoadError(f"{what} {p} does not exist or is not a file")
    size = p.stat().st_size
    if size == 0:
        raise ModelLoadError(f"{what} {p} is empty")
    if size > MAX_MODEL_BYTES:
        raise ModelLoadError(f"{what} {p} is {size} bytes; too large to be a model")
    return p


# --------------------------------------------------------------------------
# ONNX (YOLOv5 / v8 layouts) and the builtin model
# --------------------------------------------------------------------------


class OnnxDetector(Detector):
    """A YOLOv5/v8-style ONNX model on onnxruntime.

    Parameters
    ----------
    path : the ``.onnx`` file.
    names : class names; default: the model's ``names`` metadata, else ``class0..``.
    params : threshold, NMS, class filter.
    layout : ``"v5"``, ``"v8"`` or ``"auto"`` (see :func:`~services.detect.postprocess.yolo_output_rows`).
    threads : onnxruntime intra-op threads (1 suits N worker processes on N cores).
    input_size : (width, height) [px] for models with dynamic input dims (default 640x640).

    The image is letterboxed (aspect kept, grey padding) to the model input,
    scaled to [0, 1], RGB, NCHW -- the YOLOv5/v8 export convention.
    """

    def __init__(self, path: str | os.PathLike, names: list[str] | None = None, params: PostParams | None = None,
                 layout: str = "auto", threads: int = 1, input_size: tuple[int, int] = (640, 640)) -> None:
        import onnxruntime as ort

        self.path = _check_file(path, "ONNX model")
        self.params = params or PostParams()
        if layout not in ("auto", "v5", "v8"):
            raise ValueError(f"layout must be auto, v5 or v8, not {layout!r}")
        self.layout = layout
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = max(1, int(threads))
        opts.inter_op_num_threads = 1
        opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        opts.log_severity_level = 3
        try:
            self.session = ort.InferenceSession(str(self.path), sess_options=opts, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own exception types for bad files
            raise ModelLoadError(f"{self.path} is not a loadable ONNX model: {str(exc).splitlines()[0][:200]}") from exc
        inputs = self.session.get_inputs()
        if len(inputs) != 1 or len(inputs[0].shape) != 4:
            raise ModelLoadError(f"{self.path}: expected one NCHW image input, got {[i.shape for i in inputs]}")
        self.input_name = inputs[0].name
        _, ch, h, w = inputs[0].shape
        if isinstance(ch, int) and ch != 3:
            raise ModelLoadError(f"{self.path}: model input has {ch} channels, expected 3")
        self.net_w = w if isinstance(w, int) and w > 0 else int(input_size[0])
        self.net_h = h if isinstance(h, int) and h > 0 else int(input_size[1])
        meta = self.session.get_modelmeta().custom_metadata_map or {}
        self.names = list(names) if names else (parse_names_metadata(meta.get("names", "")) or [])
        out_shape = self.session.get_outputs()[0].shape
        self._num_classes = len(self.names) if self.names else None
        if not self.names:
            self.names = [f"class{i}" for i in range(self._guess_classes(out_shape))]

    def _guess_classes(self, shape) -> int:
        """Class count from the output shape, by the same rule as ``yolo_output_rows`` (no names known)."""
        dims = [d for d in shape[1:] if isinstance(d, int)]
        if len(dims) != 2:
            return 0
        as_v5 = self.layout == "v5" or (self.layout == "auto" and dims[0] >= dims[1])
        return max(0, dims[1] - 5) if as_v5 else max(0, dims[0] - 4)

    def raw_output(self, rgb: np.ndarray) -> tuple[np.ndarray, object]:
        """Run the network; returns the first output tensor and the letterbox geometry."""
        rgb = check_rgb(rgb)
        img, geo = letterbox(rgb, self.net_w, self.net_h)
        out = self.session.run(None, {self.input_name: to_nchw_float(img)})[0]
        return out, geo

    def detect(self, rgb: np.ndarray) -> list[Box]:
        out, geo = self.raw_output(rgb)
        rows, has_obj = yolo_output_rows(out, self.layout, self._num_classes)
        boxes, scores, class_ids = decode_yolo_rows(rows, has_obj)
        return select(geo.to_source(boxes), scores, class_ids, self.names, self.params)


class BuiltinDetector(OnnxDetector):
    """The committed simulator-trained model (``models/builtin.onnx``, YOLOv5 layout)."""

    def __init__(self, path: str | os.PathLike | None = None, params: PostParams | None = None,
                 threads: int = 1, names: list[str] | None = None) -> None:
        super().__init__(path or BUILTIN_MODEL, names=names, params=params, layout="v5", threads=threads)


# --------------------------------------------------------------------------
# Darknet (YOLOv4 / YOLOv4-tiny) on OpenCV DNN
# --------------------------------------------------------------------------


def darknet_input_size(cfg_path: str | os.PathLike) -> tuple[int, int]:
    """(width, height) [px] from a Darknet cfg's ``[net]`` section."""
    width = height = None
    section = None
    try:
        text = Path(cfg_path).read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise ModelLoadError(f"cannot read Darknet cfg {cfg_path}: {exc}") from exc
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if line.startswith("["):
            if section == "net":
                break
            section = line.strip("[]").strip().lower()
        elif section == "net" and "=" in line:
            key, value = (part.strip() for part in line.split("=", 1))
            try:
                if key == "width":
                    width = int(value)
                elif key == "height":
                    height = int(value)
            except ValueError as exc:
                raise ModelLoadError(f"{cfg_path}: [net] {key}={value!r} is not an integer") from exc
    if section is None and width is None:
        raise ModelLoadError(f"{cfg_path}: no sections; not a Darknet cfg")
    if not width or not height or width < 1 or height < 1:
        raise ModelLoadError(f"{cfg_path}: no [net] section with width and height; not a Darknet cfg")
    return width, height


def darknet_classes(cfg_path: str | os.PathLike) -> int | None:
    """``classes=`` of the first ``[yolo]`` (or ``[region]``) section, if any."""
    try:
        text = Path(cfg_path).read_text(encoding="utf-8", errors="replace")
    except OSError:
        return None
    in_head = False
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if line.startswith("["):
            in_head = line.strip("[]").strip().lower() in ("yolo", "region")
        elif in_head and "=" in line:
            key, value = (part.strip() for part in line.split("=", 1))
            if key == "classes":
                try:
                    return int(value)
                except ValueError:
                    return None
    return None


def _cfg_sections(text: str) -> list[tuple[str, dict[str, str]]]:
    sections: list[tuple[str, dict[str, str]]] = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].split(";", 1)[0].strip()
        if not line:
            continue
        if line.startswith("[") and line.endswith("]"):
            sections.append((line[1:-1].strip().lower(), {}))
        elif "=" in line and sections:
            key, value = (part.strip() for part in line.split("=", 1))
            sections[-1][1][key] = value
    return sections


#: Darknet layers that pass their input's channel count through unchanged.
_SAME_CHANNELS = {"maxpool", "upsample", "yolo", "region", "dropout", "softmax", "shortcut", "sam",
                  "scale_channels", "local_avgpool", "avgpool", "gaussian_yolo", "cost"}


def darknet_weight_count(cfg_path: str | os.PathLike) -> int | None:
    """Number of float32 values a ``.weights`` file must hold for this cfg (None: a layer type we do not size).

    Convolutions store biases, then (with ``batch_normalize``) scales, rolling
    means and variances, then ``filters * channels / groups * size^2`` weights.
    """
    sections = _cfg_sections(Path(cfg_path).read_text(encoding="utf-8", errors="replace"))
    if not sections or sections[0][0] not in ("net", "network"):
        return None
    channels = int(sections[0][1].get("channels", 3))
    out_channels: list[int] = []
    total = 0
    try:
        for kind, opts in sections[1:]:
            if kind in ("convolutional", "conv"):
                filters, size = int(opts.get("filters", 1)), int(opts.get("size", 1))
                groups = int(opts.get("groups", 1))
                bn = int(opts.get("batch_normalize", 0))
                total += filters * (4 if bn else 1) + filters * (channels // groups) * size * size
                channels = filters
            elif kind == "route":
                layers = [int(v) for v in opts["layers"].split(",")]
                idx = [i if i >= 0 else len(out_channels) + i for i in layers]
                channels = sum(out_channels[i] for i in idx) // int(opts.get("groups", 1))
            elif kind == "reorg":
                channels *= int(opts.get("stride", 2)) ** 2
            elif kind not in _SAME_CHANNELS:
                return None
            out_channels.append(channels)
    except (KeyError, ValueError, IndexError, ZeroDivisionError):
        return None
    return total


def check_darknet_weights(cfg_path: Path, weights_path: Path) -> None:
    """Raise ModelLoadError when the weights file cannot belong to the cfg (bad header or too short).

    OpenCV itself reads a truncated file without complaint and runs with garbage.
    """
    data = weights_path.read_bytes()[:20]
    if len(data) < 16:
        raise ModelLoadError(f"{weights_path}: too short for a Darknet weights header")
    major, minor, _ = np.frombuffer(data[:12], np.int32)
    if not (0 <= major < 1000 and 0 <= minor < 1000):
        raise ModelLoadError(f"{weights_path}: not a Darknet weights file (header version {major}.{minor})")
    header = 20 if major * 10 + minor >= 2 else 16
    count = darknet_weight_count(cfg_path)
    if count is None:
        return
    size = weights_path.stat().st_size
    if size < header + 4 * count:
        raise ModelLoadError(f"{weights_path}: {size} bytes, but {cfg_path.name} needs {header + 4 * count} "
                             f"({count} weights); truncated or for another cfg")


class DarknetDetector(Detector):
    """A Darknet YOLOv4 / YOLOv4-tiny model (``.cfg`` + ``.weights``) on OpenCV DNN.

    The image is resized (not letterboxed: Darknet's default) to the cfg's
    ``[net]`` size; OpenCV's YOLO layers emit rows of ``cx, cy, w, h``
    (relative to the image), objectness and per-class scores that already
    include the objectness.
    """

    def __init__(self, cfg: str | os.PathLike, weights: str | os.PathLike | None = None,
                 names: list[str] | None = None, params: PostParams | None = None) -> None:
        self.cfg = _check_file(cfg, "Darknet cfg")
        self.weights = _check_file(weights or self.cfg.with_suffix(".weights"), "Darknet weights")
        self.params = params or PostParams()
        self.net_w, self.net_h = darknet_input_size(self.cfg)
        check_darknet_weights(self.cfg, self.weights)
        try:
            self.net = cv2.dnn.readNetFromDarknet(str(self.cfg), str(self.weights))
        except cv2.error as exc:
            raise ModelLoadError(f"{self.cfg} + {self.weights}: not a loadable Darknet model: "
                                 f"{str(exc).strip().splitlines()[-1][:200]}") from exc
        if self.net.empty():
            raise ModelLoadError(f"{self.cfg} + {self.weights}: OpenCV built an empty network")
        self.net.setPreferableBackend(cv2.dnn.DNN_BACKEND_OPENCV)
        self.net.setPreferableTarget(cv2.dnn.DNN_TARGET_CPU)
        self.out_names = list(self.net.getUnconnectedOutLayersNames())
        n_classes = darknet_classes(self.cfg)
        if names:
            self.names = list(names)
        else:
            self.names = [f"class{i}" for i in range(n_classes or 0)]
        # Run once now, so a cfg/weights mismatch fails at load, not on the first frame.
        try:
            self._forward(np.zeros((self.net_h, self.net_w, 3), np.uint8))
        except cv2.error as exc:
            raise ModelLoadError(f"{self.cfg}: network does not run: "
                                 f"{str(exc).strip().splitlines()[-1][:200]}") from exc

    def _forward(self, rgb: np.ndarray) -> list[np.ndarray]:
        blob = cv2.dnn.blobFromImage(rgb, 1.0 / 255.0, (self.net_w, self.net_h), swapRB=False, crop=False)
        self.net.setInput(blob)
        return [np.asarray(o) for o in self.net.forward(self.out_names)]

    def detect(self, rgb: np.ndarray) -> list[Box]:
        rgb = check_rgb(rgb)
        h, w = rgb.shape[:2]
        outs = [o.reshape(-1, o.shape[-1]) for o in self._forward(rgb) if o.size]
        if not outs:
            return []
        rows = np.concatenate(outs, axis=0)
        if rows.shape[1] < 6:
            return []
        cls = rows[:, 5:]
        class_ids = cls.argmax(axis=1)
        scores = cls[np.arange(rows.shape[0]), class_ids]
        boxes = xywh_to_xyxy(rows[:, :4] * np.array([w, h, w, h], dtype=np.float32))
        boxes[:, [0, 2]] = boxes[:, [0, 2]].clip(0, w)
        boxes[:, [1, 3]] = boxes[:, [1, 3]].clip(0, h)
        return select(boxes, scores, class_ids, self.names, self.params)


# --------------------------------------------------------------------------
# Factory
# --------------------------------------------------------------------------


def make_detector(backend: str, model: str | None = None, weights: str | None = None, names_file: str | None = None,
                  params: PostParams | None = None, threads: int = 1, layout: str = "auto") -> Detector:
    """Build a backend by name; raises :class:`ModelLoadError` for unusable model files.

    ``model`` is the ``.onnx`` file (builtin: optional override) or the
    Darknet ``.cfg`` (with ``weights`` beside it, or given).
    """
    params = params or PostParams()
    names = read_names_file(names_file) if names_file else None
    if backend == "builtin":
        return BuiltinDetector(model, params=params, threads=threads, names=names)
    if backend == "onnx":
        if not model:
            raise ModelLoadError("backend onnx needs --model FILE.onnx")
        return OnnxDetector(model, names=names, params=params, layout=layout, threads=threads)
    if backend == "darknet":
        if not model:
            raise ModelLoadError("backend darknet needs --model FILE.cfg (and --weights FILE.weights)")
        return DarknetDetector(model, weights, names=names, params=params)
    raise ValueError(f"unknown backend {backend!r}; choose one of {BACKENDS}")
