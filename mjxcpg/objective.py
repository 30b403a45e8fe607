"""What a search optimises: an evaluator built from a command's settings, and the objective.

The CLI, `compare` and `sweep` all build their evaluator here, so a walk's settings (backend,
horizon, model file, search space) are turned into an `Evaluator` in one place, and the model
file is checked (it loads, it is a NAO) before anything is simulated.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np

from mjxcpg.errors import UsageError


def backend_names() -> tuple[str, ...]:
    """The backends a command accepts: "auto" and every registered one."""
    from mjxcpg.evaluator import BACKENDS

    return ("auto", *BACKENDS)


def default_walk():
    """The default walk settings (`rollout.WalkConfig()`): horizon, control period, blend."""
    from mjxcpg.rollout import WalkConfig

    return WalkConfig()


def walk_config(horizon: int | None = None, cpg_start: str | None = None):
    """The walk settings: `horizon` control steps, the CPG's start (default: WalkConfig's)."""
    from mjxcpg.rollout import WalkConfig

    given = {"horizon": horizon, "cpg_start": cpg_start}
    try:
        return WalkConfig(**{k: v for k, v in given.items() if v is not None})
    except (TypeError, ValueError) as err:
        raise UsageError(str(err)) from None


def check_model(model_path: str | os.PathLike | None) -> dict[str, str]:
    """Load the model file once (raising robot.ModelError if it is no NAO); its identity."""
    from mjxcpg import constants
    from mjxcpg.robot import ModelError, load_model, model_identity

    try:
        load_model(model_path)
    except ModelError as err:
        text = str(err)
        if len(text) > 200 and "joints" in text:  # a whole missing-joint list: say how many
            missing = sum(f"'{j}'" in text for j in constants.DRIVEN_JOINTS)
            raise ModelError(
                f"{model_path} is not the NAO model: {missing} of the "
                f"{len(constants.DRIVEN_JOINTS)} joints the CPG needs are missing"
            ) from None
        raise
    return model_identity(model_path)


def make_evaluator(
    backend: str = "auto",
    horizon: int | None = None,
    model_path: str | os.PathLike | None = None,
    space=None,
    cpg_start: str | None = None,
):
    """The evaluator for a command's walk settings; bad settings raise before any walk."""
    from mjxcpg.evaluator import Evaluator
    from mjxcpg.space import SearchSpace

    if backend not in backend_names():
        raise UsageError(f"unknown backend {backend!r}; choose one of {backend_names()}")
    return Evaluator(
        space=space or SearchSpace.default(),
        backend=backend,
        cfg=walk_config(horizon, cpg_start),
        model_path=model_path,
    )


def make_objective(evaluator) -> Callable[[np.ndarray], dict[str, Any]]:
    """The search objective: unit-cube points -> walk results, parameters in physical units."""

    def objective(u):
        x = evaluator.space.from_unit(u)
        return {**evaluator(x).as_dict(), "params": x}

    objective.evaluator = evaluator  # the run records the walk settings it came from
    return objective
