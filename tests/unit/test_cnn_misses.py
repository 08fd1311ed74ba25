"""The error analysis's miss causes on hand-made predictions (benchmarks.cnn.misses)."""

from __future__ import annotations

import math

from benchmarks.cnn.misses import breakdown, false_alarms, object_causes


def _lab(frame, cls, box, px=500.0):
    return {"frame": frame, "cls": cls, "box": box, "visible_px": px, "occlusion": math.nan, "truncated": False,
            "distance_m": 1.5, "robot": "wheelchair", "lighting": "bright_indoor"}


def test_each_cause_once():
    labels = [_lab(0, 0, (10, 10, 30, 30)),   # hit
              _lab(0, 1, (50, 10, 70, 30)),   # wrong class (predicted 4)
              _lab(1, 2, (10, 10, 30, 50)),   # localisation: the box is 2.25x as tall
              _lab(1, 3, (60, 60, 80, 80)),   # only a low-score box
              _lab(2, 4, (5, 5, 15, 15), 40.0),  # nothing
              _lab(3, 5, (10, 10, 40, 40)),   # matched
              _lab(3, 5, (12, 12, 41, 41))]   # the same box overlaps it but is taken
    preds = [[(0, 0.9, (10, 10, 30, 30)), (4, 0.8, (50, 10, 70, 31))],
             [(2, 0.7, (10, 10, 30, 100))],
             [],
             [(5, 0.9, (11, 11, 40, 40))]]
    low = [p + [] for p in preds]
    low[1] = low[1] + [(3, 0.1, (60, 60, 80, 80))]
    recs = object_causes(preds, low, labels, 4)
    assert [r["cause"] for r in recs] == ["hit", "wrong_class", "loc", "low_score", "no_box", "hit", "taken"]
    assert recs[1]["confused_with"] == 4 and recs[2]["loc_same_class"] and recs[3]["low_same_class"]
    assert abs(recs[2]["area_ratio"] - 2.25) < 1e-9
    b = breakdown(recs, labels, ("box", "shoe", "human", "stairs", "robot", "wall"))
    assert b["shoe"]["confused_with"] == {"robot": 1} and b["wall"]["causes"] == {"hit": 1, "taken": 1}
    assert b["robot"]["by_size"] == {"24-100 px": {"no_box": 1}}


def test_false_alarms_split():
    labels = [_lab(0, 0, (10, 10, 30, 30))]
    preds = [[(0, 0.9, (10, 10, 30, 30)), (0, 0.5, (12, 12, 32, 32)), (1, 0.4, (100, 80, 120, 100))]]
    assert false_alarms(preds, labels, 1) == {"duplicate": 1, "background": 1}
