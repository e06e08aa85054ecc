"""Scores of an evaluation run: RMSE and the paper's form, confusion, diagnostics, the table and the plots."""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from shared import equations

from .grid import DEFAULT_ESTIMATOR, ESTIMATOR_TEXT, ESTIMATORS, PAPER_TABLE2, SHAPES, TARGETS, EvalParams


def _errors_block(errors: list[dict[str, float]]) -> tuple[dict[str, float], dict[str, float]]:
    rm, pf = {}, {}
    for key in ("theta_deg", "r_m", "d_m"):
        e = np.array([er[key] for er in errors], dtype=float)
        rm[key] = equations.rmse(e)
        pf[key] = equations.paper_form_error(e)
    return rm, pf


def summarize(records: list[dict[str, Any]], noise: str, estimator: str = DEFAULT_ESTIMATOR) -> dict[str, Any]:
    """The ``--json`` object for one noise setting (fields of the issue, plus extras)."""
    directions = [r for r in records if r["kind"] == "direction"]
    shapes = [r for r in records if r["kind"] == "shape"]
    out: dict[str, Any] = {"cases": len(directions), "shape_trials": len(shapes), "noise": noise}
    acc, conf = {}, {}
    for method in ("robust", "paper"):
        table: dict[str, dict[str, int]] = {s: {} for s in SHAPES}
        for r in shapes:
            pred = r.get(f"shape_{method}", "unknown")
            table[r["shape"]][pred] = table[r["shape"]].get(pred, 0) + 1
        conf[method] = table
        acc[method] = ((sum(r.get(f"shape_{method}") == r["shape"] for r in shapes) / len(shapes)) if shapes
                       else float("nan"))
    out["shape_accuracy"], out["confusion"] = acc, conf
    errs = [r[f"errors_{estimator}"] for r in directions if f"errors_{estimator}" in r]
    out["rmse"], out["paper_form"] = _errors_block(errs)
    out["mean_signed"] = {k: float(np.mean([e[k] for e in errs])) if errs else float("nan")
                          for k in ("theta_deg", "r_m", "d_m")}
    out["decoded"] = len(errs)
    out["per_speed"] = {}
    for v in sorted({r["speed_m_s"] for r in directions}):
        ev = [r[f"errors_{estimator}"] for r in directions if r["speed_m_s"] == v and f"errors_{estimator}" in r]
        rm, pf = _errors_block(ev)
        out["per_speed"][f"{v:g}"] = {"rmse": rm, "paper_form": pf, "decoded": len(ev),
                                      "cases": sum(r["speed_m_s"] == v for r in directions)}
    out["estimators"] = {}
    for name in ESTIMATORS:
        errs_o = [r[f"errors_{name}"] for r in directions if f"errors_{name}" in r]
        rm, pf = _errors_block(errs_o)
        out["estimators"][name] = {"rmse": rm, "paper_form": pf, "decoded": len(errs_o), "what": ESTIMATOR_TEXT[name]}
    out["estimator"] = estimator
    # diagnostics: how much of e_theta the messenger drew (odometry) vs the observation
    drawn = [(r["drawn_theta_deg"], r) for r in directions if "drawn_theta_deg" in r and f"decoded_{estimator}" in r]
    if drawn:
        draw_err = [float(equations.wrap_deg(d - r["theta_deg"])) for d, r in drawn]
        obs_err = [float(equations.wrap_deg(r[f"decoded_{estimator}"]["theta_deg"] - d)) for d, r in drawn]
        t_err = [r[f"decoded_{estimator}"]["T_s"] - r["true_T_s"] for _, r in drawn]
        out["diagnostics"] = {"theta_drawn_vs_intended_rmse_deg": equations.rmse(draw_err),
                              "theta_decoded_vs_drawn_rmse_deg": equations.rmse(obs_err),
                              "T_decoded_vs_true_rmse_s": equations.rmse(t_err),
                              "true_T_vs_eq1_rmse_s": equations.rmse(
                                  [r["true_T_s"] - float(equations.triangle_duration_s(r["speed_m_s"]))
                                   for _, r in drawn])}
    triangles = [r for r in directions]
    out["direction_cases_classified_triangle"] = {
        m: (sum(r.get(f"shape_{m}") == "triangle" for r in triangles) / len(triangles)) if triangles else float("nan")
        for m in ("robust", "paper")}
    return out


