"""The thesis's trajectory parametrisation and the planner's objectives (SPEC §4–§5).

Objectives and margins are checked against independent recomputations: scipy's B-spline,
finite differences of the closed-form IK, the task-space equation of motion assembled from
`dynamics.mass_matrix` and `dynamics.bias_forces`, and numpy arc lengths.
"""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_less
from scipy.interpolate import BSpline as ScipyBSpline

from hexjax.config import convert
from hexjax.jobs.plan_problem import planning_problem
from hexjax.mechanism import dynamics, kinematics
from hexjax.planning import candidate, trajectory
from tests.helpers import default_config, float64_values

N_SAMPLES = 64
REST_ATOL = 1e-12  # velocity and acceleration at the ends, SI
ARC_RTOL = 1e-3  # trapezoid rule on N_SAMPLES against a dense polyline
FD_STEP = 1e-5  # s, central differences of IK along the spline
FD_RTOL = 1e-5
TORQUE_RTOL = 1e-9


def thesis_case():
    config = default_config()
    spec = config.planner
    return config, jnp.asarray(spec.start.array()), jnp.asarray(spec.target.array())


def random_decision(seed: int, interval=(0.05, 1.0)) -> jax.Array:
    lower, upper = trajectory.decision_bounds((0.01, 1.0), interval)
    return jnp.asarray(np.random.default_rng(seed).uniform(lower, upper))


@functools.lru_cache
def model_and_limits():
    config = default_config()
    return convert.model(config), convert.motion_limits(config)


@functools.partial(jax.jit, static_argnames="n")
def motion_of(model, decision, start, end, n):
    return trajectory.evaluate_motion(model, trajectory.decode(decision, start, end), n)


@pytest.mark.parametrize("seed", range(3))
def test_starts_and_ends_at_rest_at_the_poses(seed):
    _, start, end = thesis_case()
    spline = trajectory.decode(random_decision(seed), start, end)
    duration = float(spline.knots[-1])
    ends = jnp.array([0.0, duration])
    value, first, second = (np.asarray(jax.vmap(s.value)(ends)) for s in _derivatives(spline))
    assert_allclose(value, np.stack([start, end]), atol=1e-15, err_msg="pose at t = 0, t_6")
    assert_allclose(first, 0.0, atol=REST_ATOL, err_msg="velocity at the ends")
    assert_allclose(second, 0.0, atol=REST_ATOL, err_msg="acceleration at the ends")


def _derivatives(spline):
    first = spline.derivative()
    return spline, first, first.derivative()


def test_knots_are_cumulative_intervals():
    _, start, end = thesis_case()
    decision = random_decision(0)
    spline = trajectory.decode(decision, start, end)
    times = np.cumsum(np.asarray(decision[-trajectory.N_INTERVALS :]))
    expected = np.concatenate([np.zeros(6), times[:5], np.full(6, times[5])])
    assert_allclose(spline.knots, expected, rtol=1e-15, err_msg="knots (Eq. 3-11)")


@pytest.mark.parametrize("seed", range(5))
def test_decoding_is_monotone_in_every_coordinate(seed):
    _, start, end = thesis_case()
    spline = trajectory.decode(random_decision(seed), start, end)
    direction = np.sign(np.asarray(end - start))
    ctrl_steps = np.diff(np.asarray(spline.ctrl), axis=0) * direction[None, :]
    assert_array_less(-1e-15, ctrl_steps, err_msg="control points d_0 … d_10 advance")
    ts = jnp.linspace(0.0, spline.knots[-1], 2001)
    pose = np.asarray(jax.vmap(spline.value)(ts))
    assert_array_less(
        -1e-15, np.diff(pose, axis=0) * direction[None, :], err_msg="no retrogression"
    )


def test_increments_set_inner_points_by_their_ratios():
    _, start, end = thesis_case()
    decision = random_decision(1)
    increments = np.asarray(decision[:30]).reshape(6, 5)
    ctrl = np.asarray(trajectory.decode(decision, start, end).ctrl)
    fraction = np.cumsum(increments, axis=1) / increments.sum(axis=1, keepdims=True)
    expected = np.asarray(start)[:, None] + fraction * np.asarray(end - start)[:, None]
    assert_allclose(ctrl[3:8].T, expected, rtol=1e-14, err_msg="d_i = P0 + D_i/D_7 (Pe − P0)")
    scaled = decision.at[:30].multiply(3.0)
    assert_allclose(trajectory.decode(scaled, start, end).ctrl, ctrl, rtol=1e-14, err_msg="scale")


