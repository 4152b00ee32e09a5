"""Identification of the plant from a synthetic recording made by the analytic plant.

The recording is the closed loop's (ASMC along a multi-sine) on a plant whose parameters the
fit is not told: a heavier plate, servo friction, lag and bias, encoder zero offsets. The fit
recovers them tightly from a noise-free recording and within its reported 3 σ from a
quantised, noisy one; its Jacobian matches finite differences; a payload at the plate's COM,
which only adds to the plate's mass, is reported unidentifiable, named with the mass, and so
is a friction whose σ passes its value (`fit.determined`). The fits
share one compiled program (same space, windows and shapes). Instrumental variables remove the
bias least squares has where the regressor answers the noise (a closed loop's torques), on a
linear problem of blocks; the reference's torques, their instruments, are its inverse dynamics.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hexjax.config import convert
from hexjax.control import closed_loop, reference
from hexjax.identification import fit, least_squares, parameters, shooting
from hexjax.mechanism.dynamics import inverse_dynamics

DT = 1e-3  # s
DURATION = 0.4  # s of recording
WINDOWS, WINDOW_STEPS = 5, 20
ENCODER_RESOLUTION = 2 * np.pi / 2**13  # rad, 13 bits a turn
ANGLE_NOISE = 1e-4  # rad
POSE_NOISE = (2e-5, 1e-4)  # m, rad
NOISE_FREE_TOL = 1e-4  # relative error of each identified value from a noise-free recording
JACOBIAN_TOL = 1e-5  # relative to the Jacobian's largest entry
FD_STEP = 1e-6

TRUE = dict(
    platform_mass_scale=1.3,
    viscous_friction=0.05,
    coulomb_friction=0.08,
    torque_lag=0.004,
    torque_bias=0.05,
    encoder_offset=np.radians([0.10, -0.20, 0.15, 0.05, -0.10, 0.20]),
)
SPACE = (
    parameters.Free("platform_mass_scale", 0.2, 5.0),
    parameters.Free("payload_mass", 0.0, 5.0),
    parameters.Free("viscous_friction", 0.0, 1.0, shared=True),
    parameters.Free("coulomb_friction", 0.0, 1.0, shared=True),
    parameters.Free("torque_lag", 1e-4, 0.1),
    parameters.Free("torque_bias", -1.0, 1.0),
    parameters.Free("encoder_offset", -0.02, 0.02),
)


@pytest.fixture(scope="module")
def nominal(config):
    return convert.model(config)


@pytest.fixture(scope="module")
def start(nominal):
    return parameters.nominal_parameters(nominal, torque_lag=0.01)


@pytest.fixture(scope="module")
def truth(start):
    return start.replace(
        **{
            name: jnp.broadcast_to(jnp.asarray(v), np.shape(getattr(start, name)))
            for name, v in TRUE.items()
        }
    )


@pytest.fixture(scope="module")
def run(config, nominal, truth):
    """The closed loop on the true plant: its trace (true angles and pose, commanded torques)."""
    t = jnp.arange(round(DURATION / DT)) * DT
    path = lambda tt: reference.multisine_path(tt, seed=3, scale=0.6)
    desired = reference.joint_reference(nominal.geometry, t, *reference.sample_path(path, t))
    plant = closed_loop.analytic_plant(parameters.plant_model(truth, nominal), unroll_stages=False)
    scenario = convert.scenario(config)._replace(
        torque_lag=truth.torque_lag, torque_bias=truth.torque_bias
    )
    params = convert.controller_params(config.control)
    loop = jax.jit(lambda: closed_loop.closed_loop(
        plant, convert.controller(config), params, desired, scenario, jax.random.PRNGKey(0), DT
    ))  # fmt: skip
    rollout = loop()
    assert not bool(rollout.diverged)
    return rollout.trace


def recording(trace, truth, noisy: bool) -> shooting.Recording:
    """The encoders' reading of the true angles (zero offsets, and if `noisy` 13-bit
    quantisation and noise) and the pose (with noise if `noisy`)."""
    q = trace.q + truth.encoder_offset[None]
    pose = trace.pose
    if noisy:
        keys = jax.random.split(jax.random.PRNGKey(7), 2)
        q = ENCODER_RESOLUTION * jnp.round(q / ENCODER_RESOLUTION)
        q = q + ANGLE_NOISE * jax.random.normal(keys[0], q.shape)
        scale = jnp.repeat(jnp.asarray(POSE_NOISE), 3)
        pose = pose + scale[None] * jax.random.normal(keys[1], pose.shape)
    return shooting.Recording(q=q, tau=trace.tau, pose=pose)


def settings(noisy: bool) -> fit.Settings:
    angle = np.hypot(ENCODER_RESOLUTION / np.sqrt(12), ANGLE_NOISE) if noisy else 1e-4
    position, orientation = POSE_NOISE if noisy else (1e-5, 1e-4)
    noise = shooting.Noise(*map(jnp.asarray, (angle, position, orientation)))
    return fit.Settings(WINDOW_STEPS, WINDOWS, iterations=25, noise=noise)


def true_values(truth, names):
    values = {}
    for free in SPACE:
        value = np.ravel(getattr(truth, free.name))
        for name in parameters.coordinate_names((free,), truth):
            values[name] = value[int(name.split(".")[1]) - 1] if "." in name else value[0]
    return np.array([values[name] for name in names])


@pytest.fixture(scope="module")
def noise_free(nominal, start, run, truth):
    rec = recording(run, truth, noisy=False)
    return fit.identify(nominal, (rec,), SPACE, start, settings(False), DT)


def test_noise_free_recording_is_fitted_tightly(noise_free, truth, start, nominal):
    out = noise_free
    expected = true_values(truth, out.names)
    ok = out.identified
    assert ok.sum() >= len(out.names) - 2, f"identified: {dict(zip(out.names, ok, strict=True))}"
    error = np.abs(out.values - expected) / np.maximum(np.abs(expected), 1e-3)
    bad = {
        n: (v, e)
        for n, v, e, err, k in zip(out.names, out.values, expected, error, ok, strict=True)
        if k and err > NOISE_FREE_TOL
    }
    assert not bad, f"(fitted, true) beyond {NOISE_FREE_TOL:g}: {bad}"
    fitted_mass = parameters.plant_model(out.params, nominal).platform_mass
    true_mass = parameters.plant_model(truth, nominal).platform_mass
    np.testing.assert_allclose(
        fitted_mass, true_mass, rtol=NOISE_FREE_TOL, err_msg="plate + payload mass"
    )


def test_a_payload_at_the_plate_com_is_reported_unidentifiable(noise_free):
    """Scale × m_p + payload is all the data see: both get no confident value, and the
    weakest direction is named by the two."""
    out = noise_free
    names = dict(zip(out.names, out.identified, strict=True))
    assert not names["payload_mass"] and not names["platform_mass_scale"]
    weakest = out.unidentified[0]
    assert {name for name, _ in weakest.components[:2]} == {"payload_mass", "platform_mass_scale"}
    assert np.isinf(out.errors[out.names.index("payload_mass")])


def test_a_non_negative_parameter_of_sigma_above_its_value_is_not_determined():
    """Within its span, a friction of σ ten times its value is no value; a signed bias near 0
    and a lag (a log coordinate: its σ already relative) are judged by the span alone."""
    names = ["viscous_friction", "viscous_friction", "torque_bias", "torque_lag"]
    values = np.array([0.006, 0.05, 0.001, 0.004])
    errors = np.array([0.062, 0.003, 0.03, 0.0004])
    errors_z = np.array([0.062, 0.003, 0.03, 0.1])
    lower, span = np.array([0.0, 0.0, -2.0, np.log(1e-4)]), np.array([2.0, 2.0, 4.0, 7.6])
    ok = fit.determined(values, errors, errors_z, lower, span, names, spread=0.1)
    assert ok.tolist() == [False, True, True, True]
    assert not fit.determined(values, errors, 10 * span, lower, span, names, spread=0.1).any()


def test_noisy_quantised_recording_lies_within_three_sigma(nominal, start, run, truth):
    rec = recording(run, truth, noisy=True)
    out = fit.identify(nominal, (rec,), SPACE, start, settings(True), DT)
    expected = true_values(truth, out.names)
    ok = out.identified
    for must in ("torque_lag", "encoder_offset.1"):
        assert ok[out.names.index(must)], f"{must} not identified"
    # 0.4 s determine no friction: σ above the value (0.069 ± 0.098 N·m) is reported so
    coulomb = out.names.index("coulomb_friction")
    assert out.errors[coulomb] > out.values[coulomb] and not ok[coulomb], "Coulomb unknown"
    z = np.abs(out.values - expected) / out.errors
    outside = {
        n: (v, e, s)
        for n, v, e, s, zz, k in zip(
            out.names, out.values, expected, out.errors, z, ok, strict=True
        )
        if k and zz > 3
    }
    assert not outside, f"(fitted, true, σ) outside 3 σ: {outside}"
    assert 0.5 < out.residual_scale < 2.0, "whitened residual RMS against the noise given"


def test_jacobian_matches_finite_differences(nominal, start, run, truth):
    rec = recording(run, truth, noisy=False)
    residuals, states, _, data = fit._problem(nominal, (rec,), SPACE, start, settings(False), DT)
    z = parameters.to_coordinates(SPACE, start) + 0.01
    lin = jax.jit(lambda z, s: least_squares.linearise(residuals, z, s, data))(z, states)
    f = jax.jit(lambda z, s: residuals(z, s, data))
    for i in range(z.size):
        dz = jnp.zeros_like(z).at[i].set(FD_STEP)
        fd = (f(z + dz, states) - f(z - dz, states)) / (2 * FD_STEP)
        scale = np.max(np.abs(lin.global_jacobian[..., i])) + 1e-12
        np.testing.assert_allclose(
            lin.global_jacobian[..., i] / scale,
            fd / scale,
            atol=JACOBIAN_TOL,
            err_msg=f"∂r/∂z[{i}]",
        )
    for j in range(shooting.STATE_SIZE):
        ds = jnp.zeros(shooting.STATE_SIZE).at[j].set(FD_STEP)
        fd = (f(z, states + ds[None]) - f(z, states - ds[None])) / (2 * FD_STEP)
        scale = np.max(np.abs(lin.local_jacobian[..., j])) + 1e-12
        np.testing.assert_allclose(
            lin.local_jacobian[..., j] / scale, fd / scale, atol=JACOBIAN_TOL, err_msg=f"∂r/∂s[{j}]"
        )


def test_coordinates_round_trip_and_keep_the_inertia_physical(start, nominal):
    z = parameters.to_coordinates(SPACE, start)
    back = parameters.from_coordinates(SPACE, z, start)
    for name in TRUE:
        np.testing.assert_allclose(
            getattr(back, name), getattr(start, name), rtol=1e-12, err_msg=name
        )
    space = (parameters.Free("platform_moments", 1e-6, 1.0),)
    moments = parameters.from_coordinates(space, jnp.asarray([-3.0, 0.5, -9.0]), start)
    inertia = np.linalg.eigvalsh(
        np.asarray(parameters.plant_model(moments, nominal).platform_inertia)
    )
    assert np.all(inertia > 0), inertia
    assert inertia[0] + inertia[1] >= inertia[2] * (1 - 1e-12), f"triangle inequality: {inertia}"


def test_plant_model_is_the_simulated_plants_for_a_payload_at_the_com(start, nominal):
    """A payload at the plate's COM adds its mass and no inertia (`convert.plant_model`)."""
    params = start.replace(platform_mass_scale=jnp.asarray(1.5), payload_mass=jnp.asarray(0.8))
    model = parameters.plant_model(params, nominal)
    np.testing.assert_allclose(model.platform_mass, 1.5 * nominal.platform_mass + 0.8, rtol=1e-12)
    # the thin plate's normal second moment, 0, is floored at 1e-6 kg·m² (`nominal_parameters`)
    np.testing.assert_allclose(model.platform_inertia, nominal.platform_inertia, atol=2e-6)
    offset = start.replace(
        payload_mass=jnp.asarray(1.0), payload_position=jnp.asarray([0.1, 0.0, 0.0])
    )
    moved = parameters.plant_model(offset, nominal)
    mass = nominal.platform_mass + 1.0
    np.testing.assert_allclose(moved.platform_com, [1.0 * 0.1 / mass, 0, 0], rtol=1e-12)
    # parallel axes: I_zz grows by the reduced mass × distance² (the floor leaves I_zz alone)
    reduced = float(nominal.platform_mass) * 1.0 / float(mass)
    np.testing.assert_allclose(
        moved.platform_inertia[2, 2], nominal.platform_inertia[2, 2] + reduced * 0.01, rtol=1e-12
    )


