"""Table 4 of seed paper 001 by simulation: trials of the paper's course, and a randomised sweep.

Writes ``table4.md`` (the paper's values beside ours, plus what the paper did not measure),
``episodes.csv`` (one row per episode, the columns of :func:`run_course_episode`) and
``summary.json``. Resumable: an episode already in ``episodes.csv`` (same course id and trial) is
not run again.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import platform
import subprocess

import numpy as np
import pandas as pd

from benchmarks.course.episode import run_course_episode
from scenarios.course import Course, randomise_course

#: Seed paper 001, Table 4 (omnidirectional wheelchair).
PAPER = {"course_time_s": 180.0, "response_ms": 60.0, "proc_ms": 50.0, "stair_recognition": "80% (4/5 steps)",
         "cnn_accuracy": "75% (15/20)"}


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              check=True).stdout.strip()
    except Exception:  # noqa: BLE001 - not a git checkout
        return "unknown"


def _load_rows(csv: Path) -> list[dict]:
    if not csv.is_file():
        return []
    return pd.read_csv(csv).to_dict("records")


def run_episodes(courses: list[tuple[Course, int]], out: Path, run_seed: int, max_wall_s: float | None,
                 progress: bool = True, **kw) -> pd.DataFrame:
    """Run each (course, trial) not yet in ``out/episodes.csv``; append rows as they finish."""
    out.mkdir(parents=True, exist_ok=True)
    csv = out / "episodes.csv"
    rows = _load_rows(csv)
    done = {(r["course"], int(r["trial"])) for r in rows}
    for course, trial in courses:
        if (course.id, trial) in done:
            continue
        row = run_course_episode(course, run_seed, trial, max_wall_s=max_wall_s, **kw)
        rows.append(row)
        pd.DataFrame(rows).to_csv(csv, index=False)
        if progress:
            print(f"  {course.id} trial {trial}: {row['end']} in {row['course_time_s']:.1f} s sim, "
                  f"{row['wall_s']:.0f} s wall, collisions {row['collisions']}, clearance {row['min_clearance_m']:.2f} m",
                  flush=True)
    return pd.DataFrame(rows)


def _fmt(v, f="{:.1f}") -> str:
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f.format(v)


def write_table4(df: pd.DataFrame, sweep: pd.DataFrame | None, out: Path, course_id: str, meta: dict) -> Path:
    trials = df[df["course"] == course_id]
    ok = trials[trials["success"].astype(bool)]
    resp = trials["response_total_ms"].dropna()
    lines = [f"# Table 4 (seed paper 001) by simulation: course `{course_id}`", "",
             f"{len(trials)} trials; commit {meta['commit']}; {meta['machine']}; load average at the end {meta['load']}.",
             "", "| metric | paper | wheelsim |", "|---|---|---|",
             f"| total course time (s), mean over successful trials | {PAPER['course_time_s']:.0f} s avg of 3 | "
             f"{_fmt(ok['course_time_s'].mean() if len(ok) else math.nan)} ({len(ok)}/{len(trials)} reached the goal) |",
             f"| obstacle-avoidance response (ms): sim delay from the obstacle entering 360 mm to the first stop "
             f"command + compute latency of that decision | {PAPER['response_ms']:.0f} ms avg | "
             f"{_fmt(resp.mean() if len(resp) else math.nan)} ({int(trials['n_response_events'].sum())} events) |",
             f"| processing time per laser frame (ms): stripe + triangulation + obstacles, mean / p95 | "
             f"{PAPER['proc_ms']:.0f} ms | {_fmt(trials['proc_ms_mean'].mean())} / {_fmt(trials['proc_ms_p95'].mean())} |",
             f"| ramp detector per depth frame (ms, not in the paper) | - | {_fmt(trials['ramp_ms_mean'].mean())} |",
             f"| A* replanning (ms), mean / max | - | {_fmt(trials['plan_ms_mean'].mean())} / "
             f"{_fmt(trials['plan_ms_max'].max())} |",
             f"| stair recognition / climbing per step | {PAPER['stair_recognition']} | not run: no stair-climbing "
             f"model (docs/closed_loop.md); the course's stair block is planned around |",
             f"| CNN obstacle type accuracy | {PAPER['cnn_accuracy']} | not run: the CNN is not in the loop yet |",
             f"| collisions (chair contacts with any obstacle or person) | - | {int(trials['collisions'].sum())} |",
             f"| minimum clearance (m) | - | {_fmt(trials['min_clearance_m'].min(), '{:.3f}')} |",
             f"| path length (m), mean | - | {_fmt(trials['path_length_m'].mean(), '{:.2f}')} |",
             f"| success | - | {len(ok)}/{len(trials)} |",
             f"| SPL (geodesic shortest / max(path, shortest)) | - | {_fmt(trials['spl'].mean(), '{:.3f}')} |",
             f"| real-time factor (sim s / wall s, whole loop incl. rendering) | - | "
             f"{_fmt(trials['realtime_factor'].mean(), '{:.3f}')} |", ""]
    if sweep is not None and len(sweep):
        n = len(sweep)
        lines += [f"## Randomised sweep ({n} courses)", "",
                  f"success {int(sweep['success'].astype(bool).sum())}/{n}; collisions "
                  f"{int(sweep['collisions'].sum())}; ends: {sweep['end'].value_counts().to_dict()}; "
                  f"mean SPL {sweep['spl'].mean():.3f}", ""]
    cols = ["trial", "end", "course_time_s", "collisions", "min_clearance_m", "path_length_m", "spl", "stops",
            "response_total_ms", "proc_ms_mean", "ramp_ms_mean", "plan_ms_mean", "realtime_factor", "lighting"]
    table = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in trials.iterrows():
        table.append("| " + " | ".join(_fmt(r[c], "{:.3g}") if isinstance(r[c], float) else str(r[c]) for c in cols) + " |")
    lines += ["## Per trial", "", *table, "",
              "## Notes", "",
              "- Sim time is the course time; compute latencies are wall-clock on this machine (shared CPU).",
              "- Response time is defined per event; events only occur when an obstacle enters the 360 mm range "
              "(a plan that keeps the chair farther away produces none).", ""]
    path = out / "table4.md"
    path.write_text("\n".join(lines))
    return path


def run_table4(out: Path, course: Course, trials: int, run_seed: int, sweep: int, max_wall_s: float | None,
               progress: bool = True) -> dict:
    import os

    df = run_episodes([(course, k) for k in range(trials)], out, run_seed, max_wall_s, progress)
    sw = None
    if sweep:
        variants = [(randomise_course(course, k), 1000 + k) for k in range(sweep)]
        all_rows = run_episodes(variants, out, run_seed, max_wall_s, progress)
        sw = all_rows[all_rows["trial"] >= 1000]
        df = all_rows
    meta = {"commit": _commit(), "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs",
            "load": " ".join(f"{x:.1f}" for x in os.getloadavg())}
    md = write_table4(df, sw, out, course.id, meta)
    trial_rows = df[df["course"] == course.id]
    summary = {"course": course.id, "trials": int(len(trial_rows)), "meta": meta,
               "success": int(trial_rows["success"].astype(bool).sum()),
               "collisions": int(trial_rows["collisions"].sum()),
               "course_time_s_mean": float(trial_rows["course_time_s"].mean()),
               "realtime_factor_mean": float(trial_rows["realtime_factor"].mean()),
               "sweep": None if sw is None else {"n": int(len(sw)), "success": int(sw["success"].astype(bool).sum()),
                                                  "collisions": int(sw["collisions"].sum())}}
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    return {"markdown": md, "summary": summary}
