"""Controllers: the Lyapunov solve, switching functions, SMC torque, adaptive law, config."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg

from hexjax.config import convert
from hexjax.control import controllers as C
from hexjax.control import reference as R
from hexjax.mechanism import dynamics as D

LYAPUNOV_TOL = 1e-10  # residual of P D + Dᵀ P + Q, relative to |Q|
GRADIENT_TOL = 1e-6  # autodiff against central differences, relative
SMC_TOL = 1e-9  # τ_SMC on the reference against inverse dynamics, relative
EPS = 1e-6  # central-difference step


def _error_matrix(omega=5.0, xi=2.0):
    return C.error_dynamics_matrix(jnp.full(6, omega), jnp.full(6, xi))


def test_lyapunov_solution_satisfies_its_equation():
    d = _error_matrix()
    q = jnp.diag(jnp.linspace(0.5, 2.0, 12))
    p = np.asarray(C.solve_lyapunov(d, q))
    residual = np.max(np.abs(p @ d + d.T @ p + q)) / np.max(np.abs(q))
    assert residual < LYAPUNOV_TOL, f"P D + Dᵀ P + Q residual {residual:.2e}"
    assert np.allclose(p, p.T, rtol=0, atol=1e-14), "P symmetric"
    assert np.min(np.linalg.eigvalsh(p)) > 0, "P positive definite (D Hurwitz)"
    # SciPy solves A X + X Aᴴ = Q; with A = Dᵀ and −Q that is our equation.
    expected = scipy.linalg.solve_continuous_lyapunov(np.asarray(d).T, -np.asarray(q))
    np.testing.assert_allclose(p, expected, rtol=1e-10, atol=1e-12, err_msg="P against SciPy")


def test_lyapunov_solution_is_differentiable():
    @jax.jit
    def p2_p3(omega):
        p = C.solve_lyapunov(C.error_dynamics_matrix(omega, jnp.full(6, 2.0)), jnp.eye(12))
        return p[6:].ravel()

    omega = jnp.linspace(3.0, 8.0, 6)
    jac = np.asarray(jax.jacfwd(p2_p3)(omega))
    step = EPS * jnp.eye(6)
    numeric = np.stack(
        [(p2_p3(omega + step[k]) - p2_p3(omega - step[k])) / (2 * EPS) for k in range(6)], axis=1
    )
    error = np.max(np.abs(jac - numeric)) / np.max(np.abs(numeric))
    assert error < GRADIENT_TOL, f"∂[P2 P3]/∂ω, autodiff against differences: {error:.2e}"


def test_switching_functions(model):
    s = jnp.array([-1.0, -0.01, 0.0, 0.005, 0.2, 3.0])
    phi = jnp.full(6, 0.05)
    np.testing.assert_array_equal(C.switch(s, phi, "sign"), np.sign(s), err_msg="sign")
    np.testing.assert_allclose(
        C.switch(s, phi, "saturation"), np.clip(s / 0.05, -1, 1), err_msg="saturation"
    )
    np.testing.assert_allclose(C.switch(s, phi, "tanh"), np.tanh(s / 0.05), err_msg="tanh")
    with pytest.raises(ValueError, match="switching function"):
        C.sliding_mode(model, "relay")


def _reference_sample(config, t=1.3):
    """One sample of the half-size thesis path."""

    @jax.jit
    def sample(times):
        poses = R.sample_path(lambda s: R.thesis_test_path(s, 0.5), times)
        return R.joint_reference(convert.geometry(config), times, *poses)

    return jax.tree.map(lambda x: x[0], sample(jnp.array([t])))


def test_smc_on_the_reference_is_inverse_dynamics(config, model):
    """With zero error, τ_SMC = M̂ q̈_d + Ĉ q̇_d + Ĝ: the nominal inverse dynamics."""
    desired = _reference_sample(config)
    params = convert.controller_params(config.control)
    assert isinstance(params, C.ASMCParams), "default controller is ASMC"
    controller = C.sliding_mode(model, "tanh")
    target = jax.tree.map(
        lambda x: x[0], controller.targets(jax.tree.map(lambda x: x[None], desired))
    )
    update = jax.jit(controller.update, static_argnums=4)
    measurement = C.Measurement(desired.q, desired.q_dot)
    tau, _ = update(params.sliding, C.EmptyState(), measurement, target, 1e-3)
    inverse = jax.jit(D.inverse_dynamics)
    expected = inverse(model, desired.pose, desired.pose_dot, desired.pose_ddot)
    error = np.max(np.abs(tau - expected)) / np.max(np.abs(expected))
    assert error < SMC_TOL, f"τ_SMC against inverse dynamics, relative: {error:.2e}"


def test_adaptive_update_follows_eq_4_37(config):
    """One update: τ = K_p q_e + K_d q̇_e at the old gains, gains stepped by Eq. 4-37."""
    params = convert.controller_params(config.control).adaptive
    controller = C.adaptive_pd()
    state = controller.init(params)
    desired = _reference_sample(config)
    target = C.Target(desired)
    rng = np.random.default_rng(0)
    q_e, q_e_dot = rng.normal(0, 0.01, 6), rng.normal(0, 0.1, 6)
    measurement = C.Measurement(desired.q - q_e, desired.q_dot - q_e_dot)
    dt = 1e-3
    tau, new = controller.update(params, state, measurement, target, dt)
    np.testing.assert_allclose(tau, 5.0 * q_e + 0.005 * q_e_dot, rtol=1e-12, err_msg="τ_adap")
    p = scipy.linalg.solve_continuous_lyapunov(np.asarray(_error_matrix()).T, -np.eye(12))
    weighted = p[6:, :6] @ q_e + p[6:, 6:] @ q_e_dot
    np.testing.assert_allclose(
        new.kp - state.kp, dt * 0.1 * np.outer(weighted, q_e), rtol=1e-9, atol=1e-14, err_msg="ΔK_p"
    )
    np.testing.assert_allclose(
        new.kd - state.kd,
        dt * 0.01 * np.outer(weighted, q_e_dot),
        rtol=1e-9,
        atol=1e-14,
        err_msg="ΔK_d",
    )


def test_table_5_4_defaults(config):
    params = convert.controller_params(config.control)
    expected = dict(
        kp_rate=0.1,
        kd_rate=0.01,
        kp_initial=5.0,
        kd_initial=0.005,
        natural_frequency=5.0,
        damping_ratio=2.0,
    )
    for name, value in expected.items():
        np.testing.assert_array_equal(
            getattr(params.adaptive, name), np.full(6, value), err_msg=f"Table 5-4: {name}"
        )
    smc = convert.controller_params(config.control.model_copy(update={"controller": "smc"}))
    assert isinstance(smc, C.SlidingModeParams), "smc params"
