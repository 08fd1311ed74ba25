"""wheelsim: sim."""