def format_table(summary: dict[str, Any], params: EvalParams) -> str:
    """Our results beside the paper's Table 2 (sim column) — the paper's numbers are quoted constants."""
    lines = []
    det = ("builtin ONNX detector" if params.detector == "builtin"
           else "GROUND-TRUTH BOXES (--detector truth, diagnosis only)")
    lines.append(f"waggle eval: noise {summary['noise']}, {det}, camera {params.width}x{params.height} at "
                 f"{params.rate_hz:g} Hz "
                 f"(shape trials {summary.get('settings', {}).get('shape_rate_hz', params.rate_hz):g} Hz), "
                 f"code {params.code}, estimator {summary['estimator']}; "
                 f"{summary['cases']} direction cases ({summary['decoded']} decoded), "
                 f"{summary['shape_trials']} shape trials")
    lines.append("")
    hdr = (f"{'v [m/s]':>8} | {'ours: true RMSE':^29} | {'ours: paper form (1/N)sqrt(sum e^2)':^35} | "
           f"{'paper, Table 2 (sim)':^20}")
    sub = (f"{'':>8} | {'e_theta deg':>11} {'e_r m':>7} {'e_d m':>7} | "
           f"{'e_theta deg':>11} {'e_r m':>10} {'e_d m':>10} | "
           f"{'e_theta':>9} {'e_d':>9}")
    lines += [hdr, sub, "-" * len(sub)]
    for v, block in summary["per_speed"].items():
        rm, pf = block["rmse"], block["paper_form"]
        paper = PAPER_TABLE2["per_speed"].get(v)
        pcol = f"{paper[0]:>9.3f} {paper[1]:>9.3f}" if paper else f"{'-':>9} {'-':>9}"
        lines.append(f"{v:>8} | {rm['theta_deg']:>11.3f} {rm['r_m']:>7.3f} {rm['d_m']:>7.3f} | "
                     f"{pf['theta_deg']:>11.4f} {pf['r_m']:>10.4f} {pf['d_m']:>10.4f} | {pcol}")
    rm, pf = summary["rmse"], summary["paper_form"]
    pa = PAPER_TABLE2["average"]
    lines.append(f"{'all':>8} | {rm['theta_deg']:>11.3f} {rm['r_m']:>7.3f} {rm['d_m']:>7.3f} | "
                 f"{pf['theta_deg']:>11.4f} {pf['r_m']:>10.4f} {pf['d_m']:>10.4f} | "
                 f"{pa[0]:>9.3f} {pa[1]:>9.3f} (average)")
    lines.append(f"paper, Table 2: e_r ~0 m in simulation, {PAPER_TABLE2['e_r_exp_m']} m in experiment; "
                 f"shape accuracy {PAPER_TABLE2['shape_accuracy_sim']:.0%} sim, "
                 f"{PAPER_TABLE2['shape_accuracy_exp']:.1%} exp")
    lines.append("(the paper's Table 2 rows are per-speed averages over its 16 cases; "
                 "its printed form (1/N)sqrt(sum e^2) is not an RMSE -- "
                 "compare our true RMSE with its numbers only knowing that)")
    for name, alt in summary.get("estimators", {}).items():
        a = alt["rmse"]
        mark = "*" if name == summary["estimator"] else " "
        lines.append(f" {mark}estimator {name:<8} true RMSE e_theta {a['theta_deg']:6.3f} deg, e_r {a['r_m']:6.3f} m, "
                     f"e_d {a['d_m']:6.3f} m ({alt['decoded']} decoded) -- {alt['what']}")
    lines.append("")
    acc = summary["shape_accuracy"]
    if summary["shape_trials"]:
        lines.append(f"shape accuracy ({summary['shape_trials']} trials): robust {acc['robust']:.3f}, "
                     f"paper bands {acc['paper']:.3f}")
        for method in ("robust", "paper"):
            lines.append(f"  confusion ({method}), true -> predicted: " + "; ".join(
                f"{t}: " + ", ".join(f"{p} {n}" for p, n in sorted(row.items()))
                for t, row in summary["confusion"][method].items()))
    else:
        lines.append("shape trials: none in this run")
    diag = summary.get("diagnostics")
    if diag:
        lines.append(f"diagnostics: theta drawn vs intended {diag['theta_drawn_vs_intended_rmse_deg']:.3f} deg RMS "
                     f"(messenger odometry), decoded vs drawn {diag['theta_decoded_vs_drawn_rmse_deg']:.3f} deg RMS "
                     f"(perception); T decoded vs true {diag['T_decoded_vs_true_rmse_s']:.3f} s RMS, "
                     f"true T vs eq. 1 {diag['true_T_vs_eq1_rmse_s']:.3f} s RMS")
    lines.append("")
    verdict = []
    checks = ([("shape accuracy (robust)", acc["robust"], TARGETS["shape_accuracy"], ">=")]
              if summary["shape_trials"] else [])
    checks += [("e_theta RMSE [deg]", rm["theta_deg"], TARGETS["theta_deg"], "<="),
              ("e_r RMSE [m]", abs(rm["r_m"]), TARGETS["r_m"], "<="),
              ("e_d RMSE [m]", rm["d_m"], TARGETS["d_m"], "<=")]
    for name, value, target, op in checks:
        ok = value >= target if op == ">=" else value <= target
        verdict.append(f"{name} {value:.3f} (target {op} {target}): {'met' if ok else 'MISSED'}")
    lines.append("targets: " + "; ".join(verdict))
    return "\n".join(lines)


