"""``wheelsim bench rerun``: what Rerun recording costs on the quick Table I sweep.

Runs the sweep that ``wheelsim table1`` runs by default (same catalogues, frame scale and worker
count; any ``table1`` sweep flag can be given after ``--``) with recording off and on, in the same
process and on the same workers, each into a fresh run directory (so nothing is resumed), and
alternates the two ``--repeats`` times so that load changes on the machine hit both alike. Prints:

  off                 sweep wall time without recording (median over repeats)
  on                  sweep wall time with ``--rerun`` (per-scenario files written by the workers)
  overhead            on / off - 1 (target < 25%); also with the merge into one .rrd included
  CPU time            the same ratio in CPU seconds of the workers and this process
  size                merged .rrd size per recorded frame (KiB) and the per-scenario total

Example: ``wheelsim bench rerun -- --workers 2 --repeats 2``. ``--out`` and ``--rerun`` are ignored (each
run goes to a fresh temporary directory, removed afterwards unless ``--keep DIR``).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import platform
import resource
import shutil
import statistics
import tempfile
import time


def _parser() -> argparse.ArgumentParser:
    from benchmarks.commands.table1 import add_sweep_arguments

    ap = argparse.ArgumentParser(prog="wheelsim bench rerun", description=__doc__.split("\n\n")[0])
    add_sweep_arguments(ap)  # the table1 flags and defaults (--rerun/--rerun-only are set here)
    ap.add_argument("--repeats", type=int, default=1, help="off/on pairs to run (default 1)")
    ap.add_argument("--keep", default=None, metavar="DIR", help="keep the run directories under DIR")
    ap.add_argument("--options", default=None, metavar="NAME=VALUE,...",
                    help="recorder options (benchmarks.viz_rerun.RecorderOptions), e.g. cloud_stride=1,depth_stride=1; "
                         "default: $WHEELSIM_RERUN_OPTIONS or the recorder's defaults")
    return ap


def _cpu_s() -> float:
    """CPU seconds (user + system) of this process and of its finished children (the workers)."""
    t = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        r = resource.getrusage(who)
        t += r.ru_utime + r.ru_stime
    return t


def main(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    from dataclasses import replace

    from benchmarks.commands.table1 import config_from_args
    from benchmarks.sweep import rerun_path, run_sweep

    from benchmarks.viz_rerun import OPTIONS_ENV, RecorderOptions

    if args.options is not None:
        os.environ[OPTIONS_ENV] = args.options  # read by the workers' recorders
    options = RecorderOptions.from_env()  # fails here, not in every worker, on a bad value
    root = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="wheelsim_bench_rerun_"))
    root.mkdir(parents=True, exist_ok=True)
    base = config_from_args(args)
    base = replace(base, rerun_dir=None)
    only_failures = args.rerun_only == "failures"
    off_t, on_t, merge_t, off_c, on_c = [], [], [], [], []
    frames = logged = 0
    size = per_scenario = 0
    try:
        for k in range(max(1, args.repeats)):
            out_off = root / f"off{k}"
            t0, c0 = time.perf_counter(), _cpu_s()
            df = run_sweep(base, out_off, progress=False)
            off_t.append(time.perf_counter() - t0)
            off_c.append(_cpu_s() - c0)
            frames = len(df)

            out_on = root / f"on{k}"
            cfg = replace(base, rerun_dir=str(out_on / "rerun"), rerun_only_failures=only_failures)
            t0, c0 = time.perf_counter(), _cpu_s()
            df_on = run_sweep(cfg, out_on, progress=False)
            on_t.append(time.perf_counter() - t0)
            on_c.append(_cpu_s() - c0)
            from benchmarks.viz_rerun import OUTCOME, merge_recordings, read_recordings

            t0 = time.perf_counter()
            paths = [rerun_path(cfg, s) for s in cfg.scenarios]
            merged = merge_recordings(paths, out_on / "run.rrd")
            merge_t.append(time.perf_counter() - t0)
            size = merged.stat().st_size
            per_scenario = sum(p.stat().st_size for p in paths if p.exists())
            logged = sum(len(v.get(OUTCOME + "/log", [])) for v in read_recordings(merged, [OUTCOME + "/log"]).values())
            cols = ["scenario_id", "frame_index", "outcome"]
            m = df[cols].merge(df_on[cols], on=cols[:2], how="outer", suffixes=("_off", "_on"))
            bad = m[m["outcome_off"] != m["outcome_on"]]
            if len(bad):
                print(f"warning: {len(bad)} frame(s) differ between the unrecorded and the recorded sweep:\n"
                      f"{bad.to_string(index=False)}")
            if not args.keep:
                shutil.rmtree(out_off, ignore_errors=True)
                for p in paths:
                    if p.exists():
                        p.unlink()
    finally:
        if not args.keep:
            shutil.rmtree(root, ignore_errors=True)
    off, on, mg = statistics.median(off_t), statistics.median(on_t), statistics.median(merge_t)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; workers {base.workers}; "
          f"{len(base.scenarios)} scenarios, {frames} frames (frame scale {base.frames_scale}); "
          f"rerun-only {args.rerun_only}; repeats {len(off_t)}")
    print(f"recorder options: {options.to_dict()}")
    print(f"recording off        {off:8.2f} s   ({off / max(frames, 1) * 1e3:.1f} ms/frame)   runs: "
          + ", ".join(f"{t:.2f}" for t in off_t))
    print(f"recording on         {on:8.2f} s   ({on / max(frames, 1) * 1e3:.1f} ms/frame)   runs: "
          + ", ".join(f"{t:.2f}" for t in on_t))
    print(f"overhead             {100 * (on / off - 1):+7.1f} %   (wall, median; target < 25%)")
    coff, con = statistics.median(off_c), statistics.median(on_c)
    print(f"CPU time             off {coff:.2f} s, on {con:.2f} s: overhead {100 * (con / coff - 1):+.1f} % "
          f"(workers' and this process's CPU seconds, less sensitive to other load than wall time)")
    print(f"merge into one .rrd  {mg:8.2f} s   overhead incl. merge {100 * ((on + mg) / off - 1):+.1f} %")
    print(f"size                 {size / 1024 / max(logged, 1):8.1f} KiB per recorded frame "
          f"({logged} frames recorded, merged {size / 2**20:.1f} MiB, per-scenario files {per_scenario / 2**20:.1f} MiB)")
    return 0
