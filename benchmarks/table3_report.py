"""The Table 3-4 report: the records of a line-laser run beside the paper's values.

Reads only the records (so a resumed or cached run reports the same); writes ``table3.md``,
``records.parquet``, ``timings.parquet``, ``error_vs_distance.png`` and ``manifest.json``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.table3_calibration import LIGHTING

def _cm(x: float) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{100 * x:.2f} cm"


def summarise(df: pd.DataFrame) -> dict:
    """The numbers of the table (metres unless named otherwise), from the records alone."""
    out: dict = {}
    ok = df[df["outcome"] != "error"] if "outcome" in df else df
    meas = ok[~ok["experiment"].isin(["calibration", "cnn"])] if "experiment" in ok else ok.iloc[:0]
    cnn = ok[ok["experiment"] == "cnn"] if "experiment" in ok else ok.iloc[:0]
    out["cnn"] = {}
    for robot in sorted(cnn["robot"].dropna().unique()) if len(cnn) else []:
        c = cnn[cnn["robot"] == robot]
        cpu = (c["cpu_detect_ms"] + c["cpu_laser_ms"]) if "cpu_detect_ms" in c else pd.Series(dtype=float)
        out["cnn"][robot] = {"correct": int(c["success"].sum()), "n": int(len(c)),
                             "cpu_ms_median": float(cpu.median()) if len(cpu) else math.nan,
                             "per_kind": {k: [int(g["success"].sum()), int(len(g))] for k, g in c.groupby("kind")}}
        out.setdefault(robot, {"time_median_ms": math.nan})
    for robot in sorted(meas["robot"].dropna().unique()) if len(meas) else []:
        r = {}
        d = meas[meas["robot"] == robot]
        for tag in ("exact", "linear"):
            st = d[(d["experiment"] == "static") & (d["preset"] == "bright")]
            if len(st):
                per_trial_max = st.groupby("trial")[f"{tag}_error_m"].apply(lambda e: np.nanmax(np.abs(e)) if e.notna().any() else np.nan)
                r[f"static_max_{tag}"] = float(per_trial_max.mean())
                r[f"static_sd_{tag}"] = float(st[f"{tag}_error_m"].std(ddof=1))
                r[f"static_found_{tag}"] = float(st[f"{tag}_found"].mean())
            for preset in LIGHTING:
                sp = d[(d["experiment"] == "static") & (d["preset"] == preset)]
                if len(sp):
                    r[f"preset_{preset}_max_{tag}"] = float(np.nanmax(np.abs(sp[f"{tag}_error_m"]))) if sp[f"{tag}_error_m"].notna().any() else math.nan
                    r[f"preset_{preset}_mean_{tag}"] = float(np.nanmean(np.abs(sp[f"{tag}_error_m"]))) if sp[f"{tag}_error_m"].notna().any() else math.nan
                    r[f"preset_{preset}_found_{tag}"] = float(sp[f"{tag}_found"].mean())
            ss = d[d["experiment"] == "static_seeds"]
            if len(ss):
                e = ss[f"{tag}_error_m"]
                r[f"seeds_max_{tag}"] = float(np.nanmax(np.abs(e))) if e.notna().any() else math.nan
                r[f"seeds_sd_{tag}"] = float(e.std(ddof=1))
                r[f"seeds_found_{tag}"] = float(ss[f"{tag}_found"].mean())
                r["seeds_n"] = int(len(ss))
            ut = d[d["experiment"].isin(["u_block", "t_block"])]
            if len(ut):
                r[f"ut_avg_{tag}"] = float(np.nanmean(np.abs(ut[f"{tag}_error_m"])))
                r[f"ut_found_{tag}"] = float(ut[f"{tag}_found"].mean())
            dy = d[d["experiment"] == "dynamic"]
            if len(dy):
                r[f"dynamic_avg_{tag}"] = float(np.nanmean(np.abs(dy[f"{tag}_error_m"])))
                r[f"dynamic_found_{tag}"] = float(dy[f"{tag}_found"].mean())
            stq = d[d["experiment"] == "stairs"]
            for pose in sorted(stq["pose"].dropna().unique()) if len(stq) else []:
                sp = stq[stq["pose"] == pose]
                r[f"stairs_{pose}_rate_{tag}"] = float(sp[f"{tag}_recognised"].mean())
                r[f"stairs_{pose}_n"] = int(len(sp))
                r[f"stairs_{pose}_count_ok_{tag}"] = float((sp[f"{tag}_steps"] == sp["true_steps"]).mean())
                r[f"stairs_{pose}_riser_err_med_{tag}"] = float(np.nanmedian(sp[f"{tag}_max_riser_err_m"]))
                r[f"stairs_{pose}_tread_err_med_{tag}"] = float(np.nanmedian(sp[f"{tag}_max_tread_err_m"]))
        r["time_median_ms"] = float(1000 * d["t_pipeline_s"].median()) if "t_pipeline_s" in d else math.nan
        pt = d["point_err_median_m"].dropna() if "point_err_median_m" in d else pd.Series(dtype=float)
        r["point_err_median_m"] = float(pt.median()) if len(pt) else math.nan
        out[robot] = r
    cal = ok[ok["experiment"] == "calibration"] if "experiment" in ok else ok.iloc[:0]
    cols = ["robot", "emitter", "pose", "angle_err_deg", "offset_err_mm", "rms_mm", "points", "views",
            "linear_k_mm_per_px", "linear_rms_mm"]
    out["calibration"] = [{c: (int(row[c]) if c in ("points", "views") else row[c]) for c in cols} for _, row in cal.iterrows()]
    out["errors"] = int((df["outcome"] == "error").sum()) if "outcome" in df else 0
    return out


def render_markdown(summary: dict, args_text: str) -> str:
    robots = [r for r in ("mecanum_robot", "wheelchair") if r in summary]
    if not robots:
        return "# Tables 3-4: line-laser measurement rows (simulation)\n\nNo measurement frames in this run.\n"
    names = {"mecanum_robot": "small robot", "wheelchair": "wheelchair"}
    head = "| Metric | Paper | " + " | ".join(f"{names[r]}: exact | {names[r]}: linear (eqs. 1-2, 7-15)" for r in robots) + " |"
    sep = "|" + "---|" * (2 + 2 * len(robots))
    rows = [head, sep]

    def row(label, paper, key, fmt=_cm, extra=None):
        cells = []
        for r in robots:
            for tag in ("exact", "linear"):
                v = summary[r].get(f"{key}_{tag}") if key else None
                cells.append(fmt(v) if v is not None else "n/a")
        if extra:
            cells = extra
        rows.append(f"| {label} | {paper} | " + " | ".join(cells) + " |")

    pct = lambda v: "n/a" if v is None or not math.isfinite(v) else f"{100 * v:.0f}%"  # noqa: E731
    row("Static obstacle error, max (mean over 3 trials of the largest error across distances)",
        "0.8 cm max (3 trials)", "static_max")
    row("Static obstacle error, SD over the 3 trials", "SD 0.12 cm", "static_sd")
    n_seeds = summary[robots[0]].get("seeds_n", 0) if robots else 0
    row(f"Static obstacle error, max over {n_seeds} random seeds", "-", "seeds_max")
    row(f"Static obstacle error, SD over {n_seeds} random seeds", "-", "seeds_sd")
    for preset in LIGHTING:
        row(f"Static, {preset.replace('_', ' ')} preset: max error (3 trials)", "robust to illumination, green floor" if preset != "bright" else "-",
            f"preset_{preset}_max")
        row(f"Static, {preset.replace('_', ' ')} preset: obstacle found", "-", f"preset_{preset}_found", fmt=pct)
    row("U-/T-shaped obstacle error, mean |error| (3 trials)", "0.42 cm avg (3 trials)", "ut_avg")
    row("Dynamic obstacle error, mean |error| (3 trials x 6 frames)", "0.11 cm avg (constant distance)", "dynamic_avg")
    cells = []
    for r in robots:
        c = summary.get("cnn", {}).get(r)
        if c:
            kinds = ", ".join(f"{k} {a}/{b}" for k, (a, b) in sorted(c["per_kind"].items()))
            cells += [f"{100 * c['correct'] / max(c['n'], 1):.0f}% ({c['correct']}/{c['n']}; {kinds})",
                      f"CPU {c['cpu_ms_median']:.1f} ms/frame (CNN + gated laser)"]
        else:
            cells += ["not in this run", ""]
    row("Obstacle classification (CNN, held-out variants; docs/cnn.md)",
        "88% (44/50) small robot; 75% (15/20) wheelchair", None, extra=cells)
    for pose in ("model", "along_flight"):
        row(f"Stair recognition rate, stair laser pose `{pose}` (count right, every riser and tread within 1 cm)",
            "80% (4/5 steps), wheelchair", f"stairs_{pose}_rate", fmt=pct)
        row(f"Stair step count right, pose `{pose}`", "-", f"stairs_{pose}_count_ok", fmt=pct)
    cells = []
    for r in robots:
        t = summary[r]["time_median_ms"]
        cells += [f"{t:.2f} ms" if math.isfinite(t) else "n/a", "(same stripe)"]
    rows.append(f"| Processing time per frame (extraction + triangulation + obstacles/stairs, median, 1 process) | "
                f"45 ms small robot; 50 ms wheelchair | " + " | ".join(cells) + " |")
    cal = ["", "## Laser-plane calibration (calibrated plane vs the model's plane)", "",
           "| robot | laser | pose | angle error | offset error | fit RMS | points | views | linear T_max/t_m | linear height RMS |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for c in summary["calibration"]:
        cal.append(f"| {c['robot']} | {c['emitter']} | {c['pose']} | {c['angle_err_deg']:.4f} deg | {c['offset_err_mm']:.3f} mm | "
                   f"{c['rms_mm']:.3f} mm | {c['points']} | {c['views']} | {c['linear_k_mm_per_px']:.4f} mm/px | {c['linear_rms_mm']:.2f} mm |")
    notes = [
        "", "## Notes", "",
        "* Error = measured - true distance of the obstacle's front (base x, the robot's forward axis).",
        "  'exact' = camera ray intersected with the calibrated laser plane; 'linear' = the paper's eqs. 1-2 / 7-9",
        "  (obstacles) and 10-15 (stairs, eq. 15 corrected to S_n = (T_n - T_{n+1}) L / H), with its floor reference row",
        "  and T_max/t_m fitted on the same calibration images and H, L from the rig.",
        "* Every random draw (noise, speckle, scene jitter) comes from core.seeding: SeedSequence([run seed, crc32 of each",
        "  key part: experiment, robot, preset/pose, distance, trial]).",
        "* The tasks are catalogued in scenarios/catalogue/table3.yaml and run through the shared runner (resumable);",
        "  each frame's `success` (|exact error| <= 1 cm, or the stair flight recognised) is what `wheelsim gate` compares.",
        "* CNN rows: the shipped grid detector (models/cnn) on the paper's case mix, rendered at 640x480 with held-out",
        "  object variants; a case is correct when the best box with IoU >= 0.5 has the right class (docs/cnn.md).",
        f"* Command: `wheelsim table3 {args_text}`",
    ]
    return "\n".join(["# Tables 3-4: line-laser measurement rows (simulation)", ""] + rows + cal + notes) + "\n"


def plot_errors(df, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    df = df[df["experiment"].isin(["static", "static_seeds"])] if "experiment" in df else df.iloc[:0]
    robots = [r for r in ("mecanum_robot", "wheelchair") if r in set(df["robot"])]
    fig, axes = plt.subplots(1, max(1, len(robots)), figsize=(6 * max(1, len(robots)), 4), squeeze=False)
    if not robots:
        axes[0][0].text(0.5, 0.5, "no static-obstacle frames in this run", ha="center", va="center")
    for ax, robot in zip(axes[0], robots):
        d = df[(df["robot"] == robot) & (df["experiment"].isin(["static", "static_seeds"]))]
        for tag, mk in (("exact", "o"), ("linear", "x")):
            for preset, col in (("bright", "C0"), ("dark", "C1"), ("green_floor", "C2")):
                s = d[(d["preset"] == preset) & (d["experiment"] == "static")]
                if len(s):
                    ax.plot(100 * s["true_distance_m"], 100 * s[f"{tag}_error_m"], mk, color=col, alpha=0.7,
                            label=f"{tag}, {preset} (3 trials)")
            s = d[d["experiment"] == "static_seeds"]
            if len(s):
                ax.plot(100 * s["true_distance_m"], 100 * s[f"{tag}_error_m"], mk, color="0.5", alpha=0.5,
                        label=f"{tag}, random seeds")
        ax.axhline(0.8, color="r", lw=0.8, ls="--", label="paper max 0.8 cm")
        ax.axhline(-0.8, color="r", lw=0.8, ls="--")
        ax.set_xlabel("true distance to the obstacle front (cm, base x)")
        ax.set_ylabel("distance error (cm)")
        ax.set_title(robot)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_table3_report(out: Path, df: pd.DataFrame, seed: int, args_text: str, wall_s: float,
                        tasks=()) -> dict:
    """Write table3.md, records.parquet (no wall-clock columns), timings.parquet, the plot and manifest.json."""
    from benchmarks.table3 import TIMING_COLUMNS

    out = Path(out)
    summary = summarise(df)
    files = {"records": out / "records.parquet", "timings": out / "timings.parquet", "markdown": out / "table3.md",
             "plot": out / "error_vs_distance.png", "manifest": out / "manifest.json"}
    timing_cols = [c for c in TIMING_COLUMNS if c in df]
    df.drop(columns=timing_cols).to_parquet(files["records"], index=False)
    df[["scenario_id", "frame_index", *timing_cols]].to_parquet(files["timings"], index=False)
    files["markdown"].write_text(render_markdown(summary, args_text))
    plot_errors(df[df["outcome"] != "error"] if "outcome" in df else df, files["plot"])
    from benchmarks.table3 import SUCCESS_TOL_M

    manifest = {"experiment": "table3", "run_seed": seed, "frames_scale": None,
                "scenarios": [t.id for t in tasks], "tasks": [t.model_dump(mode="json") for t in tasks],
                "scoring_rules": {"success": "exact |error| <= tol (obstacles); flight recognised (stairs)",
                                  "tol_m": SUCCESS_TOL_M},
                "wall_s": wall_s, "frames": int(len(df)), "summary": summary, "command": f"wheelsim table3 {args_text}"}
    try:
        import mujoco

        manifest["mujoco"] = mujoco.__version__
    except Exception:  # noqa: BLE001
        pass
    files["manifest"].write_text(json.dumps(manifest, indent=2, default=float))
    return {"files": files, "summary": summary}
