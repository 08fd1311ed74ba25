"""Seeding rules, in one place: every random draw of a run derives from the run seed.

A stream is ``SeedSequence([run_seed, *key])`` where string key parts are mapped through CRC-32
(stable across processes and Python versions, unlike ``hash``). Results therefore depend only on
(run seed, scenario id, frame index, purpose), never on worker count or order.
"""

from __future__ import annotations

import zlib

import numpy as np

from core.errors import WheelsimError

#: Key of the per-scenario noise bank (a frame index can never reach it).
NOISE_BANK_KEY = 2**31
#: Key of a scene's own randomness (roughness) under the scenario's seed.
SCENE_KEY = 0xC0FFEE


def key_part(k: int | str) -> int:
    """A non-negative integer for one key part (strings through CRC-32)."""
    if isinstance(k, (bool, np.bool_)):
        raise WheelsimError(f"seed key: expected an int or str, got a bool {k!r}")
    if isinstance(k, (int, np.integer)):
        if k < 0:
            raise WheelsimError(f"seed key: expected a non-negative integer, got {k}")
        return int(k)
    if isinstance(k, str):
        return zlib.crc32(k.encode())
    raise WheelsimError(f"seed key: expected an int or str, got {type(k).__name__}")


def seed_sequence(run_seed: int, *key: int | str) -> np.random.SeedSequence:
    """``SeedSequence([run_seed, *key])`` with string parts through CRC-32."""
    return np.random.SeedSequence([key_part(run_seed)] + [key_part(k) for k in key])


def rng(run_seed: int, *key: int | str) -> np.random.Generator:
    """A Generator on :func:`seed_sequence`."""
    return np.random.default_rng(seed_sequence(run_seed, *key))


def frame_seed(run_seed: int, scenario_id: str, frame_index: int) -> np.random.SeedSequence:
    """Frame ``i`` of scenario ``s``: ``SeedSequence([run_seed, crc32(s), i])``."""
    return seed_sequence(run_seed, scenario_id, frame_index)


def noise_bank_seed(run_seed: int, scenario_id: str) -> np.random.SeedSequence:
    """The per-scenario noise bank: ``SeedSequence([run_seed, crc32(s), 2**31])``."""
    return seed_sequence(run_seed, scenario_id, NOISE_BANK_KEY)


def scene_seed(scenario_seed: int) -> np.random.SeedSequence:
    """A scene's own randomness (terrain roughness): ``SeedSequence([scenario seed, 0xC0FFEE])``."""
    return seed_sequence(scenario_seed, SCENE_KEY)
