"""Plants drawn for robust tuning (`hexjax.control.plant_distribution`, `tune.distribution`):
draws inside their ranges, the same plant as a config would build, the tail of the loss, and the
held-out check of `hexjax tune` (`hexjax.jobs.tune_plants`)."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hexjax.config import convert, with_overlay
from hexjax.control import plant_distribution as distribution
from hexjax.control import tuning
from hexjax.control.plant_distribution import Mismatch
from hexjax.errors import ConfigError
from hexjax.jobs import tune as tune_job
from hexjax.jobs import tune_plants

FIELDS = len(Mismatch._fields)
TUNED_NAMES = [name for _, name in tuning.TUNED]


@pytest.fixture(scope="module")
def ranges(config):
    return convert.mismatch_ranges(
        with_overlay(config, {"tune": {"distribution": {}}}).tune.distribution
    )


def test_draws_lie_in_their_ranges_and_bits_are_whole(ranges):
    draws = distribution.sample(jax.random.key(3), ranges, 4000)
    for field in Mismatch._fields:
        values, (low, high) = np.asarray(getattr(draws, field)), np.asarray(getattr(ranges, field))
        assert values.shape == (4000,)
        assert np.all((values >= low) & (values <= high)), field
        assert np.ptp(values) > 0.9 * (high - low), f"{field}: the draws span the range"
    bits = np.asarray(draws.encoder_bits)
    low, high = np.asarray(ranges.encoder_bits).astype(int)
    np.testing.assert_array_equal(bits, np.round(bits))
    counts = np.bincount(bits.astype(int) - low, minlength=high - low + 1)
    assert counts.size == high - low + 1 and counts.min() > 0.8 * counts.mean(), counts
    again = distribution.sample(jax.random.key(3), ranges, 4000)
    other = distribution.sample(jax.random.key(4), ranges, 4000)
    assert all(jnp.array_equal(a, b) for a, b in zip(draws, again, strict=True))
    assert not jnp.array_equal(draws.payload_mass, other.payload_mass)


def test_corners_are_the_ranges_extremes(ranges):
    corners = distribution.corners(ranges)
    table = np.stack([np.asarray(leaf) for leaf in corners], axis=1)  # (2 + 2F, F)
    low, high = (
        np.array([np.asarray(getattr(ranges, f))[i] for f in Mismatch._fields]) for i in (0, 1)
    )
    assert table.shape == (2 + 2 * FIELDS, FIELDS)
    np.testing.assert_array_equal(table[0], low)
    np.testing.assert_array_equal(table[1], high)
    for i in range(FIELDS):
        for row, end in ((table[2 + 2 * i], low), (table[3 + 2 * i], high)):
            assert row[i] == end[i]
            others = np.delete(row, i)
            assert np.all((others >= np.delete(low, i)) & (others <= np.delete(high, i)))


def test_a_draw_is_the_plant_and_scenario_a_config_of_it_builds(config):
    draw = Mismatch(
        platform_mass_scale=1.7,
        payload_mass=0.4,
        viscous_friction=0.03,
        coulomb_friction=0.05,
        torque_lag=0.004,
        torque_bias=-0.01,
        disturbance_amplitude=0.25,
        disturbance_period=0.7,
        encoder_bits=13.0,
        encoder_noise=math.radians(0.01),
        speed_noise=math.radians(0.5),
        change_at=0.0,  # a steady plant, as every config's (`plant_change.steady`)
        payload_mass_after=0.4,
        viscous_friction_rise=0.0,
        coulomb_friction_rise=0.0,
        friction_ramp=0.0,
    )
    overlay = {
        "simulation": {
            "disturbance_amplitude_N_m": 0.25,
            "disturbance_period_s": 0.7,
            "encoder_resolution_deg": 360 / 2**13,
            "encoder_noise_deg": 0.01,
            "speed_noise_deg_s": 0.5,
            "plant": {
                "platform_mass_scale": 1.7,
                "payload_mass_kg": 0.4,
                "viscous_friction_N_m_s_rad": 0.03,
                "coulomb_friction_N_m": 0.05,
                "torque_lag_ms": 4,
                "torque_bias_N_m": -0.01,
            },
        }
    }
    case = with_overlay(config, overlay)
    draws = jax.tree.map(lambda x: jnp.asarray([x, x], float), draw)  # a batch of two
    nominal, base = convert.model(config), convert.scenario(config)
    plants, scenarios = distribution.plants(nominal, base, draws, duration=2.0)
    for got, want in zip(
        jax.tree.leaves((plants, scenarios)),
        jax.tree.leaves((convert.plant_model(case), convert.scenario(case))),
        strict=True,
    ):
        np.testing.assert_allclose(got, jnp.broadcast_to(want, got.shape), rtol=1e-12)


def test_a_changing_draw_steps_its_payload_and_raises_its_friction_at_its_time(config):
    draw = Mismatch(*np.linspace(0.2, 1.0, FIELDS))._replace(
        change_at=0.25, payload_mass=0.3, payload_mass_after=1.1, friction_ramp=0.2
    )
    _, scenario = distribution.plants(convert.model(config), convert.scenario(config), draw, 2.0)
    change = scenario.plant_change
    assert float(change.time) == pytest.approx(0.5, rel=1e-15), "a quarter of a 2 s run"
    assert float(change.friction_ramp) == 0.2
    np.testing.assert_allclose(
        change.shift,
        [1.1 - 0.3, draw.viscous_friction_rise, draw.coulomb_friction_rise],
        rtol=1e-15,
        err_msg="picked up 0.8 kg, the friction's rises",
    )


def test_a_share_of_the_draws_changes_and_the_others_keep_their_plant(ranges):
    draws = distribution.sample(jax.random.key(5), ranges, 4000, changing=0.3)
    moved = np.asarray(draws.payload_mass_after) != np.asarray(draws.payload_mass)
    rises = [np.asarray(draws.viscous_friction_rise), np.asarray(draws.coulomb_friction_rise)]
    changing = moved & (rises[0] > 0) & (rises[1] > 0)
    steady = ~moved & (rises[0] == 0) & (rises[1] == 0)
    np.testing.assert_array_equal(changing | steady, True, err_msg="a draw changes wholly or not")
    assert abs(changing.mean() - 0.3) < 0.03, f"{changing.mean():.3f} of the draws change"
    for never_or_always in (0.0, 1.0):
        again = distribution.sample(jax.random.key(5), ranges, 500, changing=never_or_always)
        rise = np.asarray(again.coulomb_friction_rise)
        assert np.all((rise > 0) == bool(never_or_always)), never_or_always


def test_the_tail_mean_is_the_mean_of_the_largest_and_its_gradient_theirs():
    values = jnp.array([0.3, 2.0, -1.0, 5.0, 1.5, 0.7])
    assert tuning.tail_mean(values, 2) == pytest.approx(3.5, rel=1e-15)
    assert tuning.tail_mean(values, None) == pytest.approx(float(np.mean(values)), rel=1e-15)
    assert tuning.tail_mean(values, 6) == pytest.approx(float(np.mean(values)), rel=1e-15)
    grad = jax.grad(lambda v: tuning.tail_mean(v, 3))(values)
    np.testing.assert_allclose(grad, [0, 1 / 3, 0, 1 / 3, 1 / 3, 0])


@pytest.mark.parametrize(
    ("distribution_overlay", "named"),
    [
        ({"payload_mass_kg": [1.0, 0.5]}, "payload_mass_kg = [1, 0.5]: low must not exceed high"),
        ({"encoder_bits": [12.5, 16]}, "encoder_bits = [12.5, 16]: whole numbers of bits"),
        ({"torque_lag_s": [0, 2]}, "torque_lag_s = [0, 2]: each end must be ≥ 0 and ≤ 1"),
        ({"held_out_paths": [1, 2]}, "share multi-sine seeds [2]"),
        (
            {"payload_mass_kg": [0, 1e300]},
            "payload_mass_kg = [0, 1e+300]: each end must be ≥ 0 and ≤ 1000",
        ),
        ({"training_scenarios": -1}, "tune.distribution.training_scenarios = -1: must be >= 0"),
        ({"change_at": [0.2, 1.5]}, "change_at = [0.2, 1.5]: each end must be ≥ 0 and ≤ 1"),
        ({"friction_ramp_s": [0.3, 0.1]}, "friction_ramp_s = [0.3, 0.1]: low must not exceed"),
        (
            {"changing_fraction": 1.5},
            "tune.distribution.changing_fraction = 1.5: must be >= 0 and <= 1",
        ),
    ],
)
def test_a_bad_distribution_is_refused_by_name(config, distribution_overlay, named):
    with pytest.raises(ConfigError, match=None) as raised:
        with_overlay(config, {"tune": {"distribution": distribution_overlay}})
    assert named in str(raised.value), str(raised.value)


@pytest.fixture(scope="module")
def drawn_config(config):
    small = {
        "training_scenarios": 3,
        "held_out_scenarios": 2,
        "training_paths": [0],
        "held_out_paths": [1, 5],
    }
    return with_overlay(config, {"tune": {"duration_s": 0.1, "distribution": small}})


def test_training_takes_the_cases_then_the_drawn_plants(drawn_config):
    batch, titles = tune_job.training_batch(drawn_config, seed=2)
    cases = len(drawn_config.tune.training)
    assert titles[cases:] == ["drawn plant 0", "drawn plant 1", "drawn plant 2"]
    assert batch.key.shape[0] == batch.plant.platform_mass.shape[0] == cases + 3
    drawn, values = tune_plants.plant_batch(drawn_config, held_out=False, first_key=2 + cases)
    np.testing.assert_array_equal(batch.plant.platform_mass[cases:], drawn.plant.platform_mass)
    np.testing.assert_array_equal(
        jax.random.key_data(batch.key[cases:]), jax.random.key_data(drawn.key)
    )
    assert values.shape == (3, FIELDS)
    # every drawn plant on the one training path, the multi-sine of seed 0
    case = with_overlay(drawn_config, {"simulation": {"reference": "multisine", "duration_s": 0.1}})
    path = tune_job.simulate_job.build_reference(case)
    np.testing.assert_array_equal(batch.desired.pose[cases + 2], path.pose)


@pytest.mark.expensive  # compiles two batched closed loops
def test_held_out_plants_judge_the_same_parameters_even(drawn_config):
    same = convert.controller_params(drawn_config.control)
    summary, table = tune_plants.held_out_plants(drawn_config, same, first_key=7, rates_held=same)
    assert summary["plants"] == 2 + 2 + 2 * FIELDS == table["plant"].size
    np.testing.assert_allclose(table["rmse_ratio"], 1.0, rtol=1e-12)
    np.testing.assert_allclose(table["chattering_ratio"], 1.0, rtol=1e-12)
    np.testing.assert_array_equal(table["worst_axis_rmse_after"], table["worst_axis_rmse_before"])
    assert not np.any(table["dominated"])  # no better tracking, so nowhere dominated
    assert summary["dominated_fraction"] == 0.0
    spec = drawn_config.tune.distribution
    assert list(table["corner"]).count(True) == 2 + 2 * FIELDS  # after the drawn plants
    assert set(table["multisine_seed"]) <= set(spec.held_out_paths)
    _, draws = tune_plants.plant_batch(drawn_config, held_out=True, first_key=7)
    np.testing.assert_allclose(
        table["torque_lag_s"], draws[:, Mismatch._fields.index("torque_lag")]
    )
    np.testing.assert_allclose(  # the display unit: degrees
        np.radians(table["encoder_noise_deg"]), draws[:, Mismatch._fields.index("encoder_noise")]
    )
    report = tune_plants.held_out_table(summary)
    assert f"on {summary['plants']} held-out plants" in report and "1×" in report
    batch, _ = tune_plants.plant_batch(drawn_config, held_out=True, first_key=7)
    shift = batch.scenario.plant_change.shift
    changing = int(np.sum(np.any([np.asarray(x) != 0 for x in shift], axis=0)))
    ablation = summary["rates_ablation"]
    for row in ablation.values():
        assert 0 < row["plants"] == changing < summary["plants"], "the plants that change"
        assert row["rmse_ratio"]["worst"] == pytest.approx(1.0, rel=1e-12)
        row |= {"kp_rate": 0.1, "kd_rate": 0.01, "loss": 1.0}
    table = tune_plants.rates_ablation_table(ablation)
    assert f"{changing} held-out plants that change" in table
    assert "| rates tuned | 0.1, 0.01 |" in table and "| rates held | 0.1, 0.01 |" in table


@pytest.mark.parametrize(
    ("tune_overlay", "named"),
    [
        ({}, "rates_ablation = true: it is judged on the held-out plants that change"),
        ({"distribution": {"held_out_scenarios": 0}}, "needs a tune.distribution"),
        ({"distribution": {}, "fixed": ["kd_rate", "kp_rate"]}, "kd_rate are already fixed"),
        (
            {
                "distribution": {},
                "fixed": [n for n in TUNED_NAMES if n not in ("kp_rate", "kd_rate")],
            },
            "nothing is left to tune once the rates are held too",
        ),
    ],
)
def test_a_rates_ablation_without_its_plants_or_rates_is_refused(config, tune_overlay, named):
    with pytest.raises(ConfigError) as raised:
        with_overlay(config, {"tune": {"rates_ablation": True} | tune_overlay})
    assert named in str(raised.value), str(raised.value)


def test_the_noise_seeds_count_every_case_and_plant(config, drawn_config):
    assert tune_job.noise_seeds(config) == max(len(config.tune.training), len(config.tune.held_out))
    cases = len(drawn_config.tune.training)
    assert tune_job.noise_seeds(drawn_config) == cases + 3 + 2 + 2 + 2 * FIELDS
