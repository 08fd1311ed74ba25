"""wheelsim: scenarios."""
