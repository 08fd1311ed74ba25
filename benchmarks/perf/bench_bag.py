"""``wheelsim bench bag``: ``detect-ramp BAG`` messages per second vs the detector's own rate on the same frames.

A Table I scenario is rendered (MuJoCo EGL, its sensor noise, the sweep's seeding); its frames are
written ``--repeat`` times each (>= 100 messages by default) as an organized PointCloud2 topic
(640 x 480, x y z float32) with an Imu and tf into a bag (``--format``: mcap, ros1 or sqlite3).
Then, alternately for ``--trials`` trials:

  detector   ``detect_ramps`` on the same point arrays, one after another (the detector's own rate)
  stream     the bag mode of ``wheelsim detect-ramp BAG --topic ... --imu-topic /imu`` end to end:
             reading, deserializing, decoding PointCloud2, the up vector from the IMU through tf,
             detecting, one JSON line per message (to memory), the summary
  rosbags    the same stream with the zero-copy reader (``core.bags_mapped``) switched off, so every
             message is read by rosbags' own reader (the "before" of that change, in the same run)
  overhead   both streams again with ``detect_ramps`` replaced by a function returning a stored
             result: what the stream costs beyond the detector, per message (short runs, so less
             exposed to other processes than the full streams; the implied ratio is
             detector / (detector + overhead))

Goal: stream rate within 10% of the detector's (ratio >= 0.90). Rates are judged on process CPU
time (robust to other processes taking the cores of a shared machine; on an idle core it equals
wall time), best trial of each; wall-clock figures are printed beside them. The reader's type store
is cached per process (``core.bags_open``), so trials after the first open the bag warm; the
first open of a process (cache cleared) is timed apart and its implied ratio printed. Prints the figures and
writes them as JSON (``--json``, default ``runs/bench/bag.json``) with the commit, CPU and load average.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.machine import cpu_model
from benchmarks.perf._record import write

GOAL_RATIO = 0.90


def make_bag(path: Path, scenario_id: str, n_frames: int, repeat: int, fmt: str | None, seed: int):
    """Render and write the bench bag; returns the frames (in message order)."""
    from benchmarks.rosio.export import SimFrame, render_frames, stamp_of
    from benchmarks.rosio.writer import BagWriter
    from scenarios.model import catalogue_path, load_catalogue

    s = next(x for x in load_catalogue(catalogue_path("table1")) if x.id == scenario_id)
    rendered = list(render_frames(s, n_frames, run_seed=seed))
    order = [rendered[k % n_frames] for k in range(n_frames * repeat)]
    msgs = [SimFrame(sf.frame, sf.truth, stamp_of(k)) for k, sf in enumerate(order)]
    with BagWriter(path, fmt) as w:
        # only what the stream reads: tf, the IMU and the cloud (no RGB, no depth image, no truth)
        from benchmarks.rosio import messages as M
        from benchmarks.rosio.export import BASE, CAM, CLOUD_TOPIC, IMU_TOPIC, WORLD
        from core.frame import invert_transform

        ts = w.typestore
        for k, sf in enumerate(msgs):
            T_wb = np.asarray(sf.truth.T_world_base)
            t = sf.stamp_ns
            if k == 0:
                w.write("/tf_static", M.tf_message(ts, [(BASE, CAM, invert_transform(T_wb) @ sf.frame.T_world_cam)], t), t)
            w.write("/tf", M.tf_message(ts, [(WORLD, BASE, T_wb)], t), t)
            w.write(IMU_TOPIC, M.imu(ts, T_wb[:3, :3].T @ [0, 0, 1.0], t, BASE), t)
            w.write(CLOUD_TOPIC, M.pointcloud2(ts, sf.frame.points, t, CAM), t)
    return msgs


def time_detector(msgs, params) -> tuple[float, float]:
    """(wall, CPU) seconds of ``detect_ramps`` over the messages' point arrays."""
    from perception import detect_ramps

    t0, c0 = time.perf_counter(), time.process_time()
    for sf in msgs:
        detect_ramps(sf.frame.points, params, up_cam=sf.frame.up_cam)
    return time.perf_counter() - t0, time.process_time() - c0


def time_stream(bag: Path, params) -> tuple[float, float, dict]:
    """(wall, CPU) seconds of the CLI's bag mode over the bag, and its summary."""
    from benchmarks.rosio.detect_cli import run_bag
    from benchmarks.rosio.export import CLOUD_TOPIC, IMU_TOPIC

    args = argparse.Namespace(file=str(bag), topic=CLOUD_TOPIC, imu_topic=IMU_TOPIC, info_topic=None,
                              base_frame="base_link", out=None, no_progress=True)
    buf = io.StringIO()
    t0, c0 = time.perf_counter(), time.process_time()
    with contextlib.redirect_stdout(buf):
        run_bag(args, params, None)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    lines = buf.getvalue().splitlines()
    return wall, cpu, json.loads(lines[-1])["summary"]


