"""The rollout and the batch evaluator: exact reward, batching invariance, falls, divergence,
MJX against MuJoCo C, and no recompiles within a bucket. Horizons are short to stay fast."""

import subprocess
import sys

import jax
import numpy as np
import pytest

from mjxcpg.backends.native import OPEN_LOOP_BLOCK
from mjxcpg.evaluator import Evaluator, bucket_size
from mjxcpg.model.robot import load_model
from mjxcpg.walk import reward
from mjxcpg.walk.rollout import WalkConfig
from mjxcpg.walk.space import SearchSpace

SHORT = WalkConfig(horizon=60, ramp_steps=20)
BUCKETS = (4, 16)  # small buckets keep compiles cheap; multiples of the 2 test devices


@pytest.fixture(scope="module")
def mjx_short(space):
    return Evaluator(space=space, backend="mjx", cfg=SHORT, buckets=BUCKETS, chunk=20)


@pytest.fixture(scope="module")
def native_short(space):
    return Evaluator(space=space, backend="native", cfg=SHORT, buckets=BUCKETS, chunk=20)


@pytest.fixture(scope="module")
def params(space):
    return space.sample(np.random.default_rng(42), 6)


def test_reward_on_a_constructed_case():
    # 0.2 m forward, 0.1 m sideways, fell: 1·0.2 − 0.2·0.1 − 0.5
    assert reward.reward(0.2, -0.1, 1.0) == pytest.approx(-0.32)
    assert reward.reward(0.1, 0.05, 0.0) == pytest.approx(0.09)


def test_fall_check_height_and_tilt():
    upright = np.array([1.0, 0, 0, 0])
    tilted = np.array([np.cos(0.5), np.sin(0.5), 0, 0])  # 57° about x
    assert not reward.is_fallen(np.array([0, 0, 0.32]), upright)
    assert reward.is_fallen(np.array([0, 0, 0.15]), upright)
    assert reward.is_fallen(np.array([0, 0, 0.32]), tilted)


