"""detect backends: NMS, threshold, class filter, letterbox, darknet + onnx loading with tiny generated models,
bad input."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from services.detect.backends import (
    BUILTIN_MODEL,
    BuiltinDetector,
    DarknetDetector,
    ModelLoadError,
    OnnxDetector,
    make_detector,
    parse_names_metadata,
)
from services.detect.postprocess import (
    InvalidImage,
    PostParams,
    batched_nms,
    iou_matrix,
    letterbox,
    nms,
    select,
    yolo_output_rows,
)
from services.detect.tinymodels import write_tiny_darknet, write_tiny_onnx

needs_onnx = pytest.mark.skipif(importlib.util.find_spec("onnx") is None,
                                reason="the onnx package (dev/train extra) builds the tiny test models")
FRAME = np.full((480, 640, 3), 90, np.uint8)


def sigmoid(x: float) -> float:
    return 1.0 / (1.0 + math.exp(-x))


# ---------------------------------------------------------------- NMS and selection


def test_iou_matrix_known_values():
    a = np.array([[0, 0, 10, 10]], float)
    b = np.array([[0, 0, 10, 10], [5, 0, 15, 10], [20, 20, 30, 30], [0, 0, 0, 0]], float)
    assert iou_matrix(a, b).round(4).tolist() == [[1.0, round(50 / 150, 4), 0.0, 0.0]]


def test_nms_keeps_best_of_overlapping_and_all_separate():
    rng = np.random.default_rng(1)
    centres = np.array([[50, 50], [200, 80], [400, 300]], float)
    boxes, scores, truth = [], [], []
    for k, (cx, cy) in enumerate(centres):
        for j in range(6):  # a cluster of jittered copies per object
            d = rng.normal(0, 2, 2)
            boxes.append([cx - 20 + d[0], cy - 20 + d[1], cx + 20 + d[0], cy + 20 + d[1]])
            scores.append(0.5 + 0.05 * j + 0.001 * k)
        truth.append(len(boxes) - 1)  # the highest score of each cluster is its last
    keep = nms(np.array(boxes), np.array(scores), 0.5)
    assert sorted(keep.tolist()) == sorted(truth)
    # order is best first
    assert np.all(np.diff(np.array(scores)[keep]) <= 0)


def test_nms_threshold_edge():
    boxes = np.array([[0, 0, 10, 10], [5, 0, 15, 10]], float)  # IoU 1/3
    assert nms(boxes, np.array([0.9, 0.8]), 0.3).tolist() == [0]
    assert nms(boxes, np.array([0.9, 0.8]), 0.34).tolist() == [0, 1]


def test_batched_nms_never_suppresses_across_classes():
    boxes = np.array([[0, 0, 10, 10], [0, 0, 10, 10], [1, 1, 10, 10]], float)
    keep = batched_nms(boxes, np.array([0.9, 0.8, 0.7]), np.array([0, 1, 0]), 0.5)
    assert sorted(keep.tolist()) == [0, 1]


def test_select_threshold_class_filter_and_labels():
    boxes = np.array([[0, 0, 10, 10], [100, 100, 120, 130], [300, 300, 340, 340], [0, 0, 10, 10]], float)
    scores = np.array([0.9, 0.3, 0.6, 0.95])
    ids = np.array([0, 1, 2, 0])
    names = ["messenger", "package_robot", "person"]
    out = select(boxes, scores, ids, names, PostParams(conf_threshold=0.5))
    assert [(b.label, round(b.score, 2)) for b in out] == [("messenger", 0.95), ("person", 0.6)]
    out = select(boxes, scores, ids, names, PostParams(conf_threshold=0.2, classes=("package_robot",)))
    assert [(b.label, b.x1, b.y2) for b in out] == [("package_robot", 100.0, 130.0)]
    assert select(boxes, scores, ids, names, PostParams(conf_threshold=0.99)) == []


def test_select_drops_nan_and_degenerate_boxes():
    boxes = np.array([[np.nan, 0, 10, 10], [5, 5, 5, 20], [0, 0, 10, 10]], float)
    out = select(boxes, np.array([0.9, 0.9, np.nan]), np.zeros(3, int), ["a"], PostParams(conf_threshold=0.1))
    assert out == []


def test_post_params_validate():
    with pytest.raises(ValueError):
        PostParams(conf_threshold=1.5)
    with pytest.raises(ValueError):
        PostParams(iou_threshold=-0.1)


def test_letterbox_roundtrip_non_square():
    rgb = np.zeros((300, 800, 3), np.uint8)
    img, geo = letterbox(rgb, 320, 256)
    assert img.shape == (256, 320, 3)
    assert geo.pad_x == 0 and geo.pad_y == (256 - 120) // 2
    src = np.array([[100.0, 50.0, 500.0, 250.0]])
    np.testing.assert_allclose(geo.to_source(geo.to_net(src)), src, atol=1e-9)
    assert img[0, 0].tolist() == [114, 114, 114]  # padding grey


def test_yolo_output_rows_layouts():
    v5 = np.zeros((1, 100, 8))
    rows, obj = yolo_output_rows(v5, "auto", 3)
    assert rows.shape == (100, 8) and obj
    v8 = np.zeros((1, 7, 100))
    rows, obj = yolo_output_rows(v8, "auto", 3)
    assert rows.shape == (100, 7) and not obj
    rows, obj = yolo_output_rows(v8, "auto", None)  # no names: the short axis is channels
    assert rows.shape == (100, 7) and not obj
    with pytest.raises(ValueError):
        yolo_output_rows(np.zeros((2, 3, 4, 5)), "auto", 3)


def test_parse_names_metadata_forms():
    assert parse_names_metadata("{1: 'b', 0: 'a'}") == ["a", "b"]
    assert parse_names_metadata("['x', 'y']") == ["x", "y"]
    assert parse_names_metadata("") is None


# ---------------------------------------------------------------- darknet


@pytest.fixture(scope="module")
def tiny_darknet(tmp_path_factory):
    return write_tiny_darknet(tmp_path_factory.mktemp("darknet"), classes=2, size=64, obj_logit=6.0)


def test_darknet_tiny_model_loads_and_parses_yolo_layers(tiny_darknet):
    cfg, weights = tiny_darknet
    det = DarknetDetector(cfg, weights, names=["messenger", "person"], params=PostParams(conf_threshold=0.5))
    assert len(det.out_names) == 2  # two [yolo] heads, like yolov4-tiny
    boxes = det.detect(FRAME)
    # every cell of the 2x2 coarse head: one 24x24 (net px of 64) class-0 box at its centre
    got = sorted((round(b.x1), round(b.y1), round(b.x2), round(b.y2)) for b in boxes)
    w, h = 640 * 24 / 64, 480 * 24 / 64
    want = sorted((round(cx - w / 2), round(cy - h / 2), round(cx + w / 2), round(cy + h / 2))
                  for cx in (160, 480) for cy in (120, 360))
    assert got == want
    assert all(b.label == "messenger" for b in boxes)
    assert all(abs(b.score - sigmoid(6.0) ** 2) < 1e-3 for b in boxes)


def test_darknet_threshold_and_class_filter(tiny_darknet):
    cfg, weights = tiny_darknet
    strict = DarknetDetector(cfg, weights, names=["messenger", "person"], params=PostParams(conf_threshold=0.999))
    assert strict.detect(FRAME) == []
    others = DarknetDetector(cfg, weights, names=["messenger", "person"],
                             params=PostParams(conf_threshold=0.1, classes=("person",)))
    assert others.detect(FRAME) == []


def test_darknet_weights_of_wrong_size_is_a_load_error(tiny_darknet, tmp_path):
    cfg, weights = tiny_darknet
    short = tmp_path / "short.weights"
    short.write_bytes(weights.read_bytes()[:100])
    with pytest.raises(ModelLoadError):
        DarknetDetector(cfg, short)


def test_darknet_cfg_that_is_not_a_cfg(tiny_darknet, tmp_path):
    _, weights = tiny_darknet
    bad = tmp_path / "bad.cfg"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 4)
    with pytest.raises(ModelLoadError):
        DarknetDetector(bad, weights)


# ---------------------------------------------------------------- onnx (YOLOv5 / v8)


@needs_onnx
@pytest.mark.parametrize("layout", ["v5", "v8"])
def test_onnx_tiny_model_boxes_map_back_through_letterbox(tmp_path, layout):
    # net input 64x64; a 640x480 frame letterboxes at scale 0.1 with 8 px pad top and bottom
    if layout == "v5":  # cx, cy, w, h, obj, cls...
        rows = [[32, 32, 16, 16, 0.9, 0.9, 0.1], [32, 33, 16, 16, 0.8, 0.9, 0.1], [10, 20, 4, 8, 0.9, 0.05, 0.7]]
    else:  # cx, cy, w, h, cls...
        rows = [[32, 32, 16, 16, 0.81, 0.1], [32, 33, 16, 16, 0.72, 0.1], [10, 20, 4, 8, 0.05, 0.63]]
    path = write_tiny_onnx(tmp_path / f"{layout}.onnx", rows, layout=layout, names=["messenger", "person"])
    det = OnnxDetector(path, params=PostParams(conf_threshold=0.5))
    assert det.names == ["messenger", "person"]
    boxes = det.detect(FRAME)
    got = [(b.label, round(b.score, 2), round(b.x1), round(b.y1), round(b.x2), round(b.y2)) for b in boxes]
    assert got == [("messenger", 0.81, 240, 160, 400, 320), ("person", 0.63, 80, 80, 120, 160)]


@needs_onnx
def test_onnx_names_file_overrides_and_class_filter(tmp_path):
    path = write_tiny_onnx(tmp_path / "m.onnx", [[32, 32, 16, 16, 0.9, 0.9, 0.1]], names=["a", "b"])
    names = tmp_path / "obj.names"
    names.write_text("messenger\nperson\n")
    det = make_detector("onnx", str(path), names_file=str(names), params=PostParams(conf_threshold=0.5))
    assert [b.label for b in det.detect(FRAME)] == ["messenger"]
    det = make_detector("onnx", str(path), params=PostParams(conf_threshold=0.5, classes=("b",)))
    assert det.detect(FRAME) == []


# ---------------------------------------------------------------- bad models, bad images


@pytest.mark.parametrize("content", [b"", b"this is not a model at all\n" * 10, bytes(range(256)) * 40])
def test_onnx_file_that_is_not_a_model_is_a_clear_load_error(tmp_path, content):
    path = tmp_path / "model.onnx"
    path.write_bytes(content)
    with pytest.raises(ModelLoadError, match="model.onnx"):
        OnnxDetector(path)
    with pytest.raises(ModelLoadError):
        BuiltinDetector(path)


def test_missing_model_and_unknown_backend(tmp_path):
    with pytest.raises(ModelLoadError, match="does not exist"):
        make_detector("onnx", str(tmp_path / "nope.onnx"))
    with pytest.raises(ModelLoadError):
        make_detector("darknet", None)
    with pytest.raises(ValueError):
        make_detector("tensorflow", "x")


@pytest.mark.parametrize("image", [
    np.zeros((0, 0, 3), np.uint8),
    np.zeros((480, 640, 3), np.float32),
    np.zeros((480, 640), np.uint8),
    np.zeros((480, 640, 4), np.uint8),
    "not an array",
])
def test_bad_images_raise_invalid_image(tiny_darknet, image):
    cfg, weights = tiny_darknet
    detectors = [DarknetDetector(cfg, weights)] + ([BuiltinDetector()] if BUILTIN_MODEL.is_file() else [])
    for det in detectors:
        with pytest.raises(InvalidImage):
            det.detect(image)


@needs_onnx
def test_tiny_images_of_odd_sizes_work(tmp_path):
    path = write_tiny_onnx(tmp_path / "m.onnx", [[32, 32, 16, 16, 0.9, 0.9, 0.1]])
    det = OnnxDetector(path, params=PostParams(conf_threshold=0.5), layout="v5")
    for shape in [(2, 2, 3), (7, 1001, 3), (1000, 3, 3)]:
        for b in det.detect(np.zeros(shape, np.uint8)):
            assert 0 <= b.x1 <= b.x2 <= shape[1] and 0 <= b.y1 <= b.y2 <= shape[0]
