"""Evaluation per experiment (nuScenes-style split: config, match, metrics), one sub-package each."""