def test_correlation_time_of_white_and_of_correlated_residuals():
    """≈ 1 for white residuals; ≈ (1 + φ) / (1 − φ) for an AR(1) sequence of coefficient φ."""
    rng = np.random.default_rng(0)
    white = rng.normal(size=(200, 400, 2))
    assert abs(fit.correlation_time(white) - 1.0) < 0.1
    phi, ar = 0.6, np.zeros_like(white)
    for t in range(1, white.shape[1]):
        ar[:, t] = phi * ar[:, t - 1] + white[:, t]
    expected = (1 + phi) / (1 - phi)
    np.testing.assert_allclose(fit.correlation_time(ar), expected, rtol=0.1)


def blocks_with_a_regressor_answering_the_noise(blocks=20, samples=500, gain=2.0):
    """A linear problem of blocks, `r_w = z u_w + s_w − y_w` with `y_w = gain u_w + c_w + e_w`,
    whose regressor answers the noise, `u = u₀ + e` (as a closed loop's torques answer its
    encoders' errors): the data (u, y), the instrument's (u₀, y) and the block offsets c."""
    rng = np.random.default_rng(0)
    u0, e = rng.normal(size=(2, blocks, samples))
    offsets = rng.normal(size=(blocks, 1))
    u = u0 + e
    y = gain * u + offsets + e
    residuals = lambda z, s, data: z[0] * data[0] + s - data[1]
    return residuals, (jnp.asarray(u), jnp.asarray(y)), (jnp.asarray(u0), jnp.asarray(y)), offsets


