"""wheelsim: benchmarks/perf."""
