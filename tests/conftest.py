"""Shared fixtures. Environment first: these must be set before JAX or MuJoCo initialise."""

import os

# Two XLA host devices, as the CLI sets up on a 2-core machine, so sharding is exercised.
os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=2")
from mjxcpg.runtime import cache  # noqa: E402  (standard library only)
from mjxcpg.runtime.devices import use_offscreen_gl  # noqa: E402  (imports neither JAX nor MuJoCo)

# Compiled MJX programs persist between test runs, outside the repository, keyed to this machine.
cache.configure()

use_offscreen_gl()  # OSMesa where installed; otherwise the render tests skip with the reason

import numpy as np  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture(scope="session")
def model():
    """The NAO MjModel (read-only: tests that change it take a copy)."""
    from mjxcpg.model.robot import load_model

    return load_model()


@pytest.fixture(scope="session")
def space():
    """The report's 10-parameter space."""
    from mjxcpg.walk.space import SearchSpace

    return SearchSpace.default()


@pytest.fixture(scope="session")
def rng():
    """A fixed-seed generator (tests draw from it in a fixed order)."""
    return np.random.default_rng(0)
