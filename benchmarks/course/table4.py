"""Table 4 of seed paper 001 by simulation: trials of the paper's course, and a randomised sweep.

Writes ``table4.md`` (the paper's values beside ours, plus what the paper did not measure),
``episodes.csv`` (one row per episode, the columns of
:func:`benchmarks.course.episode.run_course_episode`) and ``summary.json``. The episodes go through
the shared runner (:mod:`benchmarks.course.experiment`): cached per episode in ``shards/``,
resumable, ``--workers`` processes.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd

from benchmarks.course.experiment import CourseExperiment, course_tasks
from benchmarks.machine import machine

#: Seed paper 001, Table 4 (omnidirectional wheelchair).
PAPER = {"course_time_s": 180.0, "response_ms": 60.0, "proc_ms": 50.0, "stair_recognition": "80% (4/5 steps)",
         "cnn_accuracy": "75% (15/20)"}


def run_episodes(course_id: str, trials: int, sweep: int, out: Path, run_seed: int, max_wall_s: float | None,
                 workers: int = 1, progress: bool = True, report=None) -> pd.DataFrame:
    """Run (or resume from ``out/shards``) the trials and the sweep through the shared runner;
    one row per finished episode (episodes cut by ``max_wall_s`` are left out and retried next time)."""
    from benchmarks.runner import run

    exp = CourseExperiment(course_tasks(course_id, trials, sweep), run_seed, max_wall_s)
    df = run(exp, out, workers=workers, progress=progress, report=report)
    if "outcome" in df.columns:
        df = df[df["outcome"] != "error"] if "end" not in df.columns else df[df["end"].notna()]
    return df.reset_index(drop=True)


def _fmt(v, f="{:.1f}") -> str:
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f.format(v)


def write_table4(df: pd.DataFrame, sweep: pd.DataFrame | None, out: Path, course_id: str, meta: dict) -> Path:
    trials = df[df["task_kind"] == "trial"]
    ok = trials[trials["success"].astype(bool)]
    resp = trials["response_total_ms"].dropna()
    det = trials["detect_cmd_total_ms"].dropna() if "detect_cmd_total_ms" in trials else pd.Series([], dtype=float)

    def _sum(col):
        return int(trials[col].sum()) if col in trials else 0

    lines = [f"# Table 4 (seed paper 001) by simulation: course `{course_id}`", "",
             f"{len(trials)} trials; commit {meta['commit']}; {meta['machine']}; load average at the end {meta['load']}.",
             "", "| metric | paper | wheelsim |", "|---|---|---|",
             f"| total course time (s), mean over successful trials | {PAPER['course_time_s']:.0f} s avg of 3 | "
             f"{_fmt(ok['course_time_s'].mean() if len(ok) else math.nan)} ({len(ok)}/{len(trials)} reached the goal) |",
             f"| obstacle-avoidance response (ms): sim delay from the obstacle entering 360 mm to the first stop "
             f"command + compute latency of that decision | {PAPER['response_ms']:.0f} ms avg | "
             f"{_fmt(resp.mean() if len(resp) else math.nan)} ({int(trials['n_response_events'].sum())} events; "
             f"{_sum('n_entries_unanswered')} entries without an avoidance command) |",
             f"| detection-to-command (ms): sim time from the sensor frame that triggered an avoidance (stop, wait, "
             f"yield, evade) to the command + compute latency of that decision, every avoidance; the chair mostly "
             f"reacts before the 360 mm entry | {PAPER['response_ms']:.0f} ms avg (response) | "
             f"{_fmt(det.mean() if len(det) else math.nan)} ({_sum('n_detect_events')} events; true front gap at the "
             f"command, median {_fmt(trials['detect_front_m_median'].median() if 'detect_front_m_median' in trials else math.nan, '{:.2f}')} m) |",
             f"| processing time per laser frame (ms): stripe + triangulation + obstacles, mean / p95 | "
             f"{PAPER['proc_ms']:.0f} ms | {_fmt(trials['proc_ms_mean'].mean())} / {_fmt(trials['proc_ms_p95'].mean())} |",
             f"| ramp detector per depth frame (ms, not in the paper) | - | {_fmt(trials['ramp_ms_mean'].mean())} |",
             f"| A* replanning (ms), mean / max | - | {_fmt(trials['plan_ms_mean'].mean())} / "
             f"{_fmt(trials['plan_ms_max'].max())} |",
             f"| stair recognition / climbing per step | {PAPER['stair_recognition']} | not run in the loop: the "
             f"stair variant (models/wheelchair_stairs) climbs the course's block only in isolation (climb.py, "
             f"docs/closed_loop.md); the loop drives models/wheelchair and plans around the stair block |",
             f"| CNN obstacle type accuracy | {PAPER['cnn_accuracy']} | not run: the CNN is not in the loop yet |",
             f"| collisions (chair contacts with any obstacle or person) | - | {int(trials['collisions'].sum())} |",
             f"| minimum clearance (m) | - | {_fmt(trials['min_clearance_m'].min(), '{:.3f}')} |",
             f"| path length (m), mean | - | {_fmt(trials['path_length_m'].mean(), '{:.2f}')} |",
             f"| success | - | {len(ok)}/{len(trials)} |",
             f"| SPL (geodesic shortest / max(path, shortest)) | - | {_fmt(trials['spl'].mean(), '{:.3f}')} |",
             f"| real-time factor (sim s / wall s, whole loop incl. rendering) | - | "
             f"{_fmt(trials['realtime_factor'].mean(), '{:.3f}')} |", ""]
    if sweep is not None and len(sweep):
        sm = sweep_summary(sweep)
        lines += [f"## Randomised sweep ({sm['n']} courses finished)", "",
                  f"success {sm['success']}/{sm['n']} ({100 * sm['success_rate']:.1f} %, goal >= 95 %); collisions "
                  f"{sm['collisions']} (with people {sm['collisions_people']}, goal 0; with the small robot "
                  f"{sm['collisions_robot']}; with static obstacles or stairs {sm['collisions_static']}); "
                  f"ends: {sm['ends']}; mean SPL {sm['spl_mean']:.3f}; response events {sm['response_events']}, "
                  f"mean response {_fmt(sm['response_total_ms_mean'])} ms; detection-to-command events "
                  f"{sm['detect_events']}, mean {_fmt(sm['detect_cmd_total_ms_mean'])} ms; real-time factor mean "
                  f"{sm['realtime_factor_mean']:.3f}", ""]
    cols = ["trial", "end", "course_time_s", "collisions", "min_clearance_m", "path_length_m", "spl", "stops",
            "response_total_ms", "detect_cmd_total_ms", "proc_ms_mean", "ramp_ms_mean", "plan_ms_mean", "realtime_factor", "lighting"]
    cols = [c for c in cols if c in trials.columns]  # rows cached before a column existed lack it
    table = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in trials.iterrows():
        table.append("| " + " | ".join(_fmt(r[c], "{:.3g}") if isinstance(r[c], float) else str(r[c]) for c in cols) + " |")
    lines += ["## Per trial", "", *table, "",
              "## Notes", "",
              "- Sim time is the course time; compute latencies are wall-clock on this machine (shared CPU).",
              "- Response time is defined per event; events only occur when an obstacle enters the 360 mm range "
              "(a plan that keeps the chair farther away produces none); detection-to-command covers every "
              "avoidance command (definitions: benchmarks/course/response.py).", ""]
    path = out / "table4.md"
    path.write_text("\n".join(lines))
    return path


def sweep_summary(sw: pd.DataFrame) -> dict:
    """Success rate and collisions (people, the small robot, static) of the sweep's rows."""
    kind = sw["collision_kind"].fillna("") if "collision_kind" in sw else pd.Series([""] * len(sw))
    coll = sw["collisions"].astype(int) > 0
    resp = sw["response_total_ms"].dropna()
    n = int(len(sw))
    return {"n": n, "success": int(sw["success"].astype(bool).sum()),
            "success_rate": float(sw["success"].astype(bool).mean()) if n else math.nan,
            "collisions": int(coll.sum()), "collisions_people": int((coll & (kind == "human")).sum()),
            "collisions_robot": int((coll & (kind == "two_wheel_robot")).sum()),
            "collisions_static": int((coll & kind.isin(["obstacle", "stairs", "other"])).sum()),
            "ends": {str(k): int(v) for k, v in sw["end"].value_counts().items()},
            "spl_mean": float(sw["spl"].mean()), "response_events": int(sw["n_response_events"].sum()),
            "response_total_ms_mean": float(resp.mean()) if len(resp) else math.nan,
            "detect_events": int(sw["n_detect_events"].sum()) if "n_detect_events" in sw else 0,
            "detect_cmd_total_ms_mean": float(sw["detect_cmd_total_ms"].mean()) if "detect_cmd_total_ms" in sw else math.nan,
            "realtime_factor_mean": float(sw["realtime_factor"].mean())}


