"""wheelsim: benchmarks."""
