"""Table 4's episodes as an experiment of the shared runner (``benchmarks.runner``).

One task = one closed-loop episode (:func:`benchmarks.course.episode.run_course_episode`) and one
row: the paper's course ``trials`` times (task ids ``<course>.t<k>``), then ``sweep`` randomised
variants (:func:`scenarios.course.randomise_course` with seed k, task ids ``<course>.r<k>``). The
runner caches each row in a shard keyed by the course (every field), the trial, the run seed, the
episode's parameters, the code (the runner's code hash, which covers ``benchmarks/course``) and the
environment, so an interrupted ``wheelsim table4`` resumes where it stopped and a finished one is
read back. An episode cut by ``max_wall_s`` is not a result: it is reported as a setup failure
(not persisted; retried by the next run).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from benchmarks.runner import SetupFailure
from scenarios.course import Course, course_by_id, randomise_course


@dataclass(frozen=True)
class CourseTask:
    """One episode: the course ``course_id`` (``variant`` None) or its randomised variant, trial index."""

    id: str
    course_id: str
    variant: int | None
    trial: int

    @property
    def kind(self) -> str:
        return "trial" if self.variant is None else "sweep"

    def course(self) -> Course:
        base = course_by_id(self.course_id)
        return base if self.variant is None else randomise_course(base, self.variant)


def course_tasks(course_id: str, trials: int, sweep: int) -> tuple[CourseTask, ...]:
    """The trials of the course, then the sweep's variants (trial index 1000 + k for variant k)."""
    ts = [CourseTask(f"{course_id}.t{k}", course_id, None, k) for k in range(trials)]
    ts += [CourseTask(f"{course_id}.r{k}", course_id, k, 1000 + k) for k in range(sweep)]
    return tuple(ts)


#: Columns of the episode row that are wall-clock measurements (differ between runs of the same code).
TIMING_COLUMNS = ("wall_s", "env_wall_s", "realtime_factor", "proc_ms_mean", "proc_ms_p95", "ramp_ms_mean",
                  "plan_ms_mean", "plan_ms_max", "response_compute_ms", "response_total_ms",
                  "detect_cmd_compute_ms", "detect_cmd_total_ms")


@dataclass(frozen=True)
class CourseExperiment:
    """Table 4 and its randomised sweep for :func:`benchmarks.runner.run` (picklable)."""

    course_tasks: tuple[CourseTask, ...]
    run_seed: int = 0
    max_wall_s: float | None = None
    name: str = "table4"

    def tasks(self) -> tuple[CourseTask, ...]:
        return self.course_tasks

    def n_rows(self, t: CourseTask) -> int:
        return 1

    def key_payload(self, t: CourseTask) -> dict:
        return {"experiment": self.name, "course": t.course().model_dump(mode="json"), "trial": t.trial}

    def task_columns(self, t: CourseTask) -> dict:
        return {"task_kind": t.kind}

    def run_task(self, t: CourseTask, sinks=(), key: str = "") -> list[dict]:
        from benchmarks.course.episode import run_course_episode

        try:
            course = t.course()
        except Exception as exc:  # noqa: BLE001 - a catalogue problem is not a result
            raise SetupFailure(f"{t.id}: course: {type(exc).__name__}: {exc}") from exc
        row = run_course_episode(course, self.run_seed, t.trial, max_wall_s=self.max_wall_s)
        if row["end"] == "wall_limit":
            raise SetupFailure(f"{t.id}: cut by --max-wall-s {self.max_wall_s} after {row['sim_s']:.1f} s sim "
                               f"({row['wall_s']:.0f} s wall); not a result")
        row = {k: (float(v) if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
        return [{"scenario_id": t.id, "frame_index": 0, "outcome": row["end"], **row}]