def test_motion_matches_scipy_and_finite_differences():
    config, start, end = thesis_case()
    model, _ = model_and_limits()
    decision = random_decision(2)
    motion = motion_of(model, decision, start, end, N_SAMPLES)
    spline = trajectory.decode(decision, start, end)
    reference = ScipyBSpline(np.asarray(spline.knots), np.asarray(spline.ctrl), 5)
    t = np.asarray(motion.t)
    assert_allclose(t, np.linspace(0, float(spline.knots[-1]), N_SAMPLES), rtol=1e-15)
    for order, ours in enumerate((motion.pose, motion.pose_dot, motion.pose_ddot)):
        assert_allclose(ours, reference(t, order), rtol=1e-10, atol=1e-12, err_msg=f"d^{order}")

    ik = jax.jit(jax.vmap(lambda x: kinematics.inverse_kinematics(model.geometry, x)))
    inner = t[1:-1]
    q_at = [np.asarray(ik(jnp.asarray(reference(inner + k * FD_STEP)))) for k in (-1, 0, 1)]
    q_dot_fd = (q_at[2] - q_at[0]) / (2 * FD_STEP)
    q_ddot_fd = (q_at[2] - 2 * q_at[1] + q_at[0]) / FD_STEP**2
    assert_allclose(motion.q[1:-1], q_at[1], rtol=1e-12, atol=1e-14, err_msg="q")
    scale = np.max(np.abs(q_dot_fd))
    assert_allclose(motion.q_dot[1:-1], q_dot_fd, atol=FD_RTOL * scale, err_msg="q̇")
    scale = np.max(np.abs(q_ddot_fd))
    assert_allclose(motion.q_ddot[1:-1], q_ddot_fd, atol=1e2 * FD_RTOL * scale, err_msg="q̈")


def test_objectives_match_an_independent_recomputation():
    config, start, end = thesis_case()
    model, limits = model_and_limits()
    decision = random_decision(3)
    motion = motion_of(model, decision, start, end, N_SAMPLES)
    length = config.characteristic_length
    f = np.asarray(trajectory.objectives(motion, jnp.asarray(length)))

    spline = trajectory.decode(decision, start, end)
    reference = ScipyBSpline(np.asarray(spline.knots), np.asarray(spline.ctrl), 5)
    dense = reference(np.linspace(0, float(spline.knots[-1]), 20001))
    steps = np.diff(dense, axis=0)
    polyline = np.sum(
        np.sqrt(np.sum(steps[:, :3] ** 2, 1) + length**2 * np.sum(steps[:, 3:] ** 2, 1))
    )

    def task_space_torque(x, x_dot, x_ddot):
        # τ = J⁻ᵀ (M_t Ẍ + h) + F (SPEC §3), assembled from separate pieces of the model.
        wrench = dynamics.mass_matrix(model, x) @ x_ddot + dynamics.bias_forces(model, x, x_dot)
        jac = kinematics.jacobian(model.geometry, x)
        friction = dynamics.friction_torque(model, jac @ x_dot)
        return jnp.linalg.solve(jac.T, wrench) + friction

    tau = jax.jit(jax.vmap(task_space_torque))(motion.pose, motion.pose_dot, motion.pose_ddot)
    assert_allclose(f[0], np.sum(np.asarray(decision[-6:])), rtol=1e-14, err_msg="t_6")
    assert_allclose(f[1], polyline, rtol=ARC_RTOL, err_msg="path length")
    assert_allclose(motion.tau, tau, rtol=TORQUE_RTOL, atol=1e-12, err_msg="τ")
    assert_allclose(f[2], np.mean(np.abs(np.asarray(tau))), rtol=TORQUE_RTOL, err_msg="mean |τ|")


def test_violation_is_the_sum_of_negative_margins():
    _, start, end = thesis_case()
    model, limits = model_and_limits()
    # Short intervals: a fast motion that breaks the speed, acceleration and torque limits.
    decision = random_decision(4, interval=(0.01, 0.02))
    motion = motion_of(model, decision, start, end, N_SAMPLES)
    margins = jax.tree.map(np.asarray, trajectory.margins(model, limits, motion))
    q_dot_max = np.max(np.abs(np.asarray(motion.q_dot)), axis=1)
    assert_allclose(margins.speed, 1 - q_dot_max / float(limits.speed), rtol=1e-14, err_msg="speed")
    expected = sum(np.sum(np.maximum(-m, 0)) for m in margins)
    cv = float(trajectory.constraint_violation(margins))
    assert cv > 0, "a 0.1 s motion must violate the servo limits"
    assert_allclose(cv, expected, rtol=1e-14, err_msg="violation")

    f, cv_direct = jax.jit(lambda d: candidate.evaluate(model, limits, start, end, N_SAMPLES, d))(
        decision
    )
    assert_allclose(cv_direct, cv, rtol=1e-12, err_msg="evaluate's violation")
    assert_allclose(f, trajectory.objectives(motion, limits.pose.characteristic_length), rtol=1e-12)


# Low fidelity (SPEC §8.1) against 1000 uniform samples: the largest errors measured on 600
# random candidates (`benchmarks/bench_fidelity.py`) were 2.5e-5 (path length) and 1.3e-3
# (mean |τ|, whose kinks where a τ_i crosses zero the quadrature does not resolve).
FULL_SAMPLES = 1000
LOW_NODES = 4
LOW_RTOL = {"path_length": 1e-4, "mean_abs_torque_Nm": 5e-3}


