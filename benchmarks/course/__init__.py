"""Closed-loop course experiments: one episode (:func:`run_course_episode`) and Table 4 (seed paper 001)."""

from benchmarks.course.episode import run_course_episode  # noqa: F401
