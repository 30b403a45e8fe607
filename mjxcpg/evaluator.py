"""The batch evaluator: N parameter sets in, N walks' results out.

This is the one place batching is added. `rollout.py` walks one candidate; here

- MJX backend: `jit(vmap(...))` over the candidates, the batch axis sharded over every local
  device. Batches are padded to a few bucket sizes so a GA generation (30), a BO batch (50) and
  BO's initial design (300) reuse compiled programs. The horizon runs in chunks; after each chunk
  the fallen robots' results are final and only the survivors are carried, re-bucketed, into the
  next chunk, so the robots that fall in the first second (most random sets) cost next to nothing.
- native backend: the same model, CPG code and reward on MuJoCo C through `mujoco.batch`, on all
  cores, stepping only the robots still standing. It is the reference for correctness and a fast
  CPU path.

Each candidate's walk is independent of the others in its batch: padding rows are copies of real
rows whose results are thrown away, and a candidate's result is the same alone or in a crowd.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import mujoco.batch
import numpy as np
from mujoco import mjx

from mjxcpg import constants as C
from mjxcpg import cpg, reward, rollout
from mjxcpg.devices import batch_sharding
from mjxcpg.robot import load_model
from mjxcpg.space import SearchSpace

BACKENDS = ("mjx", "native")


def auto_backend() -> str:
    """native on a CPU-only host, mjx where JAX has an accelerator.

    On the 2-core development CPU MuJoCo C steps this model several times faster than MJX
    (see the README's benchmark table), and it skips fallen robots one by one; MJX wins where
    thousands of walks run at once on a GPU.
    """
    return "native" if jax.default_backend() == "cpu" else "mjx"


# Bucket sizes: each costs one MJX compile (10-20 s on a 2-core CPU) per program, then is cached.
# Factors of 4 keep the count small; padding wastes at most 3/4 of a bucket, and that only while
# the bucket's robots are standing.
DEFAULT_BUCKETS = (8, 32, 128, 512)
DEFAULT_CHUNK = 50  # control steps per chunk (0.5 s): survivors are re-bucketed this often

# The native backend's divergence signal: MuJoCo C resets a simulation whose qpos, qvel or qacc
# turns bad and counts a warning; mjtWarning indices BADQPOS, BADQVEL, BADQACC.
_BAD_WARNINGS = np.array(
    [
        int(mujoco.mjtWarning.mjWARN_BADQPOS),
        int(mujoco.mjtWarning.mjWARN_BADQVEL),
        int(mujoco.mjtWarning.mjWARN_BADQACC),
    ]
)


@dataclass
class Trace:
    """One walk step by step: qpos (T+1, nq) from the stand pose, CPG targets (T, 12)."""

    params: np.ndarray
    qpos: np.ndarray
    targets: np.ndarray
    control_dt: float
    result: dict

    @property
    def time(self) -> np.ndarray:
        """Time of each qpos row, seconds."""
        return np.arange(len(self.qpos)) * self.control_dt


@dataclass
class Results:
    """Per-candidate results, NumPy arrays of shape (N,)."""

    reward: np.ndarray
    fell: np.ndarray
    diverged: np.ndarray
    steps: np.ndarray
    dx: np.ndarray
    dy: np.ndarray

    def as_dict(self) -> dict[str, np.ndarray]:
        """Fields by name (the search loop records every one)."""
        return {f: getattr(self, f) for f in rollout.FIELDS}

    def __len__(self) -> int:
        return len(self.reward)

    @classmethod
    def empty(cls, n: int) -> Results:
        """Results with every field allocated and zeroed (filled in as walks finish)."""
        return cls(
            reward=np.zeros(n, np.float64),
            fell=np.zeros(n, bool),
            diverged=np.zeros(n, bool),
            steps=np.zeros(n, np.int32),
            dx=np.zeros(n, np.float64),
            dy=np.zeros(n, np.float64),
        )

    def put(self, rows: np.ndarray, res: rollout.WalkResult, sel: np.ndarray) -> None:
        """Write result rows `sel` of a (bucket,) WalkResult into candidate rows `rows`."""
        for f in rollout.FIELDS:
            getattr(self, f)[rows] = np.asarray(getattr(res, f))[sel]


def live_pad(live: np.ndarray, b: int) -> np.ndarray:
    """Rows `live` padded to length b with copies of the first."""
    return np.concatenate([live, np.repeat(live[:1], b - len(live))])


def _take(tree, rows: np.ndarray):
    """Rows of every leaf of a batched PyTree, on the host."""
    return jax.tree.map(lambda a: np.asarray(a)[rows], tree)


def bucket_size(n: int, buckets: Sequence[int]) -> int:
    """The smallest bucket holding n (the largest when none does)."""
    for b in buckets:
        if n <= b:
            return b
    return buckets[-1]


@dataclass
class Evaluator:
    """Evaluates (N, space.dim) physical parameter sets; call it, get Results."""

    space: SearchSpace = field(default_factory=SearchSpace.default)
    backend: str = "auto"  # "mjx", "native", or "auto" (see auto_backend)
    cfg: rollout.WalkConfig = field(default_factory=rollout.WalkConfig)
    model: mujoco.MjModel | None = None  # an MjModel, or None to load `model_path`
    model_path: str | Path | None = None  # the MJCF file; None: the packaged NAO model
    buckets: Sequence[int] = DEFAULT_BUCKETS
    chunk: int = DEFAULT_CHUNK
    nthread: int = 0  # native backend: 0 = all cores

    def __post_init__(self):
        if self.backend == "auto":
            self.backend = auto_backend()
        if self.backend not in BACKENDS:
            raise ValueError(f"unknown backend {self.backend!r}; choose one of {BACKENDS}")
        if self.chunk < 1:
            raise ValueError(f"chunk must be at least 1 control step, got {self.chunk}")
        if self.model is None:
            self.model = load_model(self.model_path)
        self.n_sub = rollout.substeps(self.model, self.cfg)
        self.ctl = rollout.Controls.build(self.model)
        self.xy0 = rollout.start_xy(self.model)
        if self.backend == "mjx":
            self._setup_mjx()
        else:
            self._control = jax.jit(
                jax.vmap(
                    lambda p, s, h, t: rollout.control(p, s, h, t, self.ctl, self.cfg),
                    in_axes=(0, 0, 0, None),
                )
            )

    # ----------------------------------------------------------------- public
    def __call__(self, params: np.ndarray) -> Results:
        """Walk every row of `params` (N, dim) or (dim,); invalid rows raise ValueError."""
        x = np.asarray(params, dtype=np.float64)
        x = x[None] if x.ndim == 1 else x
        self.space.validate(x)
        if len(x) == 0:
            raise ValueError("no parameter sets to evaluate (got an empty batch)")
        out = Results.empty(len(x))
        if self.backend == "native":  # mujoco.batch takes any number of walks at once
            self._walk_native(x, np.arange(len(x)), out)
            return out
        step = self.buckets[-1]
        for start in range(0, len(x), step):  # more than the largest bucket: in slices
            rows = np.arange(start, min(start + step, len(x)))
            self._walk_mjx(x[rows], rows, out)
        return out

    def trace(self, params: np.ndarray) -> Trace:
        """One walk with its trajectory (for plots, gait checks, rendering and export)."""
        x = self.space.validate(np.asarray(params, np.float64).reshape(1, -1))
        out = Results.empty(1)
        frames: list = []
        if self.backend == "mjx":
            qpos, target = self._trace_mjx(x, out)
        else:
            self._walk_native(x, np.arange(1), out, record=frames)
            qpos = np.stack([f[0][0] for f in frames])
            target = np.stack([f[1][0] for f in frames])
        qpos0 = self.model.key(C.STAND_KEYFRAME).qpos[None]
        return Trace(
            params=x[0],
            qpos=np.concatenate([qpos0, qpos[: out.steps[0]]]),
            targets=target[: out.steps[0]],
            control_dt=self.cfg.control_dt,
            result={f: v[0].item() for f, v in out.as_dict().items()},
        )

    def perturbed(
        self,
        params: np.ndarray,
        fields: dict[str, np.ndarray],
        qpos_noise: np.ndarray | None = None,
    ) -> Results:
        """Walk each row of params on its own perturbed model, in one batch (native backend).

        fields: MjModel field name -> per-row values (N, ...); qpos_noise: (N, nq) added to the
        stand pose. `mujoco.batch` keeps the per-walk model fields, so the N walks still run as
        one batched call on all cores.
        """
        if self.backend != "native":
            raise ValueError("perturbed models run on the native backend (backend='native')")
        x = self.space.validate(np.asarray(params, np.float64))
        for name, v in fields.items():
            if len(v) != len(x):
                raise ValueError(f"field {name} has {len(v)} rows for {len(x)} parameter sets")
        out = Results.empty(len(x))
        self._walk_native(x, np.arange(len(x)), out, fields=fields, qpos_noise=qpos_noise)
        return out

    # -------------------------------------------------------------------- MJX
    def _setup_mjx(self):
        ndev = jax.device_count()
        # every bucket must split evenly over the devices
        self.buckets = tuple(sorted({ndev * math.ceil(b / ndev) for b in self.buckets}))
        self._sharding = batch_sharding()
        self._mx = mjx.put_model(self.model)
        self._data0 = rollout.stand_data(self.model)
        mx, ctl, xy0 = self._mx, self.ctl, jnp.asarray(self.xy0)
        data0 = self._data0

        def init(p):
            del p  # every walk starts from the same stand pose; p only sets the batch size
            return rollout.init(data0, self.cfg)

        self._init = jax.jit(jax.vmap(init))
        self._runs = {}  # control steps per chunk -> jitted chunk program
        self._score = jax.jit(jax.vmap(lambda s: rollout.score(mx, s, xy0, ctl)))

    def _run(self, n_steps: int):
        """The jitted, vmapped chunk of n_steps control steps (the full chunk, or a remainder)."""
        if n_steps not in self._runs:
            mx, ctl, cfg, n_sub = self._mx, self.ctl, self.cfg, self.n_sub
            self._runs[n_steps] = jax.jit(
                jax.vmap(lambda p, s: rollout.run(mx, p, s, ctl, cfg, n_sub, n_steps))
            )
        return self._runs[n_steps]

    def _trace_mjx(self, x: np.ndarray, out: Results) -> tuple[np.ndarray, np.ndarray]:
        """One walk in a single scan that keeps its trajectory; its result goes into out[0]."""
        if not hasattr(self, "_trajectory"):
            mx, ctl, cfg, n_sub, data0 = self._mx, self.ctl, self.cfg, self.n_sub, self._data0
            xy0 = jnp.asarray(self.xy0)
            self._trajectory = jax.jit(
                lambda p: rollout.trajectory(mx, p, data0, ctl, cfg, n_sub, xy0)
            )
        params = jax.tree.map(lambda a: np.asarray(a)[0], self.space.cpg_params(x))
        result, qpos, target = self._trajectory(params)
        out.put(np.arange(1), jax.tree.map(lambda a: np.asarray(a)[None], result), np.arange(1))
        return np.asarray(qpos), np.asarray(target)

    def _shard(self, tree):
        return jax.device_put(tree, self._sharding)

    def _walk_mjx(self, x: np.ndarray, rows: np.ndarray, out: Results) -> None:
        params = jax.tree.map(np.asarray, self.space.cpg_params(x))
        live = np.arange(len(x))  # candidate rows of x still walking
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

    # ----------------------------------------------------------------- native
    def _walk_native(
        self,
        x: np.ndarray,
        rows: np.ndarray,
        out: Results,
        record: list | None = None,
        fields: dict[str, np.ndarray] | None = None,
        qpos_noise: np.ndarray | None = None,
    ) -> None:
        """Walk x on MuJoCo C; with `record`, append (qpos (n, nq), targets (n, 12)) per step.

        `fields` gives model fields per walk ({"geom_friction": (n, ngeom, 3), ...}) and
        `qpos_noise` (n, nq) is added to the stand pose: the robustness re-check's perturbations.
        """
        n = len(x)
        # the CPG program compiles per padded size: buckets as for MJX, larger batches as is
        b = bucket_size(n, self.buckets) if n <= self.buckets[-1] else n
        pad = np.concatenate([np.arange(n), np.zeros(b - n, int)])
        params = jax.tree.map(lambda a: np.asarray(a)[pad], self.space.cpg_params(x))
        cpg_state = jax.vmap(lambda _: cpg.init_state(self.cfg.cpg_start))(np.zeros(b))
        m = self.model
        sim = mujoco.batch.Batch(m, n, nthread=self.nthread)
        for name, values in (fields or {}).items():
            sim.expand(name)[...] = values
        if fields:
            sim.set_const()  # masses feed derived constants (subtree masses, inertias)
        sim.reset(keyframe=m.key(C.STAND_KEYFRAME).id)
        qpos, qvel, ctrl, state = sim.bind("qpos"), sim.bind("qvel"), sim.bind("ctrl"), sim.state
        # outputs are copied out only for fields bound before the call that computes them
        site_xpos = sim.bind("site_xpos")
        sites = np.asarray(self.ctl.sole_sites)
        if qpos_noise is not None:
            qpos += qpos_noise
            sim.forward(stage=mujoco.mjtStage.mjSTAGE_POS)
            xy0 = site_xpos[:, sites, :2].mean(axis=1)
        else:
            xy0 = np.broadcast_to(self.xy0, (n, 2))
        hip_adr = np.asarray(self.ctl.hip_pitch_qpos)
        alive = np.ones(n, bool)
        diverged = np.zeros(n, bool)
        steps = np.zeros(n, np.int32)
        bad = sim.warning[:, _BAD_WARNINGS, 1].sum(axis=1).copy()
        for t in range(self.cfg.horizon):
            ids = np.flatnonzero(alive)
            if len(ids) == 0:
                break
            hip = np.zeros((b, 2), np.float32)
            hip[:n] = qpos[:, hip_adr]
            cpg_state, target = self._control(params, cpg_state, hip, t)
            target = np.asarray(target)  # one device-to-host copy per control step
            ctrl[ids] = target[ids]
            saved = state[ids].copy()
            try:
                sim.step(ids, nstep=self.n_sub)
                failed = np.zeros(len(ids), bool)
            except mujoco.batch.SimulationError as err:  # these kept their pre-call state
                failed = np.isin(ids, err.ids)
            now_bad = sim.warning[:, _BAD_WARNINGS, 1].sum(axis=1)
            finite = reward.is_sane(qpos[ids], qvel[ids])
            ok = ~failed & finite & (now_bad[ids] == bad[ids])
            if not ok.all():  # restore the last finite state; the walk is over
                state[ids[~ok]] = saved[~ok]
                diverged[ids[~ok]] = True
                bad = now_bad.copy()
            steps[ids[ok]] += 1
            if record is not None:
                record.append((qpos.copy(), target[:n][:, self.ctl.cpg_act]))
            fallen = reward.is_fallen(qpos[ids, 0:3], qpos[ids, 3:7])
            alive[ids] = ok & ~fallen
        sim.forward(stage=mujoco.mjtStage.mjSTAGE_POS)
        xy = site_xpos[:, sites, :2].mean(axis=1)
        dx, dy = xy[:, 0] - xy0[:, 0], xy[:, 1] - xy0[:, 1]
        fell = ~alive
        out.reward[rows] = reward.reward(dx, dy, fell.astype(np.float64))
        out.fell[rows] = fell
        out.diverged[rows] = diverged
        out.steps[rows] = steps
        out.dx[rows] = dx
        out.dy[rows] = dy
