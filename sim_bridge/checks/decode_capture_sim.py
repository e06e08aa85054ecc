"""Record GestureTraces from the simulator pipeline, for calibration and regression tests.

``python -m sim_bridge.checks.decode_capture_sim OUT_DIR [--seed N] [--directions N] [--shape-trials N]``
runs cases of ``waggle eval`` (:func:`sim_bridge.evaluation.run_case`: rendered RGB-D, ground-truth
boxes, Kalman track, segmentation; 15 Hz camera, 60 Hz control) and writes, per case,
``<shape>_<index>.csv`` (t,x,y, observer frame) and ``<shape>_<index>.json`` (the case, the segment
window, the observer pose and the evaluation's ground-truth diagnostics). ``run_case`` returns no
traces, so this records the trace that it hands to the classifier and the decoder (by wrapping
:func:`services.classify.classifier.classify` and :func:`services.decode.decoder.decode_trace`).
The files feed ``waggle classify calibrate --traces OUT_DIR`` and tests/data/traces/sim.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from shared.args import ArgumentParser


def capture(out: Path, seed: int, directions: int, shape_trials: int) -> int:
    import services.classify.classifier as classifier_mod
    import services.decode.decoder as decoder_mod
    from sim_bridge import evaluation as ev

    seen: dict = {}
    real_classify, real_decode = classifier_mod.classify, decoder_mod.decode_trace

    def spy_classify(t, x, y, config=None, method="robust"):
        seen["txy"] = (np.asarray(t, float), np.asarray(x, float), np.asarray(y, float))
        return real_classify(t, x, y, config, method)

    def spy_decode(trace, code=None, params=None):
        seen["window"] = {"t_start": trace.t_start, "t_end": trace.t_end,
                          "observer": [trace.observer_x, trace.observer_y, trace.observer_yaw]}
        return real_decode(trace, code, params)

    classifier_mod.classify, decoder_mod.decode_trace = spy_classify, spy_decode
    try:
        params = ev.EvalParams(detector="truth", rate_hz=15.0, control_hz=60.0)
        cases = ev.build_cases(seed=seed, shape_trials=shape_trials)
        dirs = [c for c in cases if c.kind == "direction"]
        rng = np.random.default_rng(seed)
        pick = [dirs[i] for i in sorted(rng.choice(len(dirs), min(directions, len(dirs)), replace=False))]
        pick += [c for c in cases if c.kind == "shape"]
        out.mkdir(parents=True, exist_ok=True)
        written = 0
        for n, case in enumerate(pick, start=1):
            seen.clear()
            rec = ev.run_case(case, params)
            if "txy" not in seen:
                print(f"[{n}/{len(pick)}] case {case.index}: no gesture", file=sys.stderr)
                continue
            t, x, y = seen["txy"]
            stem = out / f"{case.shape}_{case.index:03d}"
            with open(stem.with_suffix(".csv"), "w", encoding="utf-8") as handle:
                handle.write("t,x,y\n")
                for a, b, c in zip(t, x, y, strict=True):
                    handle.write(f"{a:.4f},{b:.5f},{c:.5f}\n")
            meta = {k: rec.get(k) for k in ("shape", "theta_deg", "speed_m_s", "distance_m", "true_T_s",
                                             "segment_T_s", "drawn_theta_deg", "intended_r_m")}
            meta.update(seen.get("window", {}))
            stem.with_suffix(".json").write_text(json.dumps(meta) + "\n", encoding="utf-8")
            written += 1
            print(f"[{n}/{len(pick)}] case {case.index}: {case.shape} -> {stem.name}", file=sys.stderr)
        return written
    finally:
        classifier_mod.classify, decoder_mod.decode_trace = real_classify, real_decode


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m sim_bridge.checks.decode_capture_sim",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--directions", type=int, default=16, help="direction cases drawn from the 64")
    parser.add_argument("--shape-trials", type=int, default=6, help="trials per shape")
    args = parser.parse_args(argv)
    n = capture(args.out, args.seed, args.directions, args.shape_trials)
    print(f"wrote {n} traces to {args.out}")
    return 0 if n else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
