"""The native backend: the same model, CPG code and reward on MuJoCo C through `mujoco.batch`.

All cores step the robots still standing; the CPG runs jitted and vmapped between the control
steps. It is the reference for correctness (float64) and the fast CPU path.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import mujoco.batch
import numpy as np

from mjxcpg import constants as C
from mjxcpg import cpg, reward, rollout
from mjxcpg.backends.base import CEILING_STEPS, Backend, bucket_size, median_time
from mjxcpg.cpg import CPGParams
from mjxcpg.rollout import WalkResult

# MuJoCo C resets a simulation whose qpos, qvel or qacc turns bad and counts a warning; a rise in
# these counters (mjtWarning BADQPOS, BADQVEL, BADQACC) is the backend's divergence signal.
_BAD_WARNINGS = np.array(
    [
        int(mujoco.mjtWarning.mjWARN_BADQPOS),
        int(mujoco.mjtWarning.mjWARN_BADQVEL),
        int(mujoco.mjtWarning.mjWARN_BADQACC),
    ]
)


# Batch sizes the jitted CPG step is padded to (each a compile of about a second).
_CPG_BUCKETS = (8, 32, 128, 512)


class NativeBackend(Backend):
    """MuJoCo C on all cores via `mujoco.batch`, fallen robots skipped one by one."""

    name = "native"

    def __init__(self, model, cfg, buckets, chunk, nthread=0):
        super().__init__(model, cfg, buckets, chunk, nthread)
        ctl = self.ctl
        self._control = jax.jit(
            jax.vmap(
                lambda p, s, h, t: rollout.control(p, s, h, t, ctl, cfg),
                in_axes=(0, 0, 0, None),
            )
        )
        self._chunks = {}  # control steps -> jitted open-loop CPG chunk
        self.rollout_chunks = False  # physics a chunk at a time in C, where the CPG is open loop

    def walk(self, params: CPGParams) -> WalkResult:
        return self._walk(params)

    def trace(self, params: CPGParams) -> tuple[WalkResult, np.ndarray, np.ndarray]:
        frames: list = []
        out = self._walk(params, record=frames)
        qpos = np.stack([f[0][0] for f in frames])
        target = np.stack([f[1][0] for f in frames])
        return out, qpos, target

    def _targets(self, k: int):
        """The jitted open-loop CPG for k control steps from step t: targets (k, b, nu)."""
        if k not in self._chunks:
            ctl, cfg = self.ctl, self.cfg

            def targets(p, s, t):
                def body(s, i):
                    hip = jnp.zeros((len(p.kf), 2), jnp.float32)
                    return jax.vmap(lambda p, s, h: rollout.control(p, s, h, t + i, ctl, cfg))(
                        p, s, hip
                    )

                return jax.lax.scan(body, s, jnp.arange(k, dtype=jnp.int32))

            self._chunks[k] = jax.jit(targets)
        return self._chunks[k]

    def ceiling(self, batch: int, repeats: int = 3) -> float:
        """`mujoco.batch` on all threads, every robot stepped, no controller between steps."""
        m = self.model
        sim = mujoco.batch.Batch(m, batch, nthread=self.nthread)

        def run():
            sim.reset(keyframe=m.key(C.STAND_KEYFRAME).id)
            sim.step(None, nstep=CEILING_STEPS)

        run()
        return batch * CEILING_STEPS / median_time(run, repeats)

    def perturbed(self, params, fields, qpos_noise=None) -> WalkResult:
        """`mujoco.batch` keeps per-walk model fields, so the N walks run as one batched call."""
        return self._walk(params, fields=fields, qpos_noise=qpos_noise)

    def _walk(
        self,
        params: CPGParams,
        record: list | None = None,
        fields: dict[str, np.ndarray] | None = None,
        qpos_noise: np.ndarray | None = None,
    ) -> WalkResult:
        """Walk on MuJoCo C; with `record`, append (qpos (n, nq), targets (n, 12)) per step.

        `fields` gives model fields per walk ({"geom_friction": (n, ngeom, 3), ...}) and
        `qpos_noise` (n, nq) is added to the stand pose: the robustness re-check's perturbations.
        """
        n = len(params.kf)
        # the CPG program compiles per padded size: a few buckets, larger batches as is
        b = bucket_size(n, _CPG_BUCKETS) if n <= _CPG_BUCKETS[-1] else n
        pad = np.concatenate([np.arange(n), np.zeros(b - n, int)])
        params = jax.tree.map(lambda a: np.asarray(a)[pad], params)
        cpg_state = jax.vmap(lambda _: cpg.init_state(self.cfg.cpg_start))(np.zeros(b))
        m = self.model
        sim = mujoco.batch.Batch(m, n, nthread=self.nthread)
        for name, values in (fields or {}).items():
            sim.expand(name)[...] = values
        if fields:
            sim.set_const()  # masses feed derived constants (subtree masses, inertias)
        sim.reset(keyframe=m.key(C.STAND_KEYFRAME).id)
        qpos = sim.bind("qpos")
        # outputs are copied out only for fields bound before the call that computes them
        site_xpos = sim.bind("site_xpos")
        sites = np.asarray(self.ctl.sole_sites)
        if qpos_noise is not None:
            qpos += qpos_noise
            sim.forward(stage=mujoco.mjtStage.mjSTAGE_POS)
            xy0 = reward.feet_midpoint(site_xpos, sites)
        else:
            xy0 = np.broadcast_to(self.xy0, (n, 2))
        w = _Walks(sim, n, self.n_sub)
        hip_adr = np.asarray(self.ctl.hip_pitch_qpos)
        open_loop = record is None and not np.any(params.k) and self.rollout_chunks
        t = 0
        while t < self.cfg.horizon and w.alive.any():
            if open_loop:  # the targets do not depend on the robot: a chunk of them at once
                k = min(self.chunk, self.cfg.horizon - t)
                cpg_state, target = self._targets(k)(params, cpg_state, np.int32(t))
                w.chunk(np.asarray(target)[:, :n])
                t += k
                continue
            hip = np.zeros((b, 2), np.float32)
            hip[:n] = w.qpos[:, hip_adr]
            cpg_state, target = self._control(params, cpg_state, hip, t)
            target = np.asarray(target)  # one device-to-host copy per control step
            w.step(np.flatnonzero(w.alive), target)
            if record is not None:
                record.append((w.qpos.copy(), target[:n][:, self.ctl.cpg_act]))
            t += 1
        alive, diverged, steps = w.alive, w.diverged, w.steps
        sim.forward(stage=mujoco.mjtStage.mjSTAGE_POS)
        xy = reward.feet_midpoint(site_xpos, sites)
        return rollout.result(xy, xy0, ~alive, diverged, steps)


class _Walks:
    """The walks of one `mujoco.batch` call in progress: alive, diverged, steps per walk."""

    def __init__(self, sim, n: int, n_sub: int):
        self.sim, self.n_sub = sim, n_sub
        self.qpos, self.qvel = sim.bind("qpos"), sim.bind("qvel")
        self.ctrl, self.state = sim.bind("ctrl"), sim.state
        self.warmstart = sim.bind("qacc_warmstart")
        self.alive = np.ones(n, bool)
        self.diverged = np.zeros(n, bool)
        self.steps = np.zeros(n, np.int32)
        self.bad = self._bad()

    def _bad(self) -> np.ndarray:
        return self.sim.warning[:, _BAD_WARNINGS, 1].sum(axis=1).copy()

    def step(self, ids: np.ndarray, target: np.ndarray) -> None:
        """One control step of walks `ids` with targets (n or more, nu)."""
        # MuJoCo C zeroes a non-finite control and carries on; MJX's state turns non-finite.
        # Either way the walk diverged: it ends here, before the bad control is applied.
        sane = np.isfinite(target[ids]).all(axis=1)
        if not sane.all():
            self.diverged[ids[~sane]] = True
            self.alive[ids[~sane]] = False
            ids = ids[sane]
        if len(ids) == 0:
            return
        self.ctrl[ids] = target[ids]
        saved = self.state[ids].copy()
        try:
            self.sim.step(ids, nstep=self.n_sub)
            failed = np.zeros(len(ids), bool)
        except mujoco.batch.SimulationError as err:  # these kept their pre-call state
            failed = np.isin(ids, err.ids)
        now_bad = self._bad()
        finite = reward.is_sane(self.qpos[ids], self.qvel[ids])
        ok = ~failed & finite & (now_bad[ids] == self.bad[ids])
        if not ok.all():  # restore the last finite state; the walk is over
            self.state[ids[~ok]] = saved[~ok]
            self.diverged[ids[~ok]] = True
            self.bad = now_bad
        self.steps[ids[ok]] += 1
        fallen = reward.is_fallen(self.qpos[ids, 0:3], self.qpos[ids, 3:7])
        self.alive[ids] = ok & ~fallen

    def chunk(self, target: np.ndarray) -> None:
        """k control steps of every live walk in one C rollout, targets (k, n, nu).

        A walk that falls inside the chunk keeps the state of its falling step (the rest of the
        chunk is thrown away); a walk with any sign of divergence replays the chunk step by step
        from its start, so both paths end every walk at the same step in the same state.
        """
        live = np.flatnonzero(self.alive)
        k, n_sub = len(target), self.n_sub
        # walks whose targets go non-finite replay step by step (MuJoCo would zero the control)
        nan = ~np.isfinite(target[:, live]).all(axis=(0, 2))
        ids = live[~nan]
        # a replay starts where the rollout did, the solver's warmstart included
        saved, warm = self.state[ids].copy(), self.warmstart[ids].copy()
        ctrl = np.repeat(target[:, ids].transpose(1, 0, 2), n_sub, axis=1)
        rec = None
        slow = np.ones(len(ids), bool)
        if len(ids):
            try:
                rec = self.sim.rollout(k * n_sub, control=ctrl, record=["qpos", "qvel"], ids=ids)
            except mujoco.batch.SimulationError:
                rec = None
        now_bad = self._bad()
        if rec is not None:
            q = rec["qpos"][:, n_sub - 1 :: n_sub]  # (m, k, nq) after each control step
            v = rec["qvel"][:, n_sub - 1 :: n_sub]
            slow = (now_bad[ids] != self.bad[ids]) | ~reward.is_sane(q, v).all(axis=1)
        if slow.any():
            self.state[ids[slow]] = saved[slow]
            self.warmstart[ids[slow]] = warm[slow]
            self.bad = now_bad
        fast = ids[~slow]
        if len(fast):
            q = q[~slow]
            fallen = reward.is_fallen(q[..., 0:3], q[..., 3:7])  # (m, k)
            fell = fallen.any(axis=1)
            first = np.where(fell, fallen.argmax(axis=1), k - 1)
            self.steps[fast] += (first + 1).astype(np.int32)
            self.alive[fast[fell]] = False
            self.qpos[fast[fell]] = q[fell, first[fell]]
        slow_ids = np.sort(np.concatenate([ids[slow], live[nan]]))
        full = np.zeros((len(self.alive), target.shape[2]), target.dtype)
        for j in range(k):  # the replay, step by step, of the walks that may have diverged
            now = slow_ids[self.alive[slow_ids]]
            if len(now) == 0:
                break
            full[now] = target[j, now]
            self.step(now, full)
