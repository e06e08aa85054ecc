"""``waggle detector``: export a training set, train the builtin model, evaluate any backend.

The frames are the simulator's random scenes (:func:`sim_bridge.dataset.random_scene_frames`); writing
them as a dataset and scoring a detector on them is :mod:`services.detect.tools`, training on a YOLO
folder :mod:`services.detect.train`, neither of which needs the simulator.

Subcommands
-----------
``export-dataset --out DIR [--frames N] [--seed S]``
    Render simulator frames and write them as a YOLO/Darknet dataset
    (see :mod:`services.detect.dataset_io`).
``train [--data DIR | --frames N --seed S] [--out FILE.onnx] [--max-minutes M]``
    Train the builtin network on a YOLO dataset (``--data``: yours, e.g.
    labelled photos; default: export fresh renders first) and export ONNX
    (default ``services/detect/models/builtin.onnx``). Needs the ``train``
    extra (torch).
``eval [--frames 500] [--seed S] [--backend ... --model ...]``
    AP50 per class on fresh renders (random poses 0.8-6 m, partial
    occlusion, colour jitter), for any backend; prints a table.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from services.detect.backends import BUILTIN_MODEL, ModelLoadError
from services.detect.dataset_io import DatasetError
from services.detect.tools import EVAL_MIN_VISIBLE, TRAIN_MIN_VISIBLE, Frame, box_tuple, evaluate, write_dataset
from shared.args import ArgumentParser

#: Seeds: training renders use TRAIN_SEED.., evaluation EVAL_SEED (disjoint scenes).
TRAIN_SEED = 1
EVAL_SEED = 20261214


def _fail(prog: str, text: str) -> int:
    print(f"{prog}: {text}", file=sys.stderr)
    return 2


def scene_frames(n: int, seed: int, **kwargs) -> Iterator[Frame]:
    """(rgb, boxes) from the simulator's random scenes (``sim_bridge.dataset``): poses 0.8-6 m,
    crates as occluders, colour/light jitter; boxes as :func:`services.detect.tools.box_tuple`."""
    from sim_bridge.dataset import random_scene_frames

    for rgb, _depth, boxes in random_scene_frames(n, seed, **kwargs):
        yield rgb, [box_tuple(b) for b in boxes]


def export_dataset(out: Path, frames: int, seed: int, valid_fraction: float = 0.0, every: int = 200,
                   min_visible: float = TRAIN_MIN_VISIBLE) -> Path:
    """Render ``frames`` training frames into a YOLO dataset at ``out``; returns its ``obj.data``.

    Objects less visible than ``min_visible`` get no label line.
    """
    return write_dataset(out, scene_frames(frames, seed), frames, valid_fraction, every, min_visible, "rendered")


def cmd_export(args: argparse.Namespace) -> int:
    export_dataset(Path(args.out), args.frames, args.seed, args.valid_fraction)
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    try:
        from services.detect.model_def import NetConfig
        from services.detect.train import TrainParams, train
    except ModuleNotFoundError as exc:
        return _fail("waggle detector train", f"needs the train extra (pip install -e '.[train]'): {exc}")
    if args.data:
        data = Path(args.data)
    else:
        base = Path(args.workdir) if args.workdir else Path(tempfile.mkdtemp(prefix="waggle-detector-"))
        data = base / "dataset"
        print(f"exporting {args.frames} simulator frames (seed {args.seed}) to {data}", flush=True)
        export_dataset(data, args.frames, args.seed)
    params = TrainParams(epochs=args.epochs, batch=args.batch, lr=args.lr, max_minutes=args.max_minutes,
                         seed=args.seed, threads=args.threads, crop_w=args.crop_w, crop_h=args.crop_h)
    cfg = NetConfig(input_w=args.input_w, input_h=args.input_h)
    try:
        train(data, Path(args.out), cfg, params, progress=lambda s: print(s, flush=True))
    except DatasetError as exc:
        return _fail("waggle detector train", str(exc))
    return 0


def cmd_eval(args: argparse.Namespace) -> int:
    from services.detect.metrics import format_table
    from services.detect.service import detector_from_args

    try:
        detector = detector_from_args(args)
    except ModelLoadError as exc:
        return _fail("waggle detector eval", str(exc))
    print(f"evaluating {detector.describe()} on {args.frames} fresh simulator frames (seed {args.seed}, "
          f"conf >= {args.conf})", flush=True)
    result = evaluate(detector, scene_frames(args.frames, args.seed), args.frames)
    print()
    print(f"AP50 on {result['frames']} fresh simulator frames, seed {args.seed} (training renders use seed "
          f"{TRAIN_SEED}); objects less than {EVAL_MIN_VISIBLE:.0%} visible are 'difficult' (ignored, VOC rule):")
    print(format_table(result["ap"]))
    print()
    print("AP50 counting every object, however occluded:")
    print(format_table(result["ap_all"]))
    ms = result["ms"]
    print(f"detect() during eval at conf >= {args.conf} (AP needs the whole precision/recall curve, so NMS sees "
          f"many weak boxes): median {np.median(ms):.2f} ms, p90 {np.percentile(ms, 90):.2f} ms, load average "
          f"{os.getloadavg()[0]:.1f}; the speed figure is sim_bridge/checks/detect_bench.py's")
    if args.require_messenger_ap is not None:
        ap = result["ap"].get("messenger")
        if ap is None or not ap.ap >= args.require_messenger_ap:
            print(f"messenger AP50 below {args.require_messenger_ap}", file=sys.stderr)
            return 1
    return 0


def build_parser() -> argparse.ArgumentParser:
    from services.detect.service import add_detector_arguments

    parser = ArgumentParser(prog="waggle detector", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="cmd", required=True)

    exp = sub.add_parser("export-dataset", help="render simulator frames into a YOLO/Darknet dataset")
    exp.add_argument("--out", required=True, help="dataset folder to write")
    exp.add_argument("--frames", type=int, default=5000)
    exp.add_argument("--seed", type=int, default=TRAIN_SEED)
    exp.add_argument("--valid-fraction", type=float, default=0.0,
                     help="fraction listed in valid.txt instead of train.txt")
    exp.set_defaults(func=cmd_export)

    tr = sub.add_parser("train", help="train the builtin model (torch, CPU) and export ONNX")
    tr.add_argument("--data", help="existing YOLO dataset folder (default: export fresh renders)")
    tr.add_argument("--workdir", help="where to export renders (default: a new temp folder)")
    tr.add_argument("--frames", type=int, default=5000, help="renders to export when --data is not given")
    tr.add_argument("--seed", type=int, default=TRAIN_SEED)
    tr.add_argument("--out", default=str(BUILTIN_MODEL), help=f"ONNX file to write (default {BUILTIN_MODEL})")
    tr.add_argument("--epochs", type=int, default=40)
    tr.add_argument("--batch", type=int, default=32)
    tr.add_argument("--lr", type=float, default=4e-3)
    tr.add_argument("--max-minutes", type=float, default=22.0, help="training time budget (default 22)")
    tr.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")
    tr.add_argument("--crop-w", type=int, default=224, help="train on crops this wide [net px] (0: whole images)")
    tr.add_argument("--crop-h", type=int, default=192, help="crop height [net px]")
    tr.add_argument("--input-w", type=int, default=320)
    tr.add_argument("--input-h", type=int, default=256)
    tr.set_defaults(func=cmd_train)

    ev = sub.add_parser("eval", help="AP50 per class on fresh simulator frames")
    ev.add_argument("--frames", type=int, default=500)
    ev.add_argument("--seed", type=int, default=EVAL_SEED)
    ev.add_argument("--require-messenger-ap", type=float, help="exit 1 if messenger AP50 is below this")
    add_detector_arguments(ev)
    ev.set_defaults(func=cmd_eval, conf=0.01)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(None if argv is None else list(argv))
    for name in ("frames", "epochs", "batch"):
        if getattr(args, name, 1) is not None and getattr(args, name, 1) < 1:
            return _fail(f"waggle detector {args.cmd}", f"--{name} must be >= 1")
    if args.cmd == "train" and args.max_minutes <= 0:
        return _fail("waggle detector train", "--max-minutes must be > 0")
    if args.cmd == "train" and args.data and not Path(args.data).is_dir():
        return _fail("waggle detector train", f"--data {args.data} is not a folder")
    return int(args.func(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
