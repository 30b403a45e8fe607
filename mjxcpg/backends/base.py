"""What every backend shares: the model's controller constants and the one walk entry point."""

from __future__ import annotations

import time
from collections.abc import Sequence

import mujoco
import numpy as np

from mjxcpg.walk import rollout
from mjxcpg.walk.cpg import CPGParams
from mjxcpg.walk.rollout import WalkResult


def bucket_size(n: int, buckets: Sequence[int]) -> int:
    """The smallest bucket holding n (the largest when none does)."""
    for b in buckets:
        if n <= b:
            return b
    return buckets[-1]


# Physics steps per bare-step measurement: long enough to swamp the call's dispatch
# (docs/measurements.md).
CEILING_STEPS = 100


def median_time(fn, repeats: int) -> float:
    """Median wall time of `repeats` calls of fn, seconds."""
    times = []
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


class Backend:
    """Walks batches of CPG parameter sets on one model; subclasses supply the physics."""

    name = "base"

    def __init__(
        self,
        model: mujoco.MjModel,
        cfg: rollout.WalkConfig,
        buckets: Sequence[int] | None,
        chunk: int,
        nthread: int = 0,
    ):
        if chunk < 1:
            raise ValueError(f"chunk must be at least 1 control step, got {chunk}")
        self.model = model
        self.cfg = cfg
        self.buckets = tuple(buckets or ())
        self.chunk = chunk
        self.nthread = nthread
        self.n_sub = rollout.substeps(model, cfg)
        self.ctl = rollout.Controls.build(model)
        self.xy0 = rollout.start_xy(model)

    def walk(self, params: CPGParams) -> WalkResult:
        """Walk a batch: params with leaves (N, ...) on the host; host results (N,)."""
        raise NotImplementedError

    def trace(self, params: CPGParams) -> tuple[WalkResult, np.ndarray, np.ndarray]:
        """One walk (leaves (1, ...)): its result (1,), qpos (horizon, nq) after each control
        step and the CPG targets (horizon, 12); rows past the result's steps are unused."""
        raise NotImplementedError

    def prepare(self, sizes: Sequence[int]) -> None:
        """Compile, ahead of time, every program that walks of these batch sizes will run."""

    def runs_at(self, n: int) -> int:
        """The batch size the physics really steps for a call of n walks."""
        return n

    def ceiling(self, batch: int, repeats: int = 3, states: dict | None = None) -> float:
        """Physics steps/s of the bare engine stepping `batch` robots, controls held.

        From the stand pose, or from `states` (a dict of qpos, qvel, act and ctrl rows, reused
        round-robin: `bench.walking_states`), the states walks really pass through: a walking
        robot's step costs MJX more than a standing one's (docs/speed.md), so only that ceiling
        says what share of the engine a rollout keeps.
        """
        raise NotImplementedError

    def perturbed(
        self,
        params: CPGParams,
        fields: dict[str, np.ndarray],
        qpos_noise: np.ndarray | None = None,
    ) -> WalkResult:
        """Walk each row on its own perturbed model (model field -> (N, ...) values)."""
        raise ValueError(
            f"perturbed models run on the native backend (backend='native'), not {self.name!r}"
        )
