"""Sweep execution: scenarios x frames -> scored per-frame records, in parallel, resumable.

* One task per scenario; a worker process builds the scene and owns its renderer, then renders,
  corrupts, detects and scores every frame of that scenario.
* Randomness: frame ``i`` of scenario ``s`` draws from ``SeedSequence([run_seed, crc32(s.id), i])``
  (pose jitter and sensor noise from its two children), the sensor's noise bank from
  ``SeedSequence([run_seed, crc32(s.id), 2**31])``. Results therefore do not depend on the
  worker count or order, bit for bit.
* Crash isolation: a frame (or a scene) that raises becomes an error row carrying the traceback;
  the sweep goes on.
* Resume: each scenario's rows are written as one parquet shard, atomically (temporary file, then
  rename), named by a key that hashes everything the rows depend on. Re-running the same command
  loads finished shards instead of recomputing them.
"""

from __future__ import annotations

import concurrent.futures as cf
from dataclasses import dataclass, field
import hashlib
import json
import math
import multiprocessing as mp
import os
from pathlib import Path
import sys
import time
import traceback

import numpy as np
import pandas as pd

from benchmarks.scoring import ScoringRules, evaluate_frame
from core.seeding import frame_seed, noise_bank_seed
from scenarios.model import Scenario

FRAME_RATE_HZ = 30.0
#: Wall-clock columns: kept out of records.parquet (which must be identical across runs).
TIMING_COLUMNS = ("t_render_s", "t_noise_s", "t_detect_s", "t_score_s")


@dataclass(frozen=True)
class SweepConfig:
    """What a sweep runs. ``detector``: ``default`` or ``paper`` preset plus ``overrides``."""

    scenarios: tuple[Scenario, ...]
    run_seed: int = 0
    frames_scale: float = 1.0
    min_frames: int = 2
    detector: str = "default"
    overrides: tuple[tuple[str, object], ...] = ()
    rules: ScoringRules = field(default_factory=ScoringRules)
    workers: int = 1
    noise: bool = True
    #: Rerun recording (benchmarks/viz_rerun.py): a directory for one .rrd per scenario, and
    #: whether to log only the frames that were not true positives. Never changes the records.
    rerun_dir: str | None = None
    rerun_only_failures: bool = False

    def frames_for(self, s: Scenario) -> int:
        return max(self.min_frames, int(round(s.frames * self.frames_scale)))

    def detector_params(self):
        from perception.ramp import RampParams

        base = RampParams.paper() if self.detector == "paper" else RampParams.default()
        return base.with_(**dict(self.overrides)) if self.overrides else base


def rerun_path(cfg: SweepConfig, s: Scenario) -> Path | None:
    if not cfg.rerun_dir:
        return None
    mode = "failures" if cfg.rerun_only_failures else "all"
    return Path(cfg.rerun_dir) / f"{s.id}__{shard_key(cfg, s)}__{mode}.rrd"


