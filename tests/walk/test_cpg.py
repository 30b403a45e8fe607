"""The Matsuoka CPG network: rhythm, start, topology, feedback and JAX transforms."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjxcpg.model.constants import JOINTS
from mjxcpg.walk import cpg

DT = 0.01
N_STEPS = 2000  # 20 s; one length everywhere so each traced function compiles once
SETTLE = 200  # skip the first 2 s when measuring a steady rhythm

# Which joints each gain and bias drives, from the report's Fig. 1 (written independently of
# the module's table, on purpose). Each base name gets an L and an R joint.
GAIN_JOINTS = {
    1: "HipPitch",
    2: "AnklePitch",
    3: "KneePitch",
    4: "HipRoll",
    5: "AnkleRoll",
    6: "ShoulderPitch",
}
BIAS_JOINTS = {1: "HipPitch", 2: "KneePitch", 3: "AnklePitch", 4: "ShoulderPitch"}


def sides(base: str) -> set[str]:
    """The L and R joint names of a base name, checked against the model."""
    names = {"L" + base, "R" + base}
    assert names <= set(JOINTS)
    return names


def trace(params: cpg.CPGParams, state=None, hip_pitch=None, substeps: int = 1) -> np.ndarray:
    """All 13 oscillator outputs (N_STEPS, 13) from `state` (init_state() by default)."""
    state = cpg.init_state() if state is None else state
    _, o = cpg.oscillator_trace(state, params, N_STEPS, DT, hip_pitch, substeps)
    return np.asarray(o)


def period(o: np.ndarray) -> float:
    """Mean period (s) between upward zero crossings of a 1-D signal, linearly interpolated."""
    i = np.flatnonzero((o[:-1] <= 0) & (o[1:] > 0))
    t = (i + o[i] / (o[i] - o[i + 1])) * DT
    return float(np.diff(t).mean())


@pytest.mark.parametrize("kf", [cpg.DEFAULT_KF, 0.8])
def test_pacemaker_period_is_about_2_2_kf(kf):
    """The pacemaker period is ≈ 2.2·k_f s (an independent Euler integration), so k_f sets the
    walking rhythm."""
    o = trace(cpg.default_params(kf=kf))[SETTLE:, cpg.PACEMAKER]
    assert period(o) == pytest.approx(2.2 * kf, rel=0.1)


def test_outputs_are_bounded():
    """Outputs are finite and |o| < 1; the pacemaker's amplitude is ≈ 0.2."""
    o = trace(cpg.default_params())
    assert np.isfinite(o).all()
    assert np.abs(o).max() < 1.0
    assert np.abs(o[SETTLE:, cpg.PACEMAKER]).max() == pytest.approx(0.2, abs=0.02)


def test_zero_start_is_still_but_init_state_oscillates():
    """All-zero is a symmetric fixed point (never oscillates): the reason init_state breaks it."""
    params = cpg.default_params()
    assert np.abs(trace(params, state=cpg.zero_state())).max() == 0.0
    assert np.ptp(trace(params)[SETTLE:], axis=0).min() > 0.2


def test_init_state_is_on_the_pacemaker_limit_cycle():
    """The pacemaker's first period already has its steady amplitude: no start-up transient."""
    n = round(2.2 * cpg.DEFAULT_KF / DT)  # one period, in steps
    o = np.abs(trace(cpg.default_params()))
    first, last = o[:n].max(axis=0), o[-n:].max(axis=0)
    assert first[cpg.PACEMAKER] == pytest.approx(last[cpg.PACEMAKER], rel=0.01)
    assert first == pytest.approx(last, rel=0.05)  # slaves settle within one period too


def test_left_and_right_hip_pitch_are_in_anti_phase():
    """The hip-pitch oscillators (w = +1 / −1 from the pacemaker) swing in anti-phase."""
    o = trace(cpg.default_params())[SETTLE:]
    left = 1 + cpg.CPG_JOINTS.index("LHipPitch")
    right = 1 + cpg.CPG_JOINTS.index("RHipPitch")
    assert np.corrcoef(o[:, left], o[:, right])[0, 1] < -0.9


@pytest.mark.parametrize("n", sorted(GAIN_JOINTS))
def test_each_gain_moves_only_its_joints(n):
    """With only GAINn nonzero and no bias, only GAINn's L and R joints move."""
    gain = np.zeros(cpg.N_GAIN, np.float32)
    gain[n - 1] = 0.5
    targets = np.asarray(cpg.open_loop_trace(cpg.default_params(gain=gain), N_STEPS, DT))
    moving = {j for j, a in zip(cpg.CPG_JOINTS, np.ptp(targets, axis=0), strict=True) if a > 0}
    assert moving == sides(GAIN_JOINTS[n])


