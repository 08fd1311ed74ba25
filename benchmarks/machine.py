"""What a run or a bench records about where it ran: the commit, the CPU model, the load."""

from __future__ import annotations

import os
from pathlib import Path
import platform
import subprocess
import time

REPO = Path(__file__).resolve().parents[1]


def git_commit() -> str:
    """HEAD of the checkout, ``-dirty`` when tracked files differ; ``unknown`` outside git."""
    try:
        c = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO, capture_output=True,
                               text=True, timeout=10).stdout.strip()
        return c + ("-dirty" if dirty else "") if c else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def cpu_model() -> str:
    """The CPU's model name (/proc/cpuinfo), or what platform knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict:
    """Commit, CPU model, core count and the 1/5/15-minute load averages, now."""
    return {"commit": git_commit(), "cpu": cpu_model(), "cores": os.cpu_count(),
            "loadavg": [round(x, 2) for x in os.getloadavg()], "time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
