"""wheelsim: benchmarks/commands."""