@pytest.mark.parametrize("n", sorted(BIAS_JOINTS))
def test_each_bias_offsets_only_its_joints(n):
    """With no gain and only BIASn nonzero, exactly BIASn's joints sit at the bias."""
    bias = np.zeros(cpg.N_BIAS, np.float32)
    bias[n - 1] = -0.3
    targets = np.asarray(cpg.open_loop_trace(cpg.default_params(gain=0.0, bias=bias), N_STEPS))
    for j, column in zip(cpg.CPG_JOINTS, targets.T, strict=True):
        np.testing.assert_allclose(column, -0.3 if j in sides(BIAS_JOINTS[n]) else 0.0, atol=1e-6)


def test_hip_feedback_reaches_only_its_own_side():
    """A left hip angle (eq. 5, k ≠ 0) changes only the left hip oscillator and its slaves."""
    params = cpg.default_params(k=1.0)
    base = trace(params, hip_pitch=jnp.array([0.0, 0.0]))
    left_hip = trace(params, hip_pitch=jnp.array([0.3, 0.0]))
    changed = {
        j
        for j, d in zip(cpg.CPG_JOINTS, np.abs(left_hip - base).max(axis=0)[1:], strict=True)
        if d > 1e-3
    }
    assert changed == {"LHipPitch", "LKneePitch", "LAnklePitch"}
    assert np.abs(left_hip - base)[:, cpg.PACEMAKER].max() == 0.0


def test_euler_substeps_converge_to_the_reference_period():
    """Euler at dt = 0.01 is within 1.5 % of a 50-substep reference; 4 substeps is closer."""
    params = cpg.default_params()
    ref = period(trace(params, substeps=50)[SETTLE:, cpg.PACEMAKER])
    one = period(trace(params)[SETTLE:, cpg.PACEMAKER])
    four = period(trace(params, substeps=4)[SETTLE:, cpg.PACEMAKER])
    assert one == pytest.approx(ref, rel=0.015)
    assert abs(four - ref) < abs(one - ref)


def _batch_params() -> cpg.CPGParams:
    """Three different parameter sets stacked on a leading axis."""
    sets = [
        cpg.default_params(gain=0.3, bias=-0.1, kf=0.462, k=0.0),
        cpg.default_params(gain=0.8, bias=0.2, kf=0.3, k=1.0),
        cpg.default_params(gain=0.1, bias=0.0, kf=0.9, k=-2.0),
    ]
    return jax.tree.map(lambda *x: jnp.stack(x), *sets)


def _run_steps(params: cpg.CPGParams) -> jax.Array:
    """Joint targets (50, 12) of a closed loop that feeds its own hip targets back as angles."""

    def body(carry, _):
        state, hip = carry
        state, o = cpg.step(state, params, hip)
        targets = cpg.joint_targets(params, o)
        return (state, targets[:2]), targets

    return jax.lax.scan(body, (cpg.init_state(), jnp.zeros(2)), None, length=50)[1]


def test_jit_and_vmap_match_unbatched():
    """jit(step) and vmap over a batch of params give the unbatched results."""
    batch = _batch_params()
    rows = [jax.tree.map(lambda x, i=i: x[i], batch) for i in range(3)]
    plain = np.stack([np.asarray(_run_steps(p)) for p in rows])
    jitted = np.stack([np.asarray(jax.jit(_run_steps)(p)) for p in rows])
    vmapped = np.asarray(jax.jit(jax.vmap(_run_steps))(batch))
    np.testing.assert_allclose(jitted, plain, atol=1e-6)
    np.testing.assert_allclose(vmapped, plain, atol=1e-6)


def test_same_input_same_output_without_recompiling():
    """Repeated traces are bit-identical, and new parameter values reuse the compiled trace."""
    a = cpg.open_loop_trace(cpg.default_params(gain=0.4), N_STEPS)
    size = cpg.oscillator_trace._cache_size()
    b = cpg.open_loop_trace(cpg.default_params(gain=0.4), N_STEPS)
    cpg.open_loop_trace(cpg.default_params(gain=0.7, kf=0.5), N_STEPS)
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert cpg.oscillator_trace._cache_size() == size


def test_weights_follow_the_report_topology():
    """W has one master per slave and none for the pacemaker (report Fig. 1)."""
    assert cpg.W.shape == (cpg.N_OSC, cpg.N_OSC)
    assert not cpg.W[cpg.PACEMAKER].any()
    assert (np.count_nonzero(cpg.W[1:], axis=1) == 1).all()
    assert set(cpg.CPG_JOINTS) <= set(JOINTS)