def test_quadrature_integrates_a_piecewise_polynomial_exactly():
    _, start, end = thesis_case()
    spline = trajectory.decode(random_decision(5), start, end)
    offsets, w = (np.asarray(a) for a in trajectory.quadrature_rule(spline, 3))
    knots = np.asarray(trajectory.span_ends(spline))
    assert np.all((offsets > 0) & (offsets < np.diff(knots)[:, None])), "nodes inside spans"
    # Degree 5 = 2·3 − 1, different on every span: Σ_j ∫ (t − t_j)^5 over span j.
    exact = np.sum(np.diff(knots) ** 6 / 6)
    assert_allclose(np.sum(w * offsets**5), exact, rtol=1e-13, err_msg="∫ degree 5")
    assert_allclose(np.sum(w), knots[-1], rtol=1e-14, err_msg="∫ 1 dt = t_6")


def test_low_fidelity_motion_is_the_motion_at_its_instants():
    """Sampled span by span, the low-fidelity instants give what `motion_at` gives at them."""
    model, _ = model_and_limits()
    _, start, end = thesis_case()
    spline = trajectory.decode(random_decision(6), start, end)
    low, weights = jax.jit(trajectory.low_fidelity_motion, static_argnums=2)(model, spline, 3)
    knots = np.asarray(trajectory.span_ends(spline))
    n_spans = knots.size - 1
    assert low.t.shape == weights.shape == (n_spans - 1 + 3 * n_spans,)
    assert_allclose(low.t[: n_spans - 1], knots[1:-1], rtol=1e-15, err_msg="inner knots first")
    assert np.all(np.diff(low.t[n_spans - 1 :]) > 0), "then the nodes in order"
    assert_allclose(weights[: n_spans - 1], 0.0, err_msg="knots weigh nothing")
    reference = jax.jit(trajectory.motion_at)(model, spline, low.t)
    for name, ours, theirs in zip(low._fields, low, reference, strict=True):
        scale = np.max(np.abs(theirs))
        assert_allclose(ours, theirs, rtol=0, atol=1e-12 * scale, err_msg=name)


@functools.partial(jax.jit, static_argnames=("n_samples", "n_nodes"))
def _low_and_full(model, limits, start, end, decision, n_samples, n_nodes):
    spline = trajectory.decode(decision, start, end)
    low, _ = trajectory.low_fidelity_motion(model, spline, n_nodes)
    full = trajectory.evaluate_motion(model, spline, n_samples)
    least = [
        jnp.stack([jnp.min(m) for m in trajectory.margins(model, limits, motion)])
        for motion in (low, full)
    ]
    f_low, _ = candidate.evaluate_quadrature(model, limits, start, end, n_nodes, decision)
    f_full, _ = candidate.evaluate(model, limits, start, end, n_samples, decision)
    return f_low, f_full, least[0], least[1]


@pytest.mark.expensive  # ~60 s of compilation; `tests/test_plan.py` checks it at small size
def test_low_fidelity_agrees_with_full_fidelity_on_random_candidates():
    _, start, end = thesis_case()
    model, limits = model_and_limits()
    lower, upper = trajectory.decision_bounds((0.01, 1.0), (0.05, 0.3))  # fast: near limits
    decisions = np.random.default_rng(7).uniform(lower, upper, (24, trajectory.N_DECISION))
    f_low, f_full, least_low, least_full = (
        np.asarray(a)
        for a in jax.lax.map(
            lambda d: _low_and_full(model, limits, start, end, d, FULL_SAMPLES, LOW_NODES),
            jnp.asarray(decisions),
        )
    )
    assert_allclose(f_low[:, 0], f_full[:, 0], rtol=1e-14, err_msg="t_6")
    for i, name in enumerate(trajectory.OBJECTIVE_NAMES[1:], start=1):
        assert_allclose(f_low[:, i], f_full[:, i], rtol=LOW_RTOL[name], err_msg=name)
    assert np.all(least_full > 0), "random candidates of the thesis case are feasible"
    signs = np.sign(least_low) == np.sign(least_full)
    assert np.all(signs), f"constraint signs differ: {np.argwhere(~signs)}"
    # The coarse grid sees no more than the fine one (up to its few instants off the grid).
    assert np.all(least_low >= least_full - 1e-6), "a coarse extremum beyond the fine one"


@pytest.mark.parametrize("fidelity", ["low", "full"])
def test_a_float32_problem_is_evaluated_without_a_float64_value(fidelity):
    planning = planning_problem(default_config())
    problem = planning.problem if fidelity == "low" else planning.exact
    as_float32 = lambda a: a.astype(jnp.float32) if jnp.issubdtype(a.dtype, jnp.floating) else a
    problem = jax.tree.map(as_float32, problem)
    decision = (problem.lower + problem.upper) / 2
    traced = jax.make_jaxpr(lambda x: problem.evaluate(problem.data, x))(decision)
    assert not float64_values(traced), "float64 enters at: " + ", ".join(float64_values(traced)[:4])
    f, cv = jax.eval_shape(lambda x: problem.evaluate(problem.data, x), decision)
    assert (f.dtype, cv.dtype) == (jnp.float32, jnp.float32)
