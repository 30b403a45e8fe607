"""The MJX backend: `jit(vmap(...))` over the walks, the batch axis sharded over every device.

Batches are padded to a few bucket sizes so a GA generation (30), a BO batch (50) and BO's
initial design (300) reuse compiled programs. The horizon runs in chunks; after each chunk the
fallen robots' results are final and only the survivors are carried, re-bucketed, into the next
chunk, so the robots that fall in the first second (most random sets) cost next to nothing.
Padding rows are copies of real rows whose results are thrown away.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from mjxcpg import rollout
from mjxcpg.backends.base import Backend, bucket_size
from mjxcpg.cpg import CPGParams
from mjxcpg.devices import batch_sharding
from mjxcpg.rollout import WalkResult


def live_pad(live: np.ndarray, b: int) -> np.ndarray:
    """Rows `live` padded to length b with copies of the first."""
    return np.concatenate([live, np.repeat(live[:1], b - len(live))])


def _take(tree, rows: np.ndarray):
    """Rows of every leaf of a batched PyTree, on the host."""
    return jax.tree.map(lambda a: np.asarray(a)[rows], tree)


class MJXBackend(Backend):
    """MJX on every local device: buckets, sharding, survivor chunks."""

    name = "mjx"

    def __init__(self, model, cfg, buckets, chunk, nthread=0):
        super().__init__(model, cfg, buckets, chunk, nthread)
        ndev = jax.device_count()
        # every bucket must split evenly over the devices
        self.buckets = tuple(sorted({ndev * math.ceil(b / ndev) for b in self.buckets}))
        self.sharding = batch_sharding()
        self._mx = mjx.put_model(model)
        self._data0 = rollout.stand_data(model)
        mx, ctl, xy0, data0 = self._mx, self.ctl, jnp.asarray(self.xy0), self._data0

        def init(p):
            del p  # every walk starts from the same stand pose; p only sets the batch size
            return rollout.init(data0, cfg)

        # the state is born split over the devices as the parameters are (else XLA puts it on one)
        self._init = jax.jit(jax.vmap(init), out_shardings=self.sharding)
        self.runs = {}  # control steps per chunk -> jitted chunk program
        self._score = jax.jit(jax.vmap(lambda s: rollout.score(mx, s, xy0, ctl)))
        self._trajectory = None

    def _run(self, n_steps: int):
        """The jitted, vmapped chunk of n_steps control steps (the full chunk, or a remainder)."""
        if n_steps not in self.runs:
            mx, ctl, cfg, n_sub = self._mx, self.ctl, self.cfg, self.n_sub
            self.runs[n_steps] = jax.jit(
                jax.vmap(lambda p, s: rollout.run(mx, p, s, ctl, cfg, n_sub, n_steps))
            )
        return self.runs[n_steps]

    def _shard(self, tree):
        return jax.device_put(tree, self.sharding)

    def place(self, params: CPGParams):
        """A batch's parameters padded to its bucket and split over the devices."""
        n = len(params.kf)
        return self._shard(_take(params, live_pad(np.arange(n), bucket_size(n, self.buckets))))

    def init(self, params):
        """The walks of placed parameters at the stand pose (placed as the parameters are)."""
        return self._init(params)

    def walk(self, params: CPGParams) -> WalkResult:
        n = len(params.kf)
        out = WalkResult.empty(n)
        step = self.buckets[-1]
        for start in range(0, n, step):  # more than the largest bucket: in slices
            rows = np.arange(start, min(start + step, n))
            self._walk_slice(_take(params, rows), rows, out)
        return out

    def _walk_slice(self, params: CPGParams, rows: np.ndarray, out: WalkResult) -> None:
        live = np.arange(len(rows))  # candidate rows of the slice still walking
        b = bucket_size(len(live), self.buckets)
        p = self._shard(_take(params, live_pad(live, b)))
        state = self._init(p)
        done = 0
        while True:
            n = min(self.chunk, self.cfg.horizon - done)
            state = self._run(n)(p, state)
            done += n
            alive = np.asarray(state.alive)[: len(live)]
            finished = ~alive if done < self.cfg.horizon else np.ones_like(alive)
            if finished.any():
                out.put(rows[live[finished]], self._score(state), np.flatnonzero(finished))
            if done >= self.cfg.horizon or not alive.any():
                return
            # carry the survivors (padded with copies of one of them) into the smallest bucket
            keep = np.flatnonzero(alive)
            live = live[keep]
            b = bucket_size(len(live), self.buckets)
            p = self._shard(_take(params, live_pad(live, b)))
            state = self._shard(_take(state, live_pad(keep, b)))

    def trace(self, params: CPGParams) -> tuple[WalkResult, np.ndarray, np.ndarray]:
        """One walk in a single scan that keeps its trajectory."""
        if self._trajectory is None:
            mx, ctl, cfg, n_sub, data0 = self._mx, self.ctl, self.cfg, self.n_sub, self._data0
            xy0 = jnp.asarray(self.xy0)
            self._trajectory = jax.jit(
                lambda p: rollout.trajectory(mx, p, data0, ctl, cfg, n_sub, xy0)
            )
        res, qpos, target = self._trajectory(jax.tree.map(lambda a: np.asarray(a)[0], params))
        out = WalkResult.empty(1)
        out.put(0, res)
        return out, np.asarray(qpos), np.asarray(target)