def shard_key(cfg: SweepConfig, s: Scenario) -> str:
    from importlib.metadata import version

    blob = json.dumps({
        "scenario": s.model_dump(mode="json"), "frames": cfg.frames_for(s), "seed": cfg.run_seed,
        "detector": cfg.detector_params().to_dict(), "rules": cfg.rules.to_dict(), "noise": cfg.noise,
        "wheelsim": version("wheelsim"),
    }, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


def _error_row(s: Scenario, i: int, exc: BaseException) -> dict:
    return {"scenario_id": s.id, "frame_index": i, "outcome": "error",
            "error": "".join(traceback.format_exception(exc))[-4000:]}


def run_scenario(s: Scenario, cfg: SweepConfig, keep_frames: bool = False) -> tuple[list[dict], list]:
    """Render, detect and score every frame of ``s``. Returns (rows, kept) where ``kept`` holds
    (frame, detection result, frame truth, visible ramps) per frame when ``keep_frames``."""
    from perception.ramp import detect_ramps
    from sim.render import Renderer
    from sim.scene import build_scene, place_chair, set_time, viewpoint_pose
    from sim.sensors import DepthNoise, capture, params_for_condition
    from sim.truth import frame_truth

    n = cfg.frames_for(s)
    rows, kept = [], []
    try:
        scene = build_scene(s)
        intr = scene.intrinsics
        params = cfg.detector_params()
        noise = None
        if cfg.noise and s.sensor.noise:
            noise = DepthNoise(intr, params_for_condition(s.condition),
                               noise_bank_seed(cfg.run_seed, s.id))
        renderer = Renderer(scene.model, intr.width, intr.height)
        model_hash = scene.model_hash()
        recorder = None
        if cfg.rerun_dir:
            from benchmarks.sweep_rerun import ScenarioRecorder

            recorder = ScenarioRecorder(s, scene, rerun_path(cfg, s), only_failures=cfg.rerun_only_failures)
    except Exception as exc:  # a scene that cannot be built: one error row per frame
        return [_error_row(s, i, exc) for i in range(n)], kept
    try:
        for i in range(n):
            try:
                pose_rng, noise_rng = (np.random.default_rng(c) for c in frame_seed(cfg.run_seed, s.id, i).spawn(2))
                t0 = time.perf_counter()
                set_time(scene, i / FRAME_RATE_HZ)
                place_chair(scene, *viewpoint_pose(scene, pose_rng))
                clean = capture(scene, renderer, noise_rng, None, frame_index=i)
                t1 = time.perf_counter()
                depth = noise(clean.depth, noise_rng, rgb=clean.rgb) if noise is not None else clean.depth
                frame = type(clean)(depth=depth, intrinsics=intr, T_world_cam=clean.T_world_cam,
                                    timestamp=clean.timestamp, rgb=clean.rgb, frame_index=i, source=s.id)
                t2 = time.perf_counter()
                result = detect_ramps(frame, params)
                t3 = time.perf_counter()
                truth = frame_truth(scene, frame.T_world_cam)
                sc, vis = evaluate_frame(frame, result, truth, s.expect_ramp, cfg.rules, clean_depth=clean.depth,
                                         max_range_m=params.max_range_m)
                t4 = time.perf_counter()
                near_range = float(np.linalg.norm(truth.ramps_cam[0].near_centre)) if truth.ramps_cam else math.nan
                rows.append({
                    "scenario_id": s.id, "frame_index": i, "model_hash": model_hash, **sc.to_dict(),
                    "reason": result.reason or "", "range_m": near_range,
                    "valid_depth_frac": float(np.isfinite(depth).mean()),
                    "t_render_s": t1 - t0, "t_noise_s": t2 - t1, "t_detect_s": t3 - t2, "t_score_s": t4 - t3,
                    "error": "",
                })
                if keep_frames:
                    kept.append((frame, result, truth, vis))
                if recorder is not None:
                    recorder.log_frame(frame, result, truth, vis, rows[-1], clean_depth=clean.depth)
            except Exception as exc:
                rows.append(_error_row(s, i, exc))
    finally:
        renderer.close()
        if recorder is not None:
            recorder.close()
    return rows, kept


def _scenario_columns(s: Scenario) -> dict:
    r = s.structure.ramps[0] if s.structure.ramps else None
    return {
        "table_row": s.table_row if s.table_row is not None else -1, "structure": s.structure.kind,
        "ramp_kind": r.kind if r else "", "direction": r.direction if r else "",
        "offset_deg": s.viewpoint.offset_angle_deg, "distance_m": s.viewpoint.distance_m,
        "condition": s.condition, "expect_ramp": s.expect_ramp,
        "slope_deg_truth": math.degrees(r.slope_rad) if r else math.nan, "width_m_truth": r.width_m if r else math.nan,
    }


def _worker_init() -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")


def _task(args) -> tuple[str, list[dict]]:
    s, cfg = args
    rows, _ = run_scenario(s, cfg)
    return s.id, rows


def _write_shard(path: Path, rows: list[dict]) -> None:
    tmp = path.with_suffix(".tmp")
    pd.DataFrame(rows).to_parquet(tmp, index=False)
    os.replace(tmp, path)


def run_sweep(cfg: SweepConfig, out: Path, progress: bool = True) -> pd.DataFrame:
    """Run (or resume) the sweep into ``out/shards`` and return all rows in catalogue order."""
    shards = Path(out) / "shards"
    shards.mkdir(parents=True, exist_ok=True)
    paths = {s.id: shards / f"{s.id}__{shard_key(cfg, s)}.parquet" for s in cfg.scenarios}
    todo = [s for s in cfg.scenarios
            if not paths[s.id].exists() or (cfg.rerun_dir and not rerun_path(cfg, s).exists())]
    total = sum(cfg.frames_for(s) for s in todo)
    bar = None
    if progress and todo:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="frame", desc="sweep", file=sys.stderr, disable=None)

    unsaved: dict[str, list[dict]] = {}  # rows of scenarios whose worker died: retried on resume

    def finish(sid: str, rows: list[dict], save: bool = True) -> None:
        if save:
            _write_shard(paths[sid], rows)
        else:
            unsaved[sid] = rows
        if bar is not None:
            bar.update(len(rows))

    if todo and cfg.workers > 1:
        ctx = mp.get_context("spawn")  # EGL contexts do not survive fork
        with cf.ProcessPoolExecutor(max_workers=cfg.workers, mp_context=ctx, initializer=_worker_init) as pool:
            futures = {pool.submit(_task, (s, cfg)): s for s in todo}
            for fut in cf.as_completed(futures):
                s = futures[fut]
                try:
                    finish(*fut.result())
                except Exception as exc:  # the worker process died: report, but do not persist
                    finish(s.id, [_error_row(s, i, exc) for i in range(cfg.frames_for(s))], save=False)
    else:
        for s in todo:
            finish(*_task((s, cfg)))
    if bar is not None:
        bar.close()
    frames = []
    for s in cfg.scenarios:
        df = pd.DataFrame(unsaved[s.id]) if s.id in unsaved else pd.read_parquet(paths[s.id])
        for k, v in _scenario_columns(s).items():
            df[k] = v
        frames.append(df)
    df = pd.concat(frames, ignore_index=True)
    # One column order whatever the shards held (error rows carry fewer columns).
    first = ["scenario_id", "frame_index", *_scenario_columns(cfg.scenarios[0]).keys(), "outcome"]
    return df[first + sorted(c for c in df.columns if c not in first)]