def time_stream_rosbags_reader(bag: Path, params) -> tuple[float, float, dict]:
    """:func:`time_stream` with ``core.bags_mapped`` declining every bag (rosbags reads all)."""
    from unittest import mock

    import core.bags_mapped

    with mock.patch.object(core.bags_mapped, "mapped_messages", lambda reader, conns: None):
        return time_stream(bag, params)


def time_overhead(bag: Path, params, result, rosbags_reader: bool) -> float:
    """CPU seconds of the stream with ``detect_ramps`` returning ``result`` at once."""
    from unittest import mock

    import perception

    with mock.patch.object(perception, "detect_ramps", lambda *a, **k: result):
        run = time_stream_rosbags_reader if rosbags_reader else time_stream
        return run(bag, params)[1]


def time_reader_parts(bag: Path) -> tuple[float, float]:
    """(CPU seconds to open the bag and decode its first message, CPU seconds per further message)
    of ``core.bags.read_stream`` alone: the stream's fixed cost per bag against its cost per
    message (a 100-message bench bag spreads the fixed cost over few messages)."""
    from benchmarks.rosio.export import CLOUD_TOPIC, IMU_TOPIC
    from core.bags import read_stream

    c0 = time.process_time()
    it = read_stream(bag, CLOUD_TOPIC, imu_topic=IMU_TOPIC)
    next(it)
    c1 = time.process_time()
    n = sum(1 for _ in it)
    return c1 - c0, (time.process_time() - c1) / max(n, 1)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="wheelsim bench bag", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="t1_r03_indoor_asc_20_2.0", help="Table I scenario id")
    ap.add_argument("--frames", type=int, default=20, help="distinct rendered frames (default 20)")
    ap.add_argument("--repeat", type=int, default=5, help="times each frame is written (default 5: 100 messages)")
    ap.add_argument("--trials", type=int, default=3, help="alternating trials of each measurement (default 3)")
    ap.add_argument("--format", choices=["mcap", "ros1", "sqlite3"], default="mcap")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None, help="write the figures here (default runs/bench/bag.json)")
    a = ap.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("MUJOCO_GL", "egl")
    import cv2

    cv2.setNumThreads(1)
    from perception import RampParams

    params = RampParams.default()
    suffix = {"mcap": ".mcap", "ros1": ".bag", "sqlite3": ""}[a.format]
    with tempfile.TemporaryDirectory(prefix="wheelsim-bench-bag-") as d:
        bag = Path(d) / f"bench{suffix or '_ros2'}"
        t0 = time.perf_counter()
        msgs = make_bag(bag, a.scenario, a.frames, a.repeat, a.format, a.seed)
        made = time.perf_counter() - t0
        size = sum(p.stat().st_size for p in ([bag] if bag.is_file() else bag.rglob("*")))
        n = len(msgs)
        time_detector(msgs[:2], params)  # warm-up (imports, first-call allocations)
        from perception import detect_ramps

        stored = detect_ramps(msgs[0].frame.points, params, up_cam=msgs[0].frame.up_cam)
        det, stm, det_w, stm_w, old, old_w, summaries, ovh, ovh_old = [], [], [], [], [], [], [], [], []
        parts, parts_cold = [], []
        for _ in range(a.trials):
            w, c = time_detector(msgs, params)
            det.append(c)
            det_w.append(w)
            w, c, summary = time_stream(bag, params)
            stm.append(c)
            stm_w.append(w)
            summaries.append(summary)
            w, c, _ = time_stream_rosbags_reader(bag, params)
            old.append(c)
            old_w.append(w)
            ovh.append(time_overhead(bag, params, stored, False))
            ovh_old.append(time_overhead(bag, params, stored, True))
            parts.append(time_reader_parts(bag))
            from core.bags_open import clear_cache

            clear_cache()  # the first bag a process opens: its type store built, deserializers generated
            parts_cold.append(time_reader_parts(bag))
    det_hz, stm_hz = n / min(det), n / min(stm)
    ratio = stm_hz / det_hz
    old_hz = n / min(old)
    ratio_wall = (n / min(stm_w)) / (n / min(det_w))
    det_ms, ovh_ms, ovh_old_ms = 1e3 * min(det) / n, 1e3 * min(ovh) / n, 1e3 * min(ovh_old) / n
    open_ms = 1e3 * min(p[0] for p in parts)
    read_ms = 1e3 * min(p[1] for p in parts)
    open_cold_ms = 1e3 * min(p[0] for p in parts_cold)
    # the overhead less the reader's fixed cost (opening the bag, set once per stream), per message
    marginal_ms = max(ovh_ms - open_ms / n, 0.0)
    res = {
        "cpu": cpu_model(), "cpus": os.cpu_count(), "load_avg": list(os.getloadavg()),
        "scenario": a.scenario, "format": a.format, "messages": n, "distinct_frames": a.frames, "bag_bytes": size,
        "bag_write_s": made, "detector_cpu_s": det, "stream_cpu_s": stm, "detector_wall_s": det_w,
        "stream_wall_s": stm_w, "detector_hz": det_hz, "stream_hz": stm_hz, "ratio": ratio, "ratio_wall": ratio_wall,
        "rosbags_reader_cpu_s": old, "rosbags_reader_wall_s": old_w, "rosbags_reader_hz": old_hz,
        "ratio_rosbags_reader": old_hz / det_hz, "goal_ratio": GOAL_RATIO, "goal_met": ratio >= GOAL_RATIO,
        "frames_with_ramp": summaries[-1]["frames_with_ramp"], "skipped": summaries[-1]["skipped"],
        "overhead_cpu_s": ovh, "overhead_rosbags_reader_cpu_s": ovh_old, "detector_ms_per_msg": det_ms,
        "overhead_ms_per_msg": ovh_ms, "overhead_rosbags_reader_ms_per_msg": ovh_old_ms,
        "implied_ratio": det_ms / (det_ms + ovh_ms), "implied_ratio_rosbags_reader": det_ms / (det_ms + ovh_old_ms),
        "reader_open_cpu_ms": open_ms, "reader_cpu_ms_per_msg": read_ms, "overhead_marginal_ms_per_msg": marginal_ms,
        "implied_ratio_long_bag": det_ms / (det_ms + marginal_ms),
        "reader_open_cold_cpu_ms": open_cold_ms,
        "implied_ratio_first_bag": det_ms / (det_ms + ovh_ms + max(open_cold_ms - open_ms, 0.0) / n),
    }
    print(f"wheelsim bench bag: {n} PointCloud2 messages (640x480 organized, {a.frames} distinct frames of "
          f"{a.scenario}) in a {a.format} bag of {size / 1e6:.0f} MB; load average {res['load_avg'][0]:.2f} on "
          f"{res['cpus']} CPUs ({res['cpu']})")
    for name, cpu, wall, hz in (("detector alone ", det, det_w, det_hz), ("detect-ramp BAG", stm, stm_w, stm_hz),
                                ("  rosbags reader", old, old_w, old_hz)):
        print(f"  {name}  CPU best of {a.trials}: {min(cpu):.3f} s => {hz:.1f} msg/s "
              f"(CPU {', '.join(f'{x:.3f}' for x in cpu)} s; wall {', '.join(f'{x:.3f}' for x in wall)} s)")
    print(f"  ramp found in {res['frames_with_ramp']}/{n} messages, {res['skipped']} skipped")
    print(f"  ratio stream / detector = {ratio:.3f} on CPU time, {ratio_wall:.3f} on wall time "
          f"(goal >= {GOAL_RATIO:.2f}: {'met' if res['goal_met'] else 'NOT met'}); with rosbags' reader "
          f"{res['ratio_rosbags_reader']:.3f}")
    print(f"  stream beyond the detector (CPU best of {a.trials}): {ovh_ms:.2f} ms/msg, with rosbags' reader "
          f"{ovh_old_ms:.2f} ms/msg; detector {det_ms:.1f} ms/msg => implied ratio {res['implied_ratio']:.3f} "
          f"({res['implied_ratio_rosbags_reader']:.3f} with rosbags' reader)")
    print(f"  of that, opening the bag and its first message (core.bags.read_stream, once per stream): "
          f"{open_ms:.1f} ms CPU = {open_ms / n:.2f} ms/msg over {n}; the reader then {read_ms:.2f} ms/msg; "
          f"overhead less the opening {marginal_ms:.2f} ms/msg => implied ratio on a long bag "
          f"{res['implied_ratio_long_bag']:.3f}")
    print(f"  the open's type store is cached per process (core.bags_open); the first bag of a process: "
          f"{open_cold_ms:.1f} ms CPU to open + first message => implied ratio on a first {n}-message bag "
          f"{res['implied_ratio_first_bag']:.3f}")
    write("bag", res, a.json)
    return 0
