"""Table 4 through the shared runner: tasks, caching / resume, the sweep's summary (episodes faked)."""

import math

import pandas as pd

import benchmarks.course.episode as episode
from benchmarks.course.experiment import CourseExperiment, course_tasks
from benchmarks.course.table4 import run_table4, sweep_summary


def _fake_episode(calls):
    def run(course, run_seed, trial, max_wall_s=None, **kw):
        calls.append(course.id)
        hit = {1001: "mover0_leg-1", 1002: "mover1_chassis"}.get(trial, "")
        kind = {1001: "human", 1002: "two_wheel_robot"}.get(trial, "")
        return {"course": course.id, "trial": trial, "run_seed": run_seed, "success": not hit,
                "end": "collision" if hit else "goal", "course_time_s": 20.0 + trial % 7, "collisions": int(bool(hit)),
                "collision_with": hit, "collision_kind": kind, "min_clearance_m": 0.0 if hit else 0.3,
                "path_length_m": 18.0, "shortest_m": 17.0, "spl": 0.0 if hit else 17 / 18, "stops": 1,
                "response_s": 0.1, "response_compute_ms": 5.0, "response_total_ms": 105.0, "n_response_events": 1,
                "n_entries_unanswered": 0, "detect_cmd_sim_ms": 30.0, "detect_cmd_compute_ms": 10.0,
                "detect_cmd_total_ms": 40.0, "n_detect_events": 2, "detect_front_m_median": 0.8,
                "detect_clear_m_median": 0.5,
                "proc_ms_mean": 3.0, "proc_ms_p95": 5.0, "ramp_ms_mean": 20.0, "plan_ms_mean": 50.0,
                "plan_ms_max": 90.0, "replans": 10, "sim_s": 20.0, "wall_s": 80.0, "env_wall_s": 60.0,
                "realtime_factor": 0.25, "stair_steps_total": 0, "stair_steps_climbed": math.nan,
                "lighting": course.lighting}
    return run


def test_tasks_ids_and_variants():
    ts = course_tasks("fig16", 3, 2)
    assert [t.id for t in ts] == ["fig16.t0", "fig16.t1", "fig16.t2", "fig16.r0", "fig16.r1"]
    assert ts[3].course().id == "fig16.r0" and ts[0].course().id == "fig16"
    exp = CourseExperiment(ts)
    assert exp.key_payload(ts[3]) != exp.key_payload(ts[4]) and exp.n_rows(ts[0]) == 1


def test_table4_runs_once_then_reads_the_cache(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(episode, "run_course_episode", _fake_episode(calls))
    res = run_table4(tmp_path, "fig16", 2, 0, 3, None, progress=False)
    assert len(calls) == 5
    sm = res["summary"]
    assert sm["trials"] == 2 and sm["success"] == 2 and sm["collisions"] == 0
    assert sm["sweep"]["n"] == 3 and sm["sweep"]["success"] == 1
    assert sm["sweep"]["collisions_people"] == 1 and sm["sweep"]["collisions_robot"] == 1
    md = res["markdown"].read_text()
    assert "with people 1" in md and "180 s" in md
    assert "detection-to-command" in md and "| 40.0 (4 events" in md and sm["detect_events"] == 4
    run_table4(tmp_path, "fig16", 2, 0, 4, None, progress=False)  # resume: only the new variant runs
    assert calls[5:] == ["fig16.r3"]
    assert len(pd.read_csv(tmp_path / "episodes.csv")) == 6


def test_sweep_summary_counts_kinds():
    df = pd.DataFrame({"success": [True, False, False], "collisions": [0, 1, 1], "end": ["goal", "collision"] * 1 + ["time_limit"],
                       "collision_kind": ["", "human", "stairs"], "spl": [0.9, 0, 0],
                       "n_response_events": [1, 0, 2], "response_total_ms": [100.0, math.nan, 80.0],
                       "realtime_factor": [0.2, 0.3, 0.4]})
    sm = sweep_summary(df)
    assert (sm["collisions_people"], sm["collisions_static"], sm["collisions_robot"]) == (1, 1, 0)
    assert sm["response_events"] == 3 and sm["response_total_ms_mean"] == 90.0


def test_stair_section_is_the_isolated_climb_and_says_so():
    from benchmarks.commands.table4 import _isolated_climb
    from scenarios.course import course_by_id

    lines = _isolated_climb(course_by_id("fig16").stairs)
    text = "\n".join(lines)
    assert "not in the loop" in lines[0] and "up 3/3 steps" in text and "back on the floor beyond the block" in text
