"""The experiment runner: one code path for seeding, workers, shards, resume and error rows."""

from benchmarks.runner.cache import RunLock, code_hash, shard_key  # noqa: F401
from benchmarks.runner.run import Experiment, RunReport, SetupFailure, error_rows, run  # noqa: F401
