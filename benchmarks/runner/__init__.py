"""The experiment runner: one code path for seeding, workers, shards, resume and error rows."""

from benchmarks.runner.cache import RunLock, code_hash, shard_key  # noqa: F401
from benchmarks.runner.run import Experiment, RunReport, run  # noqa: F401
from benchmarks.runner.tasks import SetupFailure, error_rows  # noqa: F401