def test_instrumental_variables_remove_least_squares_bias_of_a_regressor_answering_the_noise():
    """Least squares' gain is off by cov(u, e) / var(u) = ½; the instrument u₀'s is not."""
    gain = 2.0
    residuals, data, instrument, offsets = blocks_with_a_regressor_answering_the_noise(gain=gain)
    z, s = jnp.zeros(1), jnp.zeros((offsets.shape[0], 1))
    bounds = np.array([-10.0]), np.array([10.0])
    ls = least_squares.levenberg_marquardt(residuals, z, s, *bounds, data)
    iv, _ = least_squares.instrumental_variables(
        residuals, jnp.asarray(ls.z), jnp.asarray(ls.s), *bounds, data, instrument
    )
    assert ls.z[0] - gain > 0.4, f"least squares' gain {ls.z[0]:.4f}, expected about {gain + 0.5}"
    np.testing.assert_allclose(iv.z[0], gain, atol=0.05, err_msg="instrumental gain")
    np.testing.assert_allclose(iv.s, offsets, atol=0.2, err_msg="instrumental block offsets")


def test_information_of_the_jacobian_as_its_own_instrument_is_least_squares():
    """With Z = J the instrumental covariance `R⁻¹ ẐᵀẐ R⁻ᵀ` is least squares' `R⁻¹`; with
    another Z it is at least as large (Z's estimate is no more precise than J's)."""
    rng = np.random.default_rng(1)
    a, b, za, zb = (jnp.asarray(rng.normal(size=(4, 30, k))) for k in (3, 2, 3, 2))
    r = jnp.asarray(rng.normal(size=(4, 30)))
    lin = least_squares.Linearisation(r, a, b)
    plain = least_squares.information(lin)
    np.testing.assert_allclose(
        least_squares.information(lin, lin), plain, rtol=1e-10, err_msg="Z = J"
    )
    other = least_squares.information(lin, least_squares.Linearisation(r, a + 0.5 * za, b + zb))
    gap = np.linalg.eigvalsh(np.asarray(plain - other))
    assert gap.min() > -1e-9 * np.abs(gap).max(), f"J's information less than Z's: {gap}"


def test_reference_torques_are_the_inverse_dynamics_of_the_sampled_reference(nominal):
    """On a pose quadratic in time from home the central differences are exact: away from the
    ends, the torques are the inverse dynamics at the pose's own rate and acceleration."""
    t = jnp.arange(12) * DT
    rate, acceleration = jnp.array([0.02, -0.01, 0.03, 0.1, -0.05, 0.2]), jnp.full(6, 0.5)
    poses = t[:, None] * rate[None] + 0.5 * t[:, None] ** 2 * acceleration[None]
    torques = shooting.reference_torques(nominal, poses, DT)
    exact = jax.vmap(lambda x, v: inverse_dynamics(nominal, x, v, acceleration))(
        poses, rate[None] + t[:, None] * acceleration[None]
    )
    np.testing.assert_allclose(
        torques[2:-2], exact[2:-2], rtol=1e-6, atol=1e-9, err_msg="interior reference torques"
    )