def run_table4(out: Path, course_id: str, trials: int, run_seed: int, sweep: int, max_wall_s: float | None,
               progress: bool = True, workers: int = 1) -> dict:
    df = run_episodes(course_id, trials, sweep, out, run_seed, max_wall_s, workers, progress)
    df.drop(columns=[c for c in ("trajectory",) if c in df.columns]).to_csv(out / "episodes.csv", index=False)
    sw = df[df["task_kind"] == "sweep"] if sweep else None
    m = machine()
    meta = {"commit": m["commit"][:12], "machine": f"{m['cpu']}, {m['cores']} CPUs",
            "load": " ".join(f"{x:.1f}" for x in m["loadavg"])}
    md = write_table4(df, sw, out, course_id, meta)
    trial_rows = df[df["task_kind"] == "trial"]
    summary = {"course": course_id, "trials": int(len(trial_rows)), "meta": meta,
               "success": int(trial_rows["success"].astype(bool).sum()),
               "collisions": int(trial_rows["collisions"].sum()),
               "course_time_s_mean": float(trial_rows["course_time_s"].mean()),
               "realtime_factor_mean": float(trial_rows["realtime_factor"].mean()),
               "response_events": int(trial_rows["n_response_events"].sum()),
               "response_total_ms_mean": float(trial_rows["response_total_ms"].mean()),
               "detect_events": int(trial_rows["n_detect_events"].sum()) if "n_detect_events" in trial_rows else 0,
               "detect_cmd_total_ms_mean": (float(trial_rows["detect_cmd_total_ms"].mean())
                                            if "detect_cmd_total_ms" in trial_rows else math.nan),
               "sweep": None if sw is None or not len(sw) else sweep_summary(sw)}
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    return {"markdown": md, "summary": summary}
