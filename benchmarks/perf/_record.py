"""What every bench writes beside its printout: a JSON with the commit, machine, load and figures."""

from __future__ import annotations

import json
import os
from pathlib import Path
import platform
import subprocess
import time

REPO = Path(__file__).resolve().parents[2]


def machine() -> dict:
    """Commit, CPU model, core count and the 1/5/15-minute load averages, now."""
    cpu = ""
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), "")
    except OSError:
        pass
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                cwd=REPO, timeout=10).stdout.strip()
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                                    text=True, cwd=REPO, timeout=10).stdout.strip())
    except (OSError, subprocess.SubprocessError):
        commit, dirty = "", False
    return {"commit": commit + ("+dirty" if dirty else ""), "cpu": cpu or platform.processor() or platform.machine(),
            "cores": os.cpu_count(), "loadavg": [round(x, 2) for x in os.getloadavg()],
            "time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}


def write(name: str, figures: dict, path: str | Path | None = None) -> Path:
    """Write ``runs/bench/<name>.json`` (or ``path``) and print where; returns the path."""
    out = Path(path) if path else Path("runs/bench") / f"{name}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    m = machine()
    out.write_text(json.dumps({"bench": name, **m, "figures": figures}, indent=2, default=float))
    print(f"machine: {m['cpu']} ({m['cores']} cores), load {m['loadavg'][0]:.2f}, commit {m['commit']}; "
          f"figures: {out}")
    return out
