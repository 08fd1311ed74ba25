"""``wheelsim gate`` as a process: exit codes 0 / 1 / 2 and never a traceback, on synthetic runs."""

import json
import os
from pathlib import Path
import subprocess
import sys

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _run_dir(path: Path, lose: int = 0, speed: float = 1.0, corrupt: bool = False) -> Path:
    rows = []
    for pool in ("a", "b"):
        for i in range(40):
            ok = i % 10 != 0 and not (pool == "a" and i < lose)
            rows.append({"scenario_id": f"{pool}_row", "frame_index": i, "row_key": f"{pool}_row", "pool_key": pool,
                         "outcome": "tp" if ok else "miss", "success": ok})
    path.mkdir(parents=True)
    pd.DataFrame(rows).to_parquet(path / "records.parquet", index=False)
    if corrupt:
        (path / "records.parquet").write_bytes(b"PAR1\x00\x00garbage")
    (path / "manifest.json").write_text(json.dumps({
        "experiment": "table1", "run_seed": 0, "frames_scale": 1.0, "scoring_rules": {"version": 2},
        "scenarios": ["a_row", "b_row"], "speed": {"ratio": speed}}))
    return path


def _gate(*args) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "benchmarks.cli", "gate", *map(str, args)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    d = tmp_path_factory.mktemp("gate")
    out = d / "base.json"
    r = _gate("--write-baseline", _run_dir(d / "base"), out)
    assert r.returncode == 0, r.stderr
    return out


@pytest.mark.slow  # one interpreter start per case: ~15 s each on a loaded 2-core machine
@pytest.mark.parametrize("kw, extra, code", [
    ({}, [], 0),
    ({"lose": 30}, [], 1),  # 27 TP frames of pool a lost
    ({"speed": 1.5}, [], 1),
    ({"corrupt": True}, [], 2),
    ({}, ["--alpha", "-1"], 2),
])
def test_exit_codes_without_traceback(base, tmp_path, kw, extra, code):
    r = _gate("--baseline", base, "--candidate", _run_dir(tmp_path / "cand", **kw), *extra)
    assert r.returncode == code, r.stdout + r.stderr
    assert "Traceback" not in r.stderr + r.stdout
    if code == 1:
        assert "GATE FAILED" in r.stdout
    if code == 2:
        err = r.stderr.strip().splitlines()
        assert err and err[-1].startswith("wheelsim gate: error:") and len(err) <= 8