def test_evaluator_result_fields_and_shapes(mjx_short, params):
    res = mjx_short(params)
    for name, v in res.as_dict().items():
        assert v.shape == (len(params),), name
    assert np.all(np.isfinite(res.reward))
    assert np.all((res.steps >= 1) & (res.steps <= SHORT.horizon))
    expected = reward.reward(res.dx, res.dy, res.fell.astype(float))
    np.testing.assert_allclose(res.reward, expected, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("name", ["mjx_short", "native_short"])
def test_batched_equals_single_rollouts(name, params, request):
    """A candidate's result is the same alone or with others (padding and bucket included)."""
    ev = request.getfixturevalue(name)
    batch = ev(params)
    for i in range(len(params)):
        one = ev(params[i])
        assert one.steps[0] == batch.steps[i]
        assert one.fell[0] == batch.fell[i]
        np.testing.assert_allclose(one.reward[0], batch.reward[i], atol=1e-5)


def test_same_input_same_output(mjx_short, params):
    a, b = mjx_short(params), mjx_short(params)
    np.testing.assert_array_equal(a.reward, b.reward)
    np.testing.assert_array_equal(a.steps, b.steps)


def test_nan_parameters_rejected_naming_the_value(mjx_short, params):
    bad = params.copy()
    bad[2, 7] = np.nan
    with pytest.raises(ValueError, match="row 2: BIAS2 = nan"):
        mjx_short(bad)


def test_wrong_shape_rejected(mjx_short):
    with pytest.raises(ValueError):
        mjx_short(np.zeros((3, 9)))


def test_unknown_backend_named():
    with pytest.raises(ValueError, match="'bullet'"):
        Evaluator(backend="bullet")


def _exploding_model():
    m = load_model()
    m.actuator_gainprm[:, 0] = 1e7  # servos far too stiff for a 5 ms step, undamped
    m.actuator_biasprm[:, 1] = -1e7
    m.actuator_forcerange[:] *= 1e7
    m.dof_damping[:] = 0
    m.dof_armature[:] = 1e-6
    return m


@pytest.mark.parametrize("backend", ["mjx", "native"])
def test_divergence_is_a_flagged_fall_with_finite_reward(backend, params):
    ev = Evaluator(
        backend=backend, model=_exploding_model(), cfg=WalkConfig(horizon=20), buckets=(4,)
    )
    res = ev(params[:3])
    assert res.diverged.all() and res.fell.all()
    assert np.all(np.isfinite(res.reward))
    assert np.all(res.reward <= reward.K_P + 0.05)  # the fall penalty, not an explosion's dx


def test_mjx_and_native_agree_on_a_short_horizon(space, params):
    """Over the first 0.1 s (float32 MJX vs float64 C) rewards agree to 1 µm. Later the gaits'
    contacts make round-off grow: measured on the 2 ms model over 16 random sets, max |Δreward|
    3e-8 at 10 steps and 5e-4 at 20 (medians 1e-8, 2e-5)."""
    kw = dict(space=space, cfg=WalkConfig(horizon=10), buckets=BUCKETS, chunk=20)
    a = Evaluator(backend="mjx", **kw)(params)
    b = Evaluator(backend="native", **kw)(params)
    np.testing.assert_allclose(a.reward, b.reward, atol=1e-6)
    np.testing.assert_array_equal(a.fell, b.fell)


def _standing_sets(space, n):
    """Sets that stand for 6 s: every gain at its floor, biases that keep the soles flat."""
    x = np.tile(space.low, (n, 1))
    x[:, 6:9] = (-0.2, 0.4, -0.2)  # BIAS1..3: hip, knee, ankle pitch of a flat-footed crouch
    x[:, 9] = np.linspace(0.2, 0.8, n)  # BIAS4: the arms, which do not tip the robot
    return x


def test_mjx_and_native_agree_on_falls_over_the_full_horizon(space):
    """Over 6 s both backends keep the standing sets up and drop the decisive fallers (sets that
    fall within 1.5 s on native; later falls are chaotic, float32 vs float64, and left out)."""
    pool = space.sample(np.random.default_rng(7), 12)
    kw = dict(space=space, buckets=(8,), chunk=100)
    native = Evaluator(backend="native", **kw)
    early = pool[(native(pool).steps < 150)][:4]
    assert len(early) == 4
    x = np.concatenate([_standing_sets(space, 4), early])
    a = Evaluator(backend="mjx", **kw)(x)
    b = native(x)
    np.testing.assert_array_equal(b.fell, [False] * 4 + [True] * 4)
    np.testing.assert_array_equal(a.fell, b.fell)
    # and at the same step: measured 109/59/99/119 (MJX) against 109/59/100/119 (native)
    assert np.abs(a.steps - b.steps).max() <= 2, (a.steps, b.steps)
    np.testing.assert_allclose(a.reward[:4], b.reward[:4], atol=2e-3)


def test_no_recompile_after_the_first_call(mjx_short, params, caplog):
    """Every batch size runs the pools' programs compiled on the first call (jax.log_compiles)."""
    mjx_short(np.concatenate([params, params, params]))  # warm: 18 walks start in 16, end in 4
    programs = dict(mjx_short.impl.programs)
    with jax.log_compiles(), caplog.at_level("DEBUG"):
        mjx_short(params[:3])
        mjx_short(params[1:2])
        mjx_short(params)
        mjx_short(np.concatenate([params, params, params, params]))
    walks = [r for r in caplog.records if "Compiling" in r.getMessage() and "chunk" in str(r.args)]
    assert not walks  # (the host's small jnp ops on a new batch shape compile in milliseconds)
    assert mjx_short.impl.programs == programs


def test_bucket_sizes():
    assert bucket_size(1, (8, 32)) == 8
    assert bucket_size(9, (8, 32)) == 32
    assert bucket_size(100, (8, 32)) == 32  # larger batches are cut into slices of the largest


def test_a_batch_starts_in_the_pool_it_fills_or_the_widest_it_overfills():
    from mjxcpg.backends.mjx import CPU_SLOTS, MIN_FILL, start_pool

    assert CPU_SLOTS == (32, 128, 512) and MIN_FILL == 0.75
    # the comparison's batches (GA 30, random search and BO 50) all run in the 32-slot pool
    assert [start_pool(n, CPU_SLOTS) for n in (1, 30, 32, 50, 95)] == [32] * 5
    assert [start_pool(n, CPU_SLOTS) for n in (96, 128, 300, 383)] == [128] * 4
    assert [start_pool(n, CPU_SLOTS) for n in (384, 512, 1200)] == [512] * 3


def test_the_pools_bookkeeping_adds_up(mjx_short, space):
    """Per-pool chunks and walked steps (what the bench and breakdown read) match the walks."""
    x = space.sample(np.random.default_rng(5), 11)  # starts in 4 slots, refilled
    res = mjx_short(x)
    st = mjx_short.impl.stats
    assert set(st["pools"]) <= set(BUCKETS)
    assert sum(p["walked"] for p in st["pools"].values()) == st["walked"] == res.steps.sum()
    assert st["slot_steps"] == sum(b * p["chunks"] * 20 for b, p in st["pools"].items())
    assert st["walked"] <= st["slot_steps"]


def test_more_rows_than_the_largest_bucket(mjx_short, space):
    x = space.sample(np.random.default_rng(3), 20)  # 16 + 4
    res = mjx_short(x)
    one = mjx_short(x[17])
    np.testing.assert_allclose(res.reward[17], one.reward[0], atol=1e-5)


def test_batch_is_split_over_both_cpu_devices(mjx_short, space):
    """The walks' state lives half on each of the two host devices conftest asks XLA for."""
    impl = mjx_short.impl
    p = impl.place(mjx_short.cpg_params(space.sample(np.random.default_rng(1), 4)))
    state, _ = impl.program(4)(p, impl.blank(4), impl.place(np.ones(4, bool)), SHORT.horizon)
    shards = state.data.qpos.addressable_shards
    assert len(jax.devices()) == 2 and {s.device for s in shards} == set(jax.devices())
    assert [s.data.shape[0] for s in shards] == [2, 2]


@pytest.mark.parametrize("backend", ["native", "mjx"])
def test_non_finite_controls_are_a_diverged_fall(backend, space):
    """k_f = 0.01 sends the CPG's targets to NaN from step 62: a diverged fall on both backends
    (MuJoCo C would zero the controls and report a healthy walk)."""
    slow = SearchSpace.from_config({"fixed": {"kf": 0.01}})
    cfg = WalkConfig(horizon=80, ramp_steps=SHORT.ramp_steps)  # SHORT's programs: horizon is traced
    ev = Evaluator(space=slow, backend=backend, cfg=cfg, buckets=BUCKETS, chunk=20)
    res = ev(_standing_sets(space, 1))
    assert res.diverged[0] and res.fell[0]
    assert 50 < res.steps[0] < 80 and np.isfinite(res.reward[0])


def test_use_cpu_cores_sets_device_count_before_jax_starts():
    code = (
        "from mjxcpg.runtime.devices import use_cpu_cores; use_cpu_cores(3); "
        "import jax; print(jax.device_count())"
    )
    env = {k: v for k, v in __import__("os").environ.items() if k != "XLA_FLAGS"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert out.stdout.split()[-1] == "3", out.stderr[-1000:]


@pytest.mark.parametrize("name", ["native_short", "mjx_short"])
def test_trace_matches_the_batch_result(name, params, request):
    """A traced walk (one scan keeping its trajectory) scores as the batched, chunked one."""
    ev = request.getfixturevalue(name)
    for x in params[:3]:
        tr = ev.trace(x)
        res = ev(x)
        assert tr.result["steps"] == res.steps[0]
        assert tr.result["reward"] == pytest.approx(res.reward[0], abs=1e-5)
        assert len(tr.qpos) == res.steps[0] + 1
        assert tr.targets.shape == (res.steps[0], 12)


def test_native_open_loop_blocks_equal_targets_per_control_step(space):
    """With the hip feedback off the native backend computes the CPG's targets a block at a
    time; the walks are the same bit for bit as with one jitted CPG call per control step,
    across block boundaries (a block of 7 in a 60-step horizon) and in the trace."""
    x = np.concatenate([_standing_sets(space, 2), space.sample(np.random.default_rng(3), 6)])
    ev = Evaluator(space=space, backend="native", cfg=SHORT)
    assert ev.impl.block == min(OPEN_LOOP_BLOCK, SHORT.horizon)
    out = {}
    for block in (7, 0):  # 0: per control step
        ev.impl.block = block
        out[block] = (ev(x), ev.trace(x[2]))
    (a, ta), (b, tb) = out[7], out[0]
    assert not b.fell[:2].any() and b.fell.any()  # both kinds of walk are in the batch
    for f in ("reward", "fell", "diverged", "steps", "dx", "dy"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    np.testing.assert_array_equal(ta.qpos, tb.qpos)
    np.testing.assert_array_equal(ta.targets, tb.targets)


def test_native_hip_feedback_walks_step_by_step(space):
    """A row with hip feedback (k != 0) needs the measured angles each control step; the
    backend takes the per-step path for the whole batch, so the k = 0 rows walk as before."""
    from mjxcpg.walk import cpg

    x = space.sample(np.random.default_rng(4), 3)
    ev = Evaluator(space=space, backend="native", cfg=SHORT)
    p = jax.tree.map(np.asarray, space.cpg_params(x))
    base = ev.impl.walk(p)
    k = np.array([0.0, 0.0, 5.0], np.float32)
    fed = ev.impl.walk(cpg.CPGParams(gain=p.gain, bias=p.bias, kf=p.kf, k=k))
    for f in ("reward", "steps"):
        np.testing.assert_array_equal(getattr(fed, f)[:2], getattr(base, f)[:2])
    assert (fed.reward[2], fed.steps[2]) != (base.reward[2], base.steps[2])


def test_the_backend_names_are_the_registered_backends():
    from mjxcpg import backends, validate

    assert validate.BACKENDS == tuple(backends.REGISTRY)
    with pytest.raises(ValueError, match="'gpu'"):
        backends.get("gpu")
