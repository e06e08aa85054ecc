"""Write ``docs/results.md`` from the JSON that ``waggle eval``, ``waggle bench`` and ``waggle trials`` wrote.

Nothing here measures or types a figure: every number in the page is read from a JSON file named in it, and
each section says the command that made its file and the machine and load it ran on. Missing files are listed
as missing, never filled in.

Usage::

    python tools/write_results.py [--docs docs] [--out docs/results.md] [--check]

``--check`` exits 1 when the page on disk differs from what the JSON gives (a test runs it).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

#: The evaluation runs the page reports: (file under docs/, title, role, the command that wrote it).
EVAL_RUNS = (
    ("eval/development.json", "Development grid", "development",
     "waggle eval --split development --noise default --rate 15 --shape-rate 10 --workers 2 "
     "--json docs/eval/development.json --records docs/eval/development_cases.jsonl"),
    ("eval/report.json", "Report grid", "report",
     "waggle eval --split report --noise default --rate 15 --shape-rate 10 --workers 2 --json docs/eval/report.json "
     "--plots docs/eval --records docs/eval/report_cases.jsonl --table docs/eval/report.txt"),
    ("eval/noise_off.json", "Report directions with noise off", "report",
     "waggle eval --split report --noise off --rate 15 --shape-trials 0 --workers 2 --json docs/eval/noise_off.json"),
)
BENCH_FILE = ("bench/bench.json", "waggle bench --json docs/bench/bench.json")
#: The report grid's plots (``--plots docs/eval``), shown under its table when present.
EVAL_PLOTS = (("eval/confusion.png", "confusion matrices"), ("eval/theta_error.png", "direction error per case"),
              ("eval/r_error.png", "distance error per case"), ("eval/polar_goals.png", "intended and decoded goals"))
#: The stop's hold, chosen on development seeds and reported on others.
STOP_HOLD_FILES = (("pose/stop_hold_development.json", "python -m sim_bridge.checks.stop_hold --trials 40 "
                    "--holds 0.2,0.25,0.3,0.5 --json docs/pose/stop_hold_development.json"),
                   ("pose/stop_hold_report.json", "python -m sim_bridge.checks.stop_hold --trials 40 --holds 0.2,0.5 "
                    "--split report --json docs/pose/stop_hold_report.json"))
TRIALS_GLOB = "trials/*.json"
APPROACH_FILES = (("eval/approach_development.json", "development",
                   "waggle eval --approach --split development --workers 2 --json docs/eval/approach_development.json"),
                  ("eval/approach.json", "report",
                   "waggle eval --approach --split report --workers 2 --json docs/eval/approach.json"))
LOCALIZE_FILES = (("testbed", "localize/drive.json", "python -m sim_bridge.checks.localize_drive --seeds 4 --seed 200 "
                   "--seconds 90 --json docs/localize/drive.json"),
                  ("depot", "localize/drive_depot.json", "python -m sim_bridge.checks.localize_drive --scenario "
                   "sim_bridge/scenarios/depot_mission.yaml --seeds 4 --seed 200 --seconds 90 "
                   "--json docs/localize/drive_depot.json"))

SCAN_MATCH_FILES = tuple((f"localize/scan_match_{m}_{r}.json",
                          f"python -m sim_bridge.checks.scan_match --map {arg} --robot {r} "
                          f"--json docs/localize/scan_match_{m}_{r}.json")
                         for m, arg in (("testbed", "testbed"), ("depot", "../shared/maps/depot.yaml"))
                         for r in ("package", "messenger"))


def _load(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def _machine(doc: dict) -> str:
    m = doc.get("machine")
    if not m:
        return "machine not recorded"
    la, end = m.get("load_avg") or [None] * 3, m.get("load_avg_end")
    load = f"load average {la[0]} at the start" + (f", {end[0]} at the end" if end else "")
    code = f"; code {m['code']}" if m.get("code") else ""
    return (f"{m.get('cores')} cores ({m.get('cpu')}), {m.get('memory_gib')} GiB; {load} (1-min); {m.get('utc')} UTC"
            f"{code}")


def _f(v, nd: int = 3) -> str:
    return "-" if v is None else f"{v:.{nd}f}"


def eval_section(doc: dict, title: str, role: str, command: str, source: str) -> list[str]:
    s = doc.get("settings", {})
    out = [f"### {title}", "",
           f"`{command}`", "",
           f"Source `docs/{source}`; {doc['cases']} direction cases ({doc['decoded']} decoded), "
           f"{doc['shape_trials']} shape trials; split **{s.get('split', '?')}** (seed {s.get('seed')}; "
           + ("defaults are chosen here" if role == "development" else "nothing was chosen on these cases")
           + f"); noise {doc['noise']}; camera {s.get('camera')} at {s.get('rate_hz')} Hz "
           f"(shape trials {s.get('shape_rate_hz')} Hz); {s.get('workers')} workers, "
           f"{doc.get('total_wall_s', doc.get('wall_s', 0)):.0f} s wall; {_machine(doc)}.", ""]
    paper = s.get("paper_table2_constants") or {}
    out += ["| v [m/s] | e_θ [deg] | e_r [m] | e_d [m] | paper form e_θ | paper form e_d | "
            "paper Table 2 e_θ (quoted) | paper Table 2 e_d (quoted) |",
            "|---|---|---|---|---|---|---|---|"]
    for v, block in doc.get("per_speed", {}).items():
        rm, pf = block["rmse"], block["paper_form"]
        p = (paper.get("per_speed") or {}).get(v) or [None, None]
        out.append(f"| {v} | {_f(rm['theta_deg'])} | {_f(rm['r_m'])} | {_f(rm['d_m'])} | {_f(pf['theta_deg'], 4)} | "
                   f"{_f(pf['d_m'], 4)} | {_f(p[0])} | {_f(p[1])} |")
    rm, pf, pa = doc["rmse"], doc["paper_form"], paper.get("average") or [None, None]
    out.append(f"| **all** | **{_f(rm['theta_deg'])}** | **{_f(rm['r_m'])}** | **{_f(rm['d_m'])}** | "
               f"{_f(pf['theta_deg'], 4)} | {_f(pf['d_m'], 4)} | {_f(pa[0])} | {_f(pa[1])} |")
    out += ["", f"Errors are true RMSE sqrt(mean e²) of the estimator `{doc['estimator']}` (the decoder's default); "
            "the paper's printed form (1/N)·sqrt(Σe²) is beside it, and the paper's Table 2 numbers are quoted, "
            "not measured.", ""]
    out += ["| estimator | e_θ [deg] | e_r [m] | e_d [m] | decoded | what |", "|---|---|---|---|---|---|"]
    for name, est in doc.get("estimators", {}).items():
        r = est["rmse"]
        mark = " (default)" if name == doc["estimator"] else ""
        out.append(f"| {name}{mark} | {_f(r['theta_deg'])} | {_f(r['r_m'])} | {_f(r['d_m'])} | {est['decoded']} | "
                   f"{est['what']} |")
    if doc.get("shape_trials"):
        acc = doc["shape_accuracy"]
        out += ["", f"Shape accuracy over {doc['shape_trials']} trials: robust classifier **{acc['robust']:.3f}**, "
                f"the paper's bands {acc['paper']:.3f}. Confusion (true → predicted), robust: "
                + "; ".join(f"{t}: " + ", ".join(f"{p} {n}" for p, n in sorted(row.items()))
                            for t, row in doc["confusion"]["robust"].items()) + "."]
    d = doc.get("diagnostics")
    if d:
        out += ["", f"Where the direction error comes from: the messenger drew the triangle "
                f"{d['theta_drawn_vs_intended_rmse_deg']:.3f}° RMS off the intended direction (its odometry), and the "
                f"package robot read it {d['theta_decoded_vs_drawn_rmse_deg']:.3f}° RMS off what was drawn "
                f"(perception); T decoded vs true {d['T_decoded_vs_true_rmse_s']:.3f} s RMS."]
    return out + [""]


def approach_section(docs: Path) -> list[str]:
    out = ["### The messenger approaching by itself (`waggle eval --approach`)", "",
           "Direction cases as a user sets them up: the package robot anywhere on the testbed facing any way, the "
           "messenger 3–6 m from it facing any way; it finds the package robot, drives to a gesture spot in front "
           "of it, aligns and draws, on the real services in lock-step with the simulator, until the triangle is "
           "decoded. Errors are true RMSE against where the package robot truly stood.", ""]
    for source, role, command in APPROACH_FILES:
        doc = _load(docs / source)
        if doc is None:
            out += [f"- missing: `docs/{source}` (`{command}`)", ""]
            continue
        s, t = doc.get("settings", {}), doc.get("targets", {})
        out += [f"`{command}`: split **{role}** (seed {s.get('seed')}; "
                + ("behaviour was developed on these cases" if role == "development"
                   else "nothing was chosen on these cases")
                + f"); {doc.get('wall_s', 0):.0f} s wall; {_machine(doc)}.", "",
                "| cases | decoded | e_θ [deg] | the drawing alone, e_θ [deg] | e_r [m] | e_d [m] | "
                "targets e_θ / e_d |",
                "|---|---|---|---|---|---|---|",
                f"| {doc['cases']} | {doc['decoded']} | **{_f(doc['e_theta_deg'])}** | "
                f"{_f(doc.get('e_theta_drawn_deg'))} | {_f(doc['e_r_m'])} | **{_f(doc['e_d_m'])}** | "
                f"{t.get('theta_deg')} deg / {t.get('d_m')} m ({'met' if doc.get('met') else 'not met'}) |", ""]
        if doc.get("failures"):
            out += ["Cases that did not decode: " + "; ".join(f"case {f['index']} ({f['phase']}): {f['reason']}"
                                                            for f in doc["failures"]) + ".", ""]
    return out


def localize_section(docs: Path) -> list[str]:
    out = ["## Localisation (`sim_bridge.checks.localize_drive`)", "",
           "Each robot drives random routes on the map for the given sim time with the simulator's odometry errors; "
           "its map pose from dead reckoning and with `waggle localize` against ground truth. The matcher's "
           "settings were chosen on seeds 100-101 (development); these are seeds 200 on (report).", ""]
    for where, name, command in LOCALIZE_FILES:
        doc = _load(docs / name)
        out += [f"### {where}", ""]
        if doc is None:
            out += [f"- missing: `docs/{name}` (`{command}`)", ""]
            continue
        drift = {True: "learning odometry's heading drift", False: "without learning odometry's heading drift"}.get(
            doc.get("learn_drift"), "before the heading-drift fit existed")
        out += [f"`{command}`; {doc['seconds']:.0f} s per drive; localised {drift}; {_machine(doc)}.", "",
                "| seed | robot | dead reckoning: position RMS (max) [m] | heading RMS (max) [deg] | "
                "localised: position RMS (max) [m] | heading RMS (max) [deg] | scans matched |",
                "|---|---|---|---|---|---|---|"]
        for run in doc["runs"]:
            for robot, r in run.items():
                if robot == "seed":
                    continue
                o, lo = r["odometry"], r["localize"]
                out.append(f"| {run['seed']} | {robot} | {o['pos_rms_m']:.3f} ({o['pos_max_m']:.3f}) | "
                           f"{o['yaw_rms_deg']:.2f} ({o['yaw_max_deg']:.2f}) | "
                           f"{lo['pos_rms_m']:.3f} ({lo['pos_max_m']:.3f}) | "
                           f"{lo['yaw_rms_deg']:.2f} ({lo['yaw_max_deg']:.2f}) | "
                           f"{r['matched']['matched']} of {sum(r['matched'].values())} |")
        out.append("")
    out += ["### One scan from a drifted prior (`sim_bridge.checks.scan_match`)", "",
            "At 40 random free places per map (seed 7), four scans each, matched from the true pose plus a random "
            "prior error (5 cm, 5 cm, 1 deg standard deviations). No setting was chosen on these places. Made by "
            "`python -m sim_bridge.checks.scan_match --map testbed|../shared/maps/depot.yaml --robot "
            "package|messenger --json docs/localize/scan_match_<map>_<robot>.json`.", "",
            "| map | robot's scanner | scans matched | position RMS (p90) [m] | heading RMS (p90) [deg] | "
            "time per match [ms] | machine |",
            "|---|---|---|---|---|---|---|"]
    for name, command in SCAN_MATCH_FILES:
        doc = _load(docs / name)
        if doc is None:
            out.append(f"| missing: `docs/{name}` (`{command}`) | | | | | | |")
            continue
        out.append(f"| {doc['map']} | {doc['robot']} | {doc['matched']} of {doc['scans']} | "
                   f"{doc['pos_rms_m']:.3f} ({doc['pos_p90_m']:.3f}) | {doc['yaw_rms_deg']:.2f} "
                   f"({doc['yaw_p90_deg']:.2f}) | {doc.get('ms_per_match', 'not measured')} | {_machine(doc)} |")
    out.append("")
    return out


def stop_hold_section(docs: Path) -> list[str]:
    out = ["## The stop's hold (`sim_bridge.checks.stop_hold`)", "",
           "How long the stop pose must hold before it counts: the latency from her arms reaching the pose to the "
           "debounced stop, and false stops over transitions between every other pair of poses (simulated humans, "
           "the package robot's camera at 15 Hz). The default is chosen on the development seeds and reported on "
           "the report seeds.", ""]
    for source, command in STOP_HOLD_FILES:
        doc = _load(docs / source)
        if doc is None:
            out += [f"- missing: `docs/{source}` (`{command}`)"]
            continue
        out += [f"`{command}` ({doc['split']} seeds; {_machine(doc)}; the latencies are sim time, not machine "
                "time)", "",
                "| stop hold [s] | latency p50 [s] | p90 [s] | max [s] | missed | false stops |",
                "|---|---|---|---|---|---|"]
        for row in doc["rows"]:
            lat = row["latency_s"]
            out.append(f"| {row['stop_hold_s']} | {lat['p50']:.3f} | {lat['p90']:.3f} | {lat['max']:.3f} | "
                       f"{row['missed']}/{row['trials']} | {row['false_stops']}/{row['transitions']} |")
        out.append("")
    return out


ENVELOPE_FILE = ("pose/envelope.json", "python -m services.pose.envelope --json docs/pose/envelope.json")


def envelope_section(docs: Path) -> list[str]:
    """MediaPipe's envelope on real photos: the figures the simulator's landmark stand-in obeys."""
    source, command = ENVELOPE_FILE
    doc = _load(docs / source)
    out = ["## Where MediaPipe finds a person (`services.pose.envelope`)", ""]
    if doc is None:
        return out + [f"- missing: `docs/{source}` (`{command}`)", ""]
    s = doc["summary"]
    out += [f"`{command}`: MediaPipe {doc['mediapipe']} (complexity {doc['model_complexity']}, still images) on "
            f"real photos shipped in the scikit-image and matplotlib wheels ({_machine(doc)}). The simulator's "
            "stand-in for MediaPipe (`sim_bridge/landmark_envelope.py`) gives nobody where these figures say "
            "MediaPipe finds nobody.", "",
            "| photo | shoulders [px] | top edge lost her (eye-to-nose heights below the eyes) | smallest shoulders "
            "found, whole frame [px] | in an enlarged crop [px] | found with the face covered |",
            "|---|---|---|---|---|---|"]
    for name, p in s["per_photo"].items():
        out.append(f"| {name} | {p['shoulder_px']} | {p['top_cut_lost_below_eyes']} | "
                   f"{p['min_shoulder_px_frame'] if p['min_shoulder_px_frame'] is not None else 'not found at 100'} | "
                   f"{p['min_shoulder_px_crop']} | {'yes' if p['face_covered_found'] else 'no'} |")
    out += ["", f"The stand-in's rules: the frame's top edge at most {s['top_cut_lost_below_eyes_min']} eye-to-nose "
                f"heights below the eyes (the strictest photo with an unhidden face), shoulders at least "
                f"{s['min_shoulder_px_crop']} px across (the pose service gives MediaPipe the person's box, enlarged; "
                f"on the whole 640x480 frame it needed {s['min_shoulder_px_frame']} px), no face hidden or turned "
                "away. Every variant's found / not found and landmark error is in the JSON's rows.", ""]
    return out


HUMANS_FILES = (("eval/humans_development.json", "development",
                 "waggle eval --humans --people 480 --split development --json docs/eval/humans_development.json"),
                ("eval/humans.json", "report", "waggle eval --humans --people 480 --split report "
                 "--json docs/eval/humans.json"))


def humans_section(docs: Path) -> list[str]:
    """The pose vocabulary read off random people under the envelope (``waggle eval --humans``)."""
    out = ["## Random people read (`waggle eval --humans`)", "",
           "Random people (1.5-1.9 m tall, 1.5-6 m from the messenger's or the package robot's camera, anywhere "
           "across its view, facing any way, 30 % partly behind a shelf or a stack) each show one pose of the "
           "vocabulary for 3 s; the simulator's landmarks under MediaPipe's envelope feed the pose service's own "
           "reader. Nothing is tuned on this; the two splits draw different people.", "",
           "| split | people | showing a command | read | wrong stop | wrong go_to | all wrong | go_to placed p50 / "
           "p90 [m] (1 m or more off) | latency p50 / p90 [s] | read, facing the camera (within 45°) | read, back "
           "turned | machine |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for source, split, command in HUMANS_FILES:
        doc = _load(docs / source)
        if doc is None:
            out.append(f"| {split} | missing: `docs/{source}` (`{command}`) ||||||||||")
            continue
        s = doc["summary"]
        lat = s["latency_s"] or {}
        f, b = s["by_facing"]["front"], s["by_facing"]["back"]
        e = s["go_to_error_m"] or {}
        out.append(f"| {split} | {s['people']} | {s['with_a_command']} | {s['read']} ({100 * s['read_share']:.0f} %)"
                   f" | {s['wrong_stop']} | {s['wrong_go_to']} | {sum(s['wrong_commands'].values())} | "
                   f"{_f(e.get('p50'), 2)} / {_f(e.get('p90'), 2)} ({s['go_to_off']}) | "
                   f"{_f(lat.get('p50'), 2)} / {_f(lat.get('p90'), 2)} | {f['read']}/{f['with_a_command']} | "
                   f"{b['read']}/{b['with_a_command']} | {_machine(doc)} |")
    out += ["", "A wrong command is one she did not give; a go_to she gave but placed 1 m or more from where her arm "
                "meets the floor is counted apart (no stations here, so the floor point, whose range swings with the "
                "ray's elevation; the mission snaps to a station within 15°). "
                "By robot, distance and occluder, and every person's record, are in the JSON. Most commands not "
                "read are the envelope at work: her back turned, her face above the package robot's view nearer "
                "than 3.6-4.25 m, or her raised arms above it (the crossed-arms stop is for that camera).", ""]
    return out


POINTING_FILE = ("pose/pointing_geometry.json",
                 "python -m sim_bridge.checks.pointing_geometry --json docs/pose/pointing_geometry.json")


def pointing_section(docs: Path) -> list[str]:
    out = ["## Placing a pointing person (`sim_bridge.checks.pointing_geometry`)", "",
           "Where the messenger's camera places the human (frames' median) and how far off her combined pointing ray "
           "a floor target she aims at lies, per distance from the messenger, over both arms and her front 15° "
           "either way of it (on the testbed, the development map). A target near her is off in angle mostly by "
           "her place's error; the pointing's station tolerance allows for the p90 place error at 4.5 m "
           "(`PointingParams.position_error_m`).", ""]
    doc = _load(docs / POINTING_FILE[0])
    if doc is None:
        return out + [f"- missing: `docs/{POINTING_FILE[0]}` (`{POINTING_FILE[1]}`)", ""]
    rows = doc["by_human_distance_m"]
    targets = list(next(iter(rows.values()))["targets"])
    out += [f"`{POINTING_FILE[1]}` ({doc['frames']} frames per case; {_machine(doc)})", "",
            "| her distance [m] | place error p50 / p90 / max [m] | depth error mean [m] | "
            + " | ".join(f"target {t} m: angle off p50 / max [°]" for t in targets) + " |",
            "|---|---|---|" + "---|" * len(targets)]

    def pct(values, q):  # linear between ranks, as numpy.percentile (the check's own printout)
        ordered = sorted(values)
        if not ordered:
            return float("nan")
        at = q / 100 * (len(ordered) - 1)
        lo = int(at)
        return ordered[lo] + (ordered[min(lo + 1, len(ordered) - 1)] - ordered[lo]) * (at - lo)

    for d, row in rows.items():
        pe, de = row["position_error_m"], row["depth_error_m"]
        cells = " | ".join(f"{pct(row['targets'][t]['angle_off_deg'], 50):.1f} / "
                           f"{max(row['targets'][t]['angle_off_deg'], default=float('nan')):.1f}" for t in targets)
        out.append(f"| {d} | {pct(pe, 50):.2f} / {pct(pe, 90):.2f} / {max(pe, default=float('nan')):.2f} | "
                   f"{sum(de) / max(1, len(de)):+.2f} | {cells} |")
    return out + [""]


def bench_section(doc: dict) -> list[str]:
    out = ["## Speed (`waggle bench`)", "", f"`{BENCH_FILE[1]}`; {_machine(doc)}.", "",
           "| figure | median | spread | unit | what |", "|---|---|---|---|---|"]
    for name, fig in doc.get("figures", {}).items():
        spread = fig.get("spread")
        spread_s = f"{spread[0]:.3g}–{spread[1]:.3g}" if spread else "-"
        out.append(f"| `{name}` | {fig['value']:.3g} | {spread_s} | {fig.get('unit', '')} | {fig.get('what', '')} |")
    return out + [""]


def trials_section(path: Path, doc: dict) -> list[str]:
    seeds = doc.get("seeds") or [None, None]
    partial = ([f"**Partial: the batch was stopped after {doc['missions']} of its "
                f"{seeds[1] - seeds[0] + 1} missions** (the seeds it finished are below).", ""]
               if doc.get("complete") is False and None not in seeds else [])
    out = [f"### `{path.name}`", "", f"`{doc.get('command', 'waggle trials')}`; {_machine(doc)}.", "", *partial,
           f"{doc['succeeded']} of {doc['missions']} missions succeeded (rate {doc['success_rate']:.2f}); "
           f"goal error p50 {_f((doc.get('goal_error_m') or {}).get('p50'), 2)} m, "
           f"max {_f((doc.get('goal_error_m') or {}).get('max'), 2)} m; {doc.get('wall_s', 0):.0f} s wall.", "",
           "| phase | ok | failed |", "|---|---|---|"]
    for phase, tally in doc.get("by_phase", {}).items():
        out.append(f"| {phase} | {tally['ok']} | {tally['failed']} |")
    stop = doc.get("stop")
    if stop:
        out += ["", f"The stop, timed from the robots' own stamps, over the {stop['robots_that_saw_it']} robots that "
                f"saw it: debounced command {stop['command_s']['p50']:.2f} s after her arms reached the pose (p50; "
                f"max {stop['command_s']['max']:.2f} s; target 0.5 s), zero commanded speed "
                f"{stop['zero_s']['p50']:.2f} s after the command (max {stop['zero_s']['max']:.2f} s; target 0.1 s); "
                f"both met by {stop['met']}."]
    if doc.get("failures"):
        out += ["", "Failures: " + "; ".join(f"seed {f['seed']} in {f['phase']}: {f['reason']}"
                                               for f in doc["failures"]) + "."]
    if "robot_or_person_contact_seeds" in doc:  # (batches run before contacts were recorded have no such field)
        touched = doc["robot_or_person_contact_seeds"]
        out += ["", "Missions where a robot touched the other robot or the human (the simulator's contacts): "
                + (", ".join(f"seed {s}" for s in touched) if touched else "none") + "."]
    return out + [""]


def render(docs: Path) -> str:
    lines = ["# Results", "",
             "Generated by `python tools/write_results.py` from the JSON files named below; do not edit by hand. "
             "Every figure was measured by the command shown with its section, on the machine and load it names.",
             "", "## The paper's experiment (`waggle eval`)", "",
             "Defaults (the decoder's estimator, the classifier's threshold) are chosen on the **development** grid "
             "(seed 1, directions -140…140° in 40° steps) and reported on the **report** grid (seed 0, the paper's 16 "
             "directions -150…150° in 20° steps): the two share no direction and no seed.", ""]
    missing = []
    for source, title, role, command in EVAL_RUNS:
        doc = _load(docs / source)
        if doc is None:
            missing.append(f"docs/{source} (`{command}`)")
            continue
        lines += eval_section(doc, title, role, command, source)
        if source == "eval/report.json":
            lines += [f"![{what}]({png})" for png, what in EVAL_PLOTS if (docs / png).is_file()] + [""]
    lines += approach_section(docs)
    lines += localize_section(docs)
    lines += stop_hold_section(docs)
    lines += envelope_section(docs)
    lines += humans_section(docs)
    lines += pointing_section(docs)
    bench = _load(docs / BENCH_FILE[0])
    if bench is None:
        missing.append(f"docs/{BENCH_FILE[0]} (`{BENCH_FILE[1]}`)")
    else:
        lines += bench_section(bench)
    trials = sorted(docs.glob(TRIALS_GLOB))
    if trials:
        lines += ["## Random missions (`waggle trials`)", ""]
        for path in trials:
            doc = _load(path)
            if doc is not None:
                lines += trials_section(path, doc)
    if missing:
        lines += ["## Not measured yet", ""] + [f"- {m}" for m in missing] + [""]
    return "\n".join(lines).rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python tools/write_results.py", description=__doc__.splitlines()[0])
    p.add_argument("--docs", default=str(REPO / "docs"), help="folder holding eval/, bench/, trials/ (default docs)")
    p.add_argument("--out", default=None, help="page to write (default DOCS/results.md)")
    p.add_argument("--check", action="store_true", help="only check that the page matches the JSON (exit 1 if not)")
    args = p.parse_args(argv)
    docs = Path(args.docs)
    out = Path(args.out) if args.out else docs / "results.md"
    text = render(docs)
    if args.check:
        if not out.is_file() or out.read_text() != text:
            print(f"{out}: out of date with the JSON under {docs}; run python tools/write_results.py",
                  file=sys.stderr)
            return 1
        return 0
    out.write_text(text)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
