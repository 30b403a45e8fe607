"""The search space: the report's ranges, unit-cube maps, validation and CPGParams."""

import jax
import numpy as np
import pytest

from mjxcpg.walk import cpg
from mjxcpg.walk.space import DEFAULT_K, SearchSpace, parse_params

# The report's parameter table (docs/design.md), typed here independently of the module on purpose.
TABLE = {
    "GAIN1": (0.01, 1.0),
    "GAIN2": (0.01, 1.0),
    "GAIN3": (0.01, 1.0),
    "GAIN4": (0.01, 1.0),
    "GAIN5": (0.01, 1.0),
    "GAIN6": (0.01, 1.0),
    "BIAS1": (-0.6, 0.0),
    "BIAS2": (0.0, 0.5),
    "BIAS3": (-0.5, 0.0),
    "BIAS4": (0.0, 1.0),
}


@pytest.fixture
def space() -> SearchSpace:
    return SearchSpace.default()


@pytest.fixture
def x(space) -> np.ndarray:
    """Five valid points (5, 10)."""
    return space.sample(np.random.default_rng(0), 5)


def test_defaults_match_the_report_table(space):
    """Names, order and ranges are the report's; kf and k are fixed at their defaults."""
    assert space.names == tuple(TABLE)
    assert space.dim == 10
    np.testing.assert_array_equal(space.low, [lo for lo, _ in TABLE.values()])
    np.testing.assert_array_equal(space.high, [hi for _, hi in TABLE.values()])
    assert space.fixed == {"kf": 0.462, "k": DEFAULT_K}


def test_unit_and_physical_round_trip(space, x):
    """to_unit inverts from_unit and back; the cube's corners map to the range ends."""
    u = np.random.default_rng(1).uniform(size=(7, space.dim))
    np.testing.assert_allclose(space.to_unit(space.from_unit(u)), u, atol=1e-12)
    np.testing.assert_allclose(space.from_unit(space.to_unit(x)), x, atol=1e-12)
    np.testing.assert_array_equal(space.from_unit(np.zeros(space.dim)), space.low)
    np.testing.assert_array_equal(space.from_unit(np.ones(space.dim)), space.high)
    assert space.from_unit(u[0]).shape == (space.dim,)


def test_sample_is_uniform_in_bounds_and_reproducible(space):
    """Samples lie in the box and depend only on the generator's seed."""
    a = space.sample(np.random.default_rng(3), 200)
    assert a.shape == (200, space.dim)
    assert ((a >= space.low) & (a <= space.high)).all()
    np.testing.assert_array_equal(a, space.sample(np.random.default_rng(3), 200))


@pytest.mark.parametrize(
    ("open_", "extra"),
    [(("kf",), ("kf",)), (("k",), ("k",)), (("k", "kf"), ("kf", "k")), ("kf", ("kf",))],
)
def test_opening_constants_appends_kf_then_k(open_, extra):
    """Opened constants follow the 10 searched dims, always kf before k, with their ranges."""
    space = SearchSpace.default(open=open_)
    assert space.names == tuple(TABLE) + extra
    ranges = {"kf": (0.2, 1.0), "k": (-2.5, 2.5)}
    for name in extra:
        i = space.names.index(name)
        assert (space.low[i], space.high[i]) == ranges[name]
    assert set(space.fixed) == {"kf", "k"} - set(extra)


def test_opening_an_unknown_constant_raises():
    with pytest.raises(ValueError, match="beta"):
        SearchSpace.default(open=("beta",))


@pytest.mark.parametrize(
    ("row", "col", "value", "message"),
    [
        (3, "BIAS2", np.nan, r"row 3: BIAS2 = nan is not finite"),
        (1, "GAIN4", np.inf, r"row 1: GAIN4 = inf is not finite"),
        (0, "GAIN1", 1.7, r"row 0: GAIN1 = 1.7 is outside \[0.01, 1.0\]"),
        (4, "BIAS1", 0.2, r"row 4: BIAS1 = 0.2 is outside \[-0.6, 0.0\]"),
    ],
)
def test_bad_values_raise_naming_row_and_parameter(space, x, row, col, value, message):
    """NaN, inf and out-of-range values raise ValueError naming the row and parameter."""
    x[row, space.names.index(col)] = value
    with pytest.raises(ValueError, match=message):
        space.validate(x)


@pytest.mark.parametrize("shape", [(9,), (5, 11), (2, 3, 10), ()])
def test_wrong_shapes_raise_naming_the_parameters(space, shape):
    with pytest.raises(ValueError, match=r"shape \(10,\) or \(N, 10\) for \(GAIN1, GAIN2"):
        space.validate(np.zeros(shape))


