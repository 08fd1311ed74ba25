"""Response-time events of the closed loop (Table 4's "response from detecting an obstacle to starting
the avoidance", seed paper 001: about 60 ms).

Two figures, both per event, both from the loop's own clock (sim time) plus the measured compute
latency (wall clock) of the deciding control step:

* **entry response** (the issue's definition): an event opens when, while the chair follows its
  plan, the true distance from the footprint's front to the nearest obstacle or mover outline in
  the corridor ahead (``truth_gaps``' front gap) falls to the 360 mm stop range; it closes at the
  first avoidance command (stop, wait, yield or evade: ``Command.avoidance_started``) with
  ``sim delay = t_command - t_entry`` and the compute latency of that step. An entry that closes
  without any avoidance command (the front gap opened again by more than ``reset_m``) is counted
  as *unanswered*. A chair that stops *before* the obstacle reaches 360 mm (the costmap monitor
  and the tracker see farther than the laser rule) produces no entry event at all;
* **detection-to-command** (every avoidance command, whatever triggered it): sim time from the
  capture of the sensor frame the triggering decision used (laser frame for a laser stop-rule stop,
  depth frame for a yield or evasion decided on tracked movers, the newer of the two for a
  costmap-monitor stop) to the command, plus the compute latency of that control step
  (perception, costmap, planning, follower). The true front gap and clearance at the command
  say how far the obstacle was when the chair reacted.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np


@dataclass
class ResponseLog:
    """Collects the events of one episode (see the module docstring); ``row()`` gives the columns."""

    range_m: float = 0.36
    reset_m: float = 0.10
    _entry: float | None = None
    entry_s: list = field(default_factory=list)
    entry_ms: list = field(default_factory=list)
    unanswered: int = 0
    detect_s: list = field(default_factory=list)
    detect_ms: list = field(default_factory=list)
    detect_front_m: list = field(default_factory=list)
    detect_clear_m: list = field(default_factory=list)

    def observe(self, t: float, front_m: float, following: bool) -> None:
        """True front gap ``front_m`` at sim time ``t`` before the command; opens an entry event."""
        if front_m <= self.range_m and self._entry is None and following:
            self._entry = t

    def command(self, t: float, started: bool, decision_ms: float, frame_t: float, front_m: float,
                clear_m: float) -> None:
        """The command of sim time ``t``: ``started`` = it began an avoidance; ``frame_t`` = capture
        time of the sensor frame that decision used; ``front_m``, ``clear_m`` = true gaps now."""
        if started:
            self.detect_s.append(t - frame_t)
            self.detect_ms.append(decision_ms)
            self.detect_front_m.append(front_m)
            self.detect_clear_m.append(clear_m)
            if self._entry is not None:
                self.entry_s.append(t - self._entry)
                self.entry_ms.append(decision_ms)
            self._entry = None
        if self._entry is not None and front_m > self.range_m + self.reset_m:
            self.unanswered += 1
            self._entry = None

    def row(self) -> dict:
        def mean(v):
            return float(np.mean(v)) if v else math.nan

        return {"response_s": mean(self.entry_s), "response_compute_ms": mean(self.entry_ms),
                "response_total_ms": 1e3 * mean(self.entry_s) + mean(self.entry_ms) if self.entry_s else math.nan,
                "n_response_events": len(self.entry_s), "n_entries_unanswered": int(self.unanswered),
                "detect_cmd_sim_ms": 1e3 * mean(self.detect_s), "detect_cmd_compute_ms": mean(self.detect_ms),
                "detect_cmd_total_ms": 1e3 * mean(self.detect_s) + mean(self.detect_ms) if self.detect_s else math.nan,
                "n_detect_events": len(self.detect_s),
                "detect_front_m_median": float(np.median(self.detect_front_m)) if self.detect_front_m else math.nan,
                "detect_clear_m_median": float(np.median(self.detect_clear_m)) if self.detect_clear_m else math.nan}
