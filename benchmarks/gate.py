"""Regression gate: a candidate sweep against a stored baseline, frame by frame on the same seeds.

Both runs score the same frames (same scenarios, seeds and frame indices), so rates are compared
with a **paired** test: for true positives, ``losses`` are frames the baseline got right and the
candidate did not, ``gains`` the reverse; under "no change" each discordant frame is a fair coin,
so the one-sided exact binomial (McNemar) p-value is ``P(X >= losses | n = losses + gains, 1/2)``.
A metric regresses when that p-value is below ``alpha`` (overall) or ``alpha / rows`` (per row,
Bonferroni) **and** the rate moves the wrong way by more than its tolerance. False positives are
tested the same way with the direction reversed. Median corner and slope errors over frames that
are true positives in both runs regress when they grow by more than ``rel`` plus an absolute slack.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import json
import math
from pathlib import Path

import pandas as pd
from scipy.stats import binomtest

from benchmarks.report import wilson
from core.errors import WheelsimError

KEY = ["scenario_id", "frame_index"]


@dataclass(frozen=True)
class GateRules:
    alpha: float = 0.05
    tp_drop_tol: float = 0.02  # absolute rate
    fp_rise_tol: float = 0.02
    err_rel_tol: float = 0.25
    corner_abs_tol_m: float = 0.01
    slope_abs_tol_deg: float = 0.1


def frame_table(records: pd.DataFrame) -> pd.DataFrame:
    """The per-frame columns the gate compares."""
    df = records.copy()
    df["tp_frame"] = df["outcome"].isin(["tp", "tp+fp"]).astype(int)
    df["fp_frame"] = df["outcome"].isin(["fp", "tp+fp"]).astype(int)
    df["error_frame"] = (df["outcome"] == "error").astype(int)
    cols = KEY + ["tp_frame", "fp_frame", "error_frame", "corner_err_max_m", "slope_err_deg"]
    return df[cols].sort_values(KEY).reset_index(drop=True)


def write_baseline(path: Path, run_dir: Path) -> Path:
    """Store a run's per-frame outcomes and its manifest's configuration as a JSON baseline."""
    run_dir = Path(run_dir)
    rec = _load_records(run_dir)
    man = json.loads((run_dir / "manifest.json").read_text()) if (run_dir / "manifest.json").exists() else {}
    ft = frame_table(rec)
    data = {
        "about": "wheelsim gate baseline: per-frame outcomes of a Table I sweep (see benchmarks/gate.py)",
        "config": {k: man.get(k) for k in ("git_commit", "run_seed", "frames_scale", "detector", "detector_params",
                                           "scoring_rules", "scenarios")},
        "frames": json.loads(ft.to_json(orient="records")),
    }
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(data, indent=0))
    return Path(path)


def _load_records(run_dir: Path) -> pd.DataFrame:
    p = Path(run_dir) / "records.parquet"
    if not p.exists():
        raise WheelsimError(f"{run_dir}: no records.parquet (expected a run directory written by `wheelsim table1`)")
    return pd.read_parquet(p)


def load_baseline(path: Path) -> tuple[pd.DataFrame, dict]:
    try:
        data = json.loads(Path(path).read_text())
        frames = pd.DataFrame(data["frames"])
        missing = set(KEY + ["tp_frame", "fp_frame"]) - set(frames.columns)
        if missing:
            raise KeyError(sorted(missing))
    except OSError as exc:
        raise WheelsimError(f"{path}: cannot read baseline ({exc.strerror})") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise WheelsimError(f"{path}: not a wheelsim gate baseline (expected 'frames' with {KEY}: {exc})") from None
    return frames, data.get("config", {})


def _paired(base: pd.Series, cand: pd.Series, worse_when_lost: bool) -> tuple[int, int, float]:
    """(worse, better, one-sided p) for 0/1 series; 'worse' = the candidate moved the bad way."""
    lost = int(((base == 1) & (cand == 0)).sum())
    gained = int(((base == 0) & (cand == 1)).sum())
    worse, better = (lost, gained) if worse_when_lost else (gained, lost)
    n = worse + better
    p = binomtest(worse, n, 0.5, alternative="greater").pvalue if n else 1.0
    return worse, better, float(p)


@dataclass(frozen=True)
class Check:
    scope: str
    metric: str
    baseline: float
    candidate: float
    worse: int
    better: int
    p: float
    regressed: bool
    note: str = ""


def compare(base: pd.DataFrame, cand: pd.DataFrame, rules: GateRules = GateRules()) -> list[Check]:
    m = base.merge(cand, on=KEY, suffixes=("_b", "_c"), how="inner")
    if m.empty:
        raise WheelsimError("gate: baseline and candidate share no (scenario_id, frame_index): were they run on the "
                            "same catalogue, seed and frame scale?")
    checks: list[Check] = []
    groups = [("overall", m)] + list(m.groupby("scenario_id", sort=False))
    n_rows = max(1, len(groups) - 1)
    for scope, g in groups:
        alpha = rules.alpha if scope == "overall" else rules.alpha / n_rows
        for metric, worse_when_lost, tol in (("tp_rate", True, rules.tp_drop_tol), ("fp_rate", False, rules.fp_rise_tol)):
            col = "tp_frame" if metric == "tp_rate" else "fp_frame"
            b, c = g[f"{col}_b"], g[f"{col}_c"]
            worse, better, p = _paired(b, c, worse_when_lost)
            delta = (b.mean() - c.mean()) if worse_when_lost else (c.mean() - b.mean())
            regressed = p < alpha and delta > tol
            lo, hi = wilson(int(c.sum()), len(c))
            checks.append(Check(scope, metric, float(b.mean()), float(c.mean()), worse, better, p, regressed,
                                f"candidate 95% CI {100 * lo:.0f}-{100 * hi:.0f}%"))
        if scope == "overall":
            both = g[(g["tp_frame_b"] == 1) & (g["tp_frame_c"] == 1)]
            for metric, col, slack in (("corner_err_median_m", "corner_err_max_m", rules.corner_abs_tol_m),
                                       ("slope_err_median_deg", "slope_err_deg", rules.slope_abs_tol_deg)):
                if both.empty:
                    continue
                mb, mc = float(both[f"{col}_b"].median()), float(both[f"{col}_c"].median())
                regressed = bool(mc > mb * (1 + rules.err_rel_tol) + slack)
                checks.append(Check(scope, metric, mb, mc, 0, 0, math.nan, regressed,
                                    f"over {len(both)} frames TP in both"))
        errs = int(g["error_frame_c"].sum()) if "error_frame_c" in g else 0
        if errs:
            checks.append(Check(scope, "error_frames", 0.0, float(errs), errs, 0, math.nan, True, "frames raised"))
    return checks


def format_checks(checks: list[Check], only_interesting: bool = True) -> str:
    lines = [f"{'scope':34s} {'metric':22s} {'baseline':>9s} {'candidate':>9s} {'worse':>5s} {'better':>6s} {'p':>8s}  verdict"]
    for c in checks:
        if only_interesting and c.scope != "overall" and not c.regressed and c.worse == 0 and c.better == 0:
            continue
        p = "" if math.isnan(c.p) else f"{c.p:.4f}"
        lines.append(f"{c.scope:34s} {c.metric:22s} {c.baseline:9.3f} {c.candidate:9.3f} {c.worse:5d} {c.better:6d} "
                     f"{p:>8s}  {'REGRESSION' if c.regressed else 'ok'}  {c.note}")
    return "\n".join(lines)


def rules_dict(rules: GateRules) -> dict:
    return asdict(rules)
