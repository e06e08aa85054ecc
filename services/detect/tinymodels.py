"""Tiny synthetic models with known outputs, to prove the loaders and decoders without downloads.

* :func:`write_tiny_darknet` -- a YOLOv4-tiny-like ``.cfg`` (conv + maxpool
  backbone, two ``[yolo]`` heads joined by ``route``/``upsample``) and a
  ``.weights`` file of exactly the right size with Darknet's header. The
  backbone weights are random; the head convs have zero weights and chosen
  biases, so every cell of the coarse head predicts one anchor-sized box of
  class 0 at its centre and the fine head predicts nothing: the output is known.
* :func:`write_tiny_onnx` -- an ONNX graph (built with ``onnx.helper``; the
  ``onnx`` package is needed, not torch) that emits a given table of YOLOv5
  or YOLOv8 rows whatever the input.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def tiny_darknet_cfg(classes: int = 2, size: int = 64,
                     anchors: tuple[int, ...] = (8, 8, 16, 16, 24, 24, 32, 32)) -> str:
    """cfg text: input ``size``; coarse head at stride 32 (mask 2,3), fine head at stride 16 (mask 0,1)."""
    f = 2 * (5 + classes)
    anchor_text = ", ".join(f"{anchors[i]},{anchors[i + 1]}" for i in range(0, len(anchors), 2))

    def conv(filters: int, size_: int, stride: int, bn: bool = True, act: str = "leaky") -> str:
        return (f"[convolutional]\n{'batch_normalize=1' + chr(10) if bn else ''}filters={filters}\nsize={size_}\n"
                f"stride={stride}\npad=1\nactivation={act}\n\n")

    def yolo(mask: str) -> str:
        return (f"[yolo]\nmask = {mask}\nanchors = {anchor_text}\nclasses={classes}\nnum={len(anchors) // 2}\n"
                f"jitter=.3\nscale_x_y = 1.05\nignore_thresh = .7\ntruth_thresh = 1\nrandom=0\n\n")

    return (f"[net]\nbatch=1\nsubdivisions=1\nwidth={size}\nheight={size}\nchannels=3\n\n"
            + conv(8, 3, 2) + conv(8, 3, 2)                       # /4
            + "[maxpool]\nsize=2\nstride=2\n\n" + conv(16, 3, 1)   # /8
            + "[maxpool]\nsize=2\nstride=2\n\n" + conv(16, 3, 1)   # /16  (layer 5)
            + "[maxpool]\nsize=2\nstride=2\n\n" + conv(16, 3, 1)   # /32  (layer 7)
            + conv(f, 1, 1, bn=False, act="linear")               # layer 8: coarse head
            + yolo("2,3")                                         # layer 9
            + "[route]\nlayers = -3\n\n"                          # layer 10 -> layer 7
            + conv(8, 1, 1)                                       # layer 11
            + "[upsample]\nstride=2\n\n"                          # layer 12 -> /16
            + "[route]\nlayers = -1, 5\n\n"                       # layer 13: 8 + 16 channels
            + conv(f, 1, 1, bn=False, act="linear")               # layer 14: fine head
            + yolo("0,1"))                                        # layer 15


def write_tiny_darknet(folder: str | os.PathLike, classes: int = 2, size: int = 64, obj_logit: float = 6.0,
                       seed: int = 0) -> tuple[Path, Path]:
    """Write ``tiny.cfg`` and ``tiny.weights``; returns their paths.

    Expected output on any image (input ``size`` 64 -> coarse grid 2x2):
    four boxes of class 0, score ``sigmoid(obj_logit) ** 2``, centred on the
    cells, each the size of anchor 2 (24x24 net px), i.e. a quarter-wide box
    per image quadrant scaled by 24/64.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    f = 2 * (5 + classes)
    # (in_channels, filters, size, batch_norm) per conv in cfg order
    convs = [(3, 8, 3, True), (8, 8, 3, True), (8, 16, 3, True), (16, 16, 3, True), (16, 16, 3, True),
             (16, f, 1, False), (16, 8, 1, True), (24, f, 1, False)]
    head_bias_coarse = np.zeros(f, np.float32)
    per_anchor = 5 + classes
    for a in range(2):  # anchors of the coarse head
        base = a * per_anchor
        if a == 0:  # anchor index 2 (24x24): confident class 0
            head_bias_coarse[base + 4] = obj_logit
            head_bias_coarse[base + 5] = obj_logit
            head_bias_coarse[base + 6:base + per_anchor] = -obj_logit
        else:
            head_bias_coarse[base + 4:base + per_anchor] = -obj_logit
    head_bias_fine = np.full(f, -obj_logit, np.float32)
    head_bias_fine[[0, 1, 2, 3, per_anchor, per_anchor + 1, per_anchor + 2, per_anchor + 3]] = 0.0
    parts = [np.array([0, 2, 0], np.int32).tobytes(), np.array([0], np.uint64).tobytes()]  # major, minor, rev, seen
    for k, (cin, cout, ks, bn) in enumerate(convs):
        if bn:
            parts += [rng.normal(0, 0.1, cout).astype(np.float32).tobytes(),  # biases (beta)
                      np.ones(cout, np.float32).tobytes(),                    # scales (gamma)
                      np.zeros(cout, np.float32).tobytes(),                   # rolling mean
                      np.ones(cout, np.float32).tobytes(),                    # rolling variance
                      rng.normal(0, 0.2, cout * cin * ks * ks).astype(np.float32).tobytes()]
        else:
            bias = head_bias_coarse if k == 5 else head_bias_fine
            parts += [bias.tobytes(), np.zeros(cout * cin * ks * ks, np.float32).tobytes()]
    cfg = folder / "tiny.cfg"
    weights = folder / "tiny.weights"
    cfg.write_text(tiny_darknet_cfg(classes, size), encoding="utf-8")
    weights.write_bytes(b"".join(parts))
    return cfg, weights


def write_tiny_onnx(path: str | os.PathLike, rows: np.ndarray, layout: str = "v5", input_w: int = 64, input_h: int = 64,
                    names: list[str] | None = None) -> Path:
    """An ONNX model whose output is ``rows`` ((N, 5+C) for v5; given as rows, stored transposed for v8)."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    rows = np.asarray(rows, np.float32)
    table = rows[None] if layout == "v5" else rows.T[None]
    nodes = [helper.make_node("ReduceSum", ["images"], ["total"], keepdims=0),
             helper.make_node("Mul", ["total", "zero"], ["nothing"]),
             helper.make_node("Add", ["table", "nothing"], ["output0"])]
    graph = helper.make_graph(
        nodes, "tiny_yolo",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, input_h, input_w])],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, list(table.shape))],
        initializer=[numpy_helper.from_array(table, "table"), numpy_helper.from_array(np.array(0, np.float32), "zero")])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 8
    if names:
        helper.set_model_props(model, {"names": repr(dict(enumerate(names)))})
    onnx.checker.check_model(model)
    path = Path(path)
    onnx.save(model, str(path))
    return path