def write_plots(records: list[dict[str, Any]], summary: dict[str, Any], out_dir: str, suffix: str = "") -> list[str]:
    """PNGs like the paper's figs. 9, 11, 12, 13; returns the paths written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(out_dir, exist_ok=True)
    paths = []
    est = summary["estimator"]
    labels = list(SHAPES) + ["unknown"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    for ax, method in zip(axes, ("robust", "paper"), strict=True):
        m = np.array([[summary["confusion"][method][t].get(p, 0) for p in labels] for t in SHAPES])
        ax.imshow(m, cmap="Blues")
        for i in range(m.shape[0]):
            for j in range(m.shape[1]):
                ax.text(j, i, str(m[i, j]), ha="center", va="center",
                        color="white" if m[i, j] > 0.5 * max(1, m.max()) else "black")
        ax.set_xticks(range(len(labels)), labels)
        ax.set_yticks(range(len(SHAPES)), SHAPES)
        ax.set_xlabel("predicted")
        ax.set_ylabel("true")
        ax.set_title(f"{method}: accuracy {summary['shape_accuracy'][method]:.3f}")
    fig.suptitle(f"Shape confusion ({summary['shape_trials']} trials, noise {summary['noise']}) -- cf. paper fig. 9")
    fig.tight_layout()
    p = os.path.join(out_dir, f"confusion{suffix}.png")
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)

    directions = [r for r in records if r["kind"] == "direction" and f"errors_{est}" in r]
    for key, unit, name, fig_no in (("theta_deg", "deg", "theta_error", 11), ("r_m", "m", "r_error", 12)):
        fig, ax = plt.subplots(figsize=(9, 4))
        for v in sorted({r["speed_m_s"] for r in directions}):
            rs = sorted((r for r in directions if r["speed_m_s"] == v), key=lambda r: r["theta_deg"])
            ax.plot([r["theta_deg"] for r in rs], [r[f"errors_{est}"][key] for r in rs], "o-", label=f"v = {v:g} m/s")
        ax.axhline(0.0, color="grey", lw=0.8)
        ax.set_xlabel("intended direction theta [deg]")
        ax.set_ylabel(f"{'e_theta' if key == 'theta_deg' else 'e_r'} [{unit}]")
        ax.set_title(f"{'Direction' if key == 'theta_deg' else 'Distance'} error per case (noise {summary['noise']}, "
                     f"estimator {est}, true RMSE {summary['rmse'][key]:.3f} {unit}) -- cf. paper fig. {fig_no}")
        ax.legend()
        ax.grid(alpha=0.3)
        fig.tight_layout()
        p = os.path.join(out_dir, f"{name}{suffix}.png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)

    fig = plt.figure(figsize=(6.5, 6.5))
    ax = fig.add_subplot(projection="polar")
    for v in sorted({r["speed_m_s"] for r in directions}):
        rs = [r for r in directions if r["speed_m_s"] == v]
        line = ax.plot(np.radians([r["theta_deg"] for r in rs]), [r["intended_r_m"] for r in rs], "o", mfc="none",
                       label=f"intended, v = {v:g}")[0]
        ax.plot(np.radians([r[f"decoded_{est}"]["theta_deg"] for r in rs]), [r[f"decoded_{est}"]["r_m"] for r in rs],
                "x", color=line.get_color(), label=f"decoded, v = {v:g}")
    ax.set_title(f"Intended (o) vs decoded (x) goals [m], observer frame\n"
                 f"(noise {summary['noise']}) -- cf. paper fig. 13")
    ax.legend(loc="lower left", fontsize=7, bbox_to_anchor=(-0.1, -0.12), ncol=2)
    fig.tight_layout()
    p = os.path.join(out_dir, f"polar_goals{suffix}.png")
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    return paths


def json_safe(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return json_safe(obj.item())
    return obj
