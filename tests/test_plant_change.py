"""A plant that changes during the run (`hexjax.control.plant_change`): the shift in effect
over time, the closed loop on a changing plant against the steady plants before and after the
change, and the adaptive rates' gradient on it against central differences."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hexjax.config import convert, with_overlay
from hexjax.control import controllers as C
from hexjax.control import tracking
from hexjax.control import tuning as tune
from hexjax.control.plant_change import PlantChange, PlantShift, shift_at, shifted
from hexjax.control.rollout import AnalyticPlant, rollout

from .helpers import thesis_path

DT = 1e-3  # s
CHANGE_TIME = 0.04  # s, t_c: step 40 of the runs below
DURATION = 0.1  # s
# picked up at t_c: a 1.2 kg payload, and the friction of a servo that heats (the distribution's
# highest values)
SHIFT = PlantShift(*map(jnp.asarray, (1.2, 0.05, 0.1)))
AFTER = {"payload_mass_kg": 1.2, "viscous_friction_N_m_s_rad": 0.05, "coulomb_friction_N_m": 0.1}
MOVED_MM = 1e-4  # the least that the changed plant's pose must part from the steady one's, mm
FD_STEP = 1e-3  # in log-parameters
FD_TOL = 1e-3  # forward derivative against central differences, relative


def test_the_shift_steps_at_the_change_and_the_friction_ramps_after_it():
    ramp = 0.2
    change = PlantChange(jnp.asarray(0.5), jnp.asarray(ramp), SHIFT)
    step = change._replace(friction_ramp=jnp.asarray(0.0))
    for t in (0.0, 0.3, 0.499, 0.5, 0.55, 0.6, 0.7, 0.9, 2.0):
        got, stepped = shift_at(change, t), shift_at(step, t)
        on = float(t >= 0.5)
        risen = on * min(max((t - 0.5) / ramp, 0.0), 1.0)  # the ramp, written out
        for name, full in SHIFT._asdict().items():
            ramped = on if name == "payload_mass" else risen  # the payload steps at t_c
            assert float(getattr(got, name)) == pytest.approx(ramped * float(full), abs=1e-15), (
                f"{name} at t = {t} s"
            )
            assert float(getattr(stepped, name)) == on * float(full), f"{name}, a step, at {t} s"


def test_the_plant_model_is_the_nominal_before_the_change_and_the_changed_after(config, model):
    change = PlantChange(jnp.asarray(CHANGE_TIME), jnp.asarray(0.0), SHIFT)
    after = convert.plant_model(with_overlay(config, {"simulation": {"plant": AFTER}}))
    for t, expected in (
        (0.0, model),
        (CHANGE_TIME - DT, model),
        (CHANGE_TIME, after),
        (1.0, after),
    ):
        plant = shifted(model, shift_at(change, t))
        for name in ("platform_mass", "viscous_friction", "coulomb_friction"):
            assert float(getattr(plant, name)) == pytest.approx(
                float(getattr(expected, name)), rel=1e-15
            ), f"{name} at t = {t} s"


@pytest.fixture(scope="module")
def runs(config, model):
    """The traces of the closed loop along 0.1 s of the thesis path on four plants, one
    compiled program (`rollout`, the program `hexjax simulate` runs):
    steady, changing at t_c, changing at 0 (the plant after the change from the start), and
    the steady plant with the changed values that a config builds."""
    desired = thesis_path(config, 1.0, duration=DURATION)
    scenario = convert.scenario(config)
    params = convert.controller_params(config.control)
    after = convert.plant_model(with_overlay(config, {"simulation": {"plant": AFTER}}))
    changes = [
        scenario.plant_change,
        PlantChange(jnp.asarray(CHANGE_TIME), jnp.asarray(0.0), SHIFT),
        PlantChange(jnp.asarray(0.0), jnp.asarray(0.0), SHIFT),
        scenario.plant_change,
    ]
    static = dict(plant_of=AnalyticPlant(False), switching=config.control.switching, dt=DT)
    key = jax.random.PRNGKey(0)
    return [
        jax.tree.map(
            np.asarray,
            rollout(
                plant, model, params, desired, scenario._replace(plant_change=c), key, **static
            ),
        ).trace
        for plant, c in zip((model, model, model, after), changes, strict=True)
    ]


def test_the_plant_is_the_steady_one_before_the_change_and_the_changed_one_after(runs):
    steady, changing, from_start, after = runs
    k_c = round(CHANGE_TIME / DT)  # trace row k: the plant read before step k (k dt ≥ t_c: shifted)
    np.testing.assert_array_equal(
        changing.pose[: k_c + 1], steady.pose[: k_c + 1], err_msg="before t_c, the steady plant"
    )
    np.testing.assert_array_equal(changing.tau[: k_c + 1], steady.tau[: k_c + 1])
    moved = np.max(np.abs(tracking.pose_errors(changing.pose[k_c + 1 :], steady.pose[k_c + 1 :])))
    assert moved > MOVED_MM, f"after t_c the changed plant moves otherwise: {moved:.3g} mm"
    assert np.max(np.abs(changing.kp[-1] - steady.kp[-1])) > 0, "the gains adapt otherwise"
    # a change at t = 0 is the plant with the changed payload and friction all along
    np.testing.assert_allclose(from_start.pose, after.pose, rtol=0, atol=1e-12)
    np.testing.assert_allclose(from_start.tau, after.tau, rtol=0, atol=1e-9)
    moved = np.max(np.abs(tracking.pose_errors(after.pose, steady.pose)))
    assert moved > MOVED_MM, f"the changed plant differs from the steady one: {moved:.3g} mm"


RATES = [i for i, (_, name) in enumerate(tune.TUNED) if name in ("kp_rate", "kd_rate")]
# Table 5-4's rates adapt K_p, K_d by ~1e-10 of the loss here (∂L/∂log α ∝ α): the check
# against differences runs where they move it by ~1e-4, the rates 1e6 × Table 5-4's
RAISED = 1e6
STEADY_RATIO = 1e6  # the least ∂L/∂log α on the changing plant over that on the steady one


@pytest.fixture(scope="module")
def rate_derivatives(config, model):
    """``(θ, reference) ↦ (each scenario's loss share (2,), (2, 2) their derivatives along
    log α1 and log α2 by forward mode, the scenarios' metrics)`` on a steady and a changing
    plant along 0.1 s of the thesis path, one compiled program; and the initial θ."""
    desired = thesis_path(config, 1.0, duration=DURATION)
    scenario = convert.scenario(config)
    change = PlantChange(jnp.asarray(CHANGE_TIME), jnp.asarray(0.02), SHIFT)
    scenarios = [scenario, scenario._replace(plant_change=change)]
    batch = tune.Batch(
        *jax.tree.map(
            lambda *leaves: jnp.stack(leaves),
            *[(model, s, desired, jax.random.key(0)) for s in scenarios],
        )
    )
    base = convert.controller_params(config.control)
    controller = C.make_controller(model, "asmc", "tanh")
    weights = convert.tuning_weights(config)

    def shares(theta, initial):
        each, metrics = tune.loss(theta, base, batch, initial, controller, weights, DT)[1]
        return each, metrics

    def push(theta, initial):
        tangents = jnp.eye(len(tune.TUNED))[jnp.asarray(RATES)]
        along = lambda t: jax.jvp(lambda th: shares(th, initial), (theta,), (t,), has_aux=True)
        return jax.vmap(along, out_axes=(None, 0, None))(tangents)

    return jax.jit(push), tune.from_params(base, per_joint=False)


@pytest.mark.expensive  # compiles the forward-mode loss: a minute on 2 cores
@pytest.mark.timeout(600)
def test_the_rates_have_a_gradient_on_a_changing_plant(rate_derivatives):
    push, start = rate_derivatives
    initial = push(start, tune.unit_metrics(2, float))[2]
    steady, changing = np.abs(np.asarray(push(start, initial)[1])).T  # (rates,) each
    assert np.all(changing > STEADY_RATIO * steady), (
        f"|∂L/∂log(α1, α2)| at Table 5-4's rates: {changing} changing, {steady} steady"
    )
    theta = start.at[jnp.asarray(RATES)].add(np.log(RAISED))
    forward = np.asarray(push(theta, initial)[1])[:, 1]  # the changing plant's
    for row, index in enumerate(RATES):
        step = FD_STEP * jnp.eye(len(tune.TUNED))[index]
        above, below = (np.asarray(push(theta + s, initial)[0])[1] for s in (step, -step))
        numeric = (above - below) / (2 * FD_STEP)
        assert forward[row] == pytest.approx(numeric, rel=FD_TOL), (
            f"∂L/∂log {tune.TUNED[index][1]} on the changing plant"
        )
