"""Workloads the benchmark scripts share (imported from the scripts' own folder).

`walkers()` are the walking gaits kept in `tests/data/walkers.json`; `near_walkers` draws n
of them with Gaussian noise of `noise` x the parameter range, clipped to the space: gaits like
BO's late batches, some of which fall.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

WALKERS = Path(__file__).resolve().parent.parent / "tests" / "data" / "walkers.json"


def walkers() -> np.ndarray:
    """The walking gaits of tests/data/walkers.json, (k, 10) physical parameter sets."""
    return np.array([w["params"] for w in json.loads(WALKERS.read_text())["walkers"]])


def near_walkers(space, rng: np.random.Generator, n: int, noise: float = 0.01) -> np.ndarray:
    """n gaits drawn from `walkers()` with noise x (high - low) added, clipped to the space."""
    gaits = walkers()
    x = gaits[rng.integers(0, len(gaits), n)]
    x = x + noise * (space.high - space.low) * rng.normal(size=x.shape)
    return np.clip(x, space.low, space.high)
