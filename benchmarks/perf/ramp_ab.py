"""Old against new incline detector in one process: ``python -m benchmarks.perf.ramp_ab --base DIR``.

On a shared machine two runs of ``wheelsim bench ramp`` minutes apart differ by up to ~2x with the
neighbours' load; a speed-up is only visible as a ratio measured in the same run. This loads the
``perception/ramp`` package of another checkout (``--base``, e.g. ``git worktree add /tmp/base
COMMIT`` or ``git archive COMMIT | tar -x -C /tmp/base``) under another name beside this tree's,
and alternates blocks (one pass over a frame set each, the order swapped every block) on the same
frames: the hot loop's 12 noisy analytic frames and, unless ``--no-render``, ``--rendered`` frames of
``bench ramp``'s MuJoCo scene (indoor noise, rendered once before timing). Per block it takes the
mean process-CPU and wall time per frame of each detector; it prints the medians and the median
of the per-block ratios old / new (25th-75th percentile). It also checks that both detectors give
the same results (every field but the timings) on every frame, and writes ``runs/bench/ramp_ab.json``
(``--json``) with the commit, CPU and load (:mod:`benchmarks.perf._record`).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.machinery
import importlib.util
import os
import sys
import time
from pathlib import Path

import numpy as np


def _load_base(root: Path):
    """``perception.ramp`` of another checkout as the package ``ramp_ab_base`` (its own modules
    under that name, so both detectors live in this process)."""
    src = root / "perception" / "ramp"
    if not (src / "__init__.py").is_file():
        raise SystemExit(f"ramp_ab: --base {root}: no perception/ramp/__init__.py there")
    name = "ramp_ab_base"

    class _Finder:  # maps ramp_ab_base.X and the base's "perception.ramp.X" imports to its files
        @staticmethod
        def find_spec(fullname, path=None, target=None):
            if fullname == name or fullname.startswith(name + "."):
                rel = fullname[len(name):].lstrip(".")
                f = src / (rel.replace(".", "/") + ".py") if rel else src / "__init__.py"
                if f.is_file():
                    return importlib.util.spec_from_file_location(
                        fullname, f, submodule_search_locations=[str(src)] if not rel else None,
                        loader=_Loader(fullname, f))
            return None

    class _Loader(importlib.machinery.SourceFileLoader):
        def get_code(self, fullname):  # from the source, its imports of its own package renamed;
            # never from or to __pycache__ (the base's own bytecode stays as it is)
            data = self.get_data(self.path).replace(b"perception.ramp.", name.encode() + b".").replace(
                b"from perception.ramp import", b"from " + name.encode() + b" import")
            return compile(data, self.path, "exec", dont_inherit=True)

    sys.meta_path.insert(0, _Finder())
    return importlib.import_module(name)


def _canon(r):
    out = {}
    for f in dataclasses.fields(r):
        if f.name == "timings_s":
            continue
        v = getattr(r, f.name)
        if f.name in ("detections", "rejected"):
            v = [[(g.name, getattr(d, g.name)) for g in dataclasses.fields(d)] for d in v]
        out[f.name] = v
    return out


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    return a == b or (a != a and b != b)


def _rendered(n: int, seed: int):
    from benchmarks.perf.bench_ramp import render_scene
    from sim.render import Renderer
    from sim.scene import place_chair, viewpoint_pose
    from sim.sensors import capture

    scene, noise = render_scene(seed)
    out = []
    with Renderer(scene.model, scene.intrinsics.width, scene.intrinsics.height) as r:
        for i in range(5, 5 + n):
            rng = np.random.default_rng(np.random.SeedSequence([seed, 1, i]))
            place_chair(scene, *viewpoint_pose(scene, rng))
            out.append(capture(scene, r, rng, noise, frame_index=i, with_rgb=False))
    return out


def compare(impl: dict, frames: list, blocks: int) -> dict:
    """Alternating blocks of ``impl`` (name: (detect, params)) over ``frames``: medians and ratios."""
    for fn, p in impl.values():
        for f in frames:
            fn(f, p)
    cpu = {k: [] for k in impl}
    wall = {k: [] for k in impl}
    rc, rw = [], []
    names = list(impl)
    for b in range(blocks):
        got = {}
        for k in (names if b % 2 == 0 else names[::-1]):
            fn, p = impl[k]
            c0, t0 = time.process_time(), time.perf_counter()
            for f in frames:
                fn(f, p)
            got[k] = ((time.process_time() - c0) / len(frames), (time.perf_counter() - t0) / len(frames))
            cpu[k].append(got[k][0])
            wall[k].append(got[k][1])
        rc.append(got["old"][0] / got["new"][0])
        rw.append(got["old"][1] / got["new"][1])
    q = lambda a: [float(np.quantile(a, 0.25)), float(np.median(a)), float(np.quantile(a, 0.75))]  # noqa: E731
    return {"frames": len(frames), "blocks": blocks,
            "cpu_median_s": {k: float(np.median(v)) for k, v in cpu.items()},
            "wall_median_s": {k: float(np.median(v)) for k, v in wall.items()},
            "ratio_cpu_old_new": q(rc), "ratio_wall_old_new": q(rw)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.perf.ramp_ab", description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", required=True, help="root of the other checkout (its perception/ramp is 'old')")
    ap.add_argument("--blocks", type=int, default=30, help="alternating blocks per frame set (default 30)")
    ap.add_argument("--rendered", type=int, default=24, help="rendered frames (default 24)")
    ap.add_argument("--no-render", action="store_true")
    ap.add_argument("--json", help="default runs/bench/ramp_ab.json")
    a = ap.parse_args(argv)
    import cv2

    cv2.setNumThreads(1)
    from benchmarks.perf.bench_ramp import _frames
    from perception.ramp import RampParams, detect_ramps

    base = _load_base(Path(a.base).resolve())
    impl = {"old": (base.detect_ramps, base.RampParams.default()), "new": (detect_ramps, RampParams.default())}
    sets = {"analytic": _frames(12, 0)}
    if not a.no_render:
        sets["rendered"] = _rendered(a.rendered, 0)
    res = {"base": str(a.base), "machine": {"cpus": os.cpu_count(), "load_avg": list(os.getloadavg())}, "sets": {}}
    print(f"ramp_ab: old = {a.base}, new = this tree; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    for name, frames in sets.items():
        same = all(_same(_canon(impl["old"][0](f, impl["old"][1])), _canon(impl["new"][0](f, impl["new"][1])))
                   for f in frames)
        r = compare(impl, frames, a.blocks)
        r["same_results"] = same
        res["sets"][name] = r
        c, w = r["cpu_median_s"], r["wall_median_s"]
        lo, md, hi = r["ratio_cpu_old_new"]
        print(f"  {name} ({len(frames)} frames x {a.blocks} blocks): CPU old {1e3 * c['old']:.3f} ms, new {1e3 * c['new']:.3f} ms, "
              f"old/new {md:.3f} [{lo:.3f}-{hi:.3f}]; wall old {1e3 * w['old']:.3f}, new {1e3 * w['new']:.3f} ms, "
              f"old/new {r['ratio_wall_old_new'][1]:.3f}; same results: {same}")
    res["machine"]["load_avg_end"] = list(os.getloadavg())
    from benchmarks.perf import _record

    _record.write("ramp_ab", res, a.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
