"""wheelsim: perception."""