def test_clip_clamps_out_of_range_but_not_nan(space, x):
    """clip=True clamps finite values into the box; NaN still raises."""
    x[2, 0], x[0, 6] = 1.7, -3.0
    clipped = space.validate(x, clip=True)
    assert clipped[2, 0] == 1.0 and clipped[0, 6] == -0.6
    x[1, 9] = np.nan
    with pytest.raises(ValueError, match="row 1: BIAS4 = nan"):
        space.validate(x, clip=True)


def test_float32_rounding_at_a_bound_is_accepted(space):
    """A float32 copy of a bound (float32(0.01) < 0.01) is not an out-of-range value."""
    x = space.validate(space.low.astype(np.float32))
    np.testing.assert_array_equal(x, space.low)


def test_from_unit_validates_the_unit_cube(space):
    u = np.full(space.dim, 0.5)
    u[7] = 1.2
    with pytest.raises(ValueError, match=r"row 0: unit BIAS2 = 1.2 is outside \[0.0, 1.0\]"):
        space.from_unit(u)


def test_cpg_params_fills_fixed_constants(space, x):
    """Gains and biases come from x; kf and k from the fixed values, batched like x."""
    p = space.cpg_params(x)
    np.testing.assert_allclose(p.gain, x[:, :6], rtol=1e-6)
    np.testing.assert_allclose(p.bias, x[:, 6:], rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(p.kf, np.full(5, 0.462), rtol=1e-6)
    np.testing.assert_array_equal(p.k, np.full(5, DEFAULT_K))
    single = space.cpg_params(x[0])
    assert single.gain.shape == (6,) and single.kf.shape == ()


def test_cpg_params_takes_opened_constants_from_x():
    space = SearchSpace.default(open=("kf", "k"))
    x = space.sample(np.random.default_rng(2), 3)
    p = space.cpg_params(x)
    np.testing.assert_allclose(p.kf, x[:, 10], rtol=1e-6)
    np.testing.assert_allclose(p.k, x[:, 11], rtol=1e-6)


def test_cpg_params_validates(space, x):
    x[2, 3] = np.nan
    with pytest.raises(ValueError, match="row 2: GAIN4 = nan"):
        space.cpg_params(x)


def test_cpg_params_is_vmappable(space, x):
    """Unchecked cpg_params traces under vmap, and its batch drives a vmapped CPG step."""
    batched = space.cpg_params(x)
    traced = jax.vmap(lambda xi: space.cpg_params(xi, check=False))(x)
    for a, b in zip(jax.tree.leaves(traced), jax.tree.leaves(batched), strict=True):
        np.testing.assert_array_equal(a, b)

    def first_targets(params):
        _, o = cpg.step(cpg.init_state(), params, np.zeros(2, np.float32))
        return cpg.joint_targets(params, o)

    out = jax.vmap(first_targets)(batched)
    assert out.shape == (5, len(cpg.CPG_JOINTS))
    np.testing.assert_allclose(out[2], first_targets(space.cpg_params(x[2])), atol=1e-6)


def test_config_round_trips_and_overrides():
    """from_config(to_dict()) is the same space; ranges and fixed values can be overridden."""
    space = SearchSpace.from_config(
        {"open": ["k"], "ranges": {"BIAS1": [-0.3, 0.0], "k": [-1, 1]}, "fixed": {"kf": 0.5}}
    )
    assert SearchSpace.from_config(space.to_dict()) == space
    assert space.low[6] == -0.3 and space.high[-1] == 1.0
    assert space.fixed == {"kf": 0.5}
    assert space.to_dict()["open"] == ["k"]


@pytest.mark.parametrize(
    ("config", "message"),
    [
        ({"ranges": {"GAIN9": [0, 1]}}, "GAIN9"),
        ({"ranges": {"kf": [0.3, 0.5]}}, "kf has a range but is not opened"),
        ({"ranges": {"GAIN1": [1.0, 0.5]}}, "GAIN1"),
        ({"fixed": {"GAIN1": 0.5}}, "GAIN1"),
        ({"fixed": {"kf": 0.0}}, "kf must be > 0"),
        ({"opne": ["kf"]}, "opne"),
    ],
)
def test_bad_configs_raise(config, message):
    with pytest.raises(ValueError, match=message):
        SearchSpace.from_config(config)


def test_parse_params_reads_commas_and_unicode_minus(space):
    x = parse_params("0.5,0.5,0.5,0.5,0.5,0.5,\u22120.1,0.1,-0.1, 0.2")
    np.testing.assert_array_equal(x, [0.5] * 6 + [-0.1, 0.1, -0.1, 0.2])


def test_parse_params_wrong_count_names_the_expected_parameters():
    with pytest.raises(ValueError, match=r"expected 10 values \(GAIN1, .*BIAS4\), got 3"):
        parse_params("0.5, 0.5, 0.5")
    with pytest.raises(ValueError, match="kf"):
        parse_params("0.5 " * 10, SearchSpace.default(open=("kf",)))
