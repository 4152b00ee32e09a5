"""The closed loop on the analytic plant: tracking, robustness to mass, chattering, divergence,
adaptive-law quadrature, sensors, and the run files written from a rollout.

The runs share one compile: a vmapped batch over (plant mass, controller params, scenario)
along the case-1 path.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from hexjax.config import convert
from hexjax.control import closed_loop as CL
from hexjax.control import controllers as C
from hexjax.jobs import simulate_report as report
from hexjax.mechanism.kinematics import UnreachablePoseError

from .helpers import thesis_path

DT = 1e-3  # s
THESIS_WORST_RMSE_MM = 0.4319  # case 1, Y axis (thesis Table 5-5)
MASS_FACTOR = 5.0  # case 2
ROBUST_SWITCHING_GAIN = 12.0  # N·m, above the 5 Mp model error along the path
BOUNDED_ERROR_MM = 20.0  # the 5 Mp run's worst max position error must stay below this
# K(t) − K(0) from the scan against quadratures of the logged errors, relative to its range:
EULER_TOL = 1e-6  # the controller's own rule (forward Euler); rounding of 10⁴ sums onto K ≈ 5
TRAPEZOID_TOL = 2e-2  # an independent rule; differs by O(dt) where q̇_e chatters
SUMMARY_TOL = 1e-7  # summary.json against trajectory.csv, relative
RUNS = ("nominal", "5 Mp", "unstable")


@pytest.fixture(scope="module")
def case1_path(config):
    """The thesis test path, shrunk to 0.8 if the current geometry cannot reach it whole."""
    for scale in (1.0, 0.8):
        try:
            return scale, thesis_path(config, scale)
        except UnreachablePoseError:
            continue
    pytest.fail("the thesis test path at 0.8 of its size is out of reach")


@pytest.fixture(scope="module")
def runs(config, model, case1_path):
    """Nominal ASMC, ASMC on a 5 Mp plant with disturbance, and a deliberately unstable set."""
    _, desired = case1_path
    params = convert.controller_params(config.control)
    scenario = convert.scenario(config)
    # 5 Mp needs 14 N·m on this path against the servo's 8.4 N·m, and its model error reaches
    # ~11 N·m: saturation lifted and the switching gain set above that bound (the SMC design
    # rule, K > |Δτ|), so that the run tests robustness to the mass, not the servo's size.
    heavy = scenario._replace(disturbance_amplitude=jnp.asarray(0.2), torque_limit=jnp.asarray(1e3))
    robust = params._replace(
        sliding=params.sliding._replace(
            switching_gain=jnp.full(6, ROBUST_SWITCHING_GAIN), boundary_layer=jnp.full(6, 1.0)
        )
    )
    unstable = params._replace(sliding=params.sliding._replace(surface_slope=jnp.full(6, -20.0)))
    stack = lambda *trees: jax.tree.map(lambda *x: jnp.stack(x), *trees)
    masses = model.platform_mass * jnp.array([1.0, MASS_FACTOR, 1.0])

    @jax.jit
    def batch(masses, params, scenarios, desired):
        def one(mass, p, scenario):
            plant = CL.analytic_plant(model.replace(platform_mass=mass))
            controller = C.make_controller(model, "asmc", config.control.switching)
            return CL.closed_loop(plant, controller, p, desired, scenario, jax.random.key(0), DT)

        return jax.vmap(one)(masses, params, scenarios)

    out = batch(masses, stack(params, robust, unstable), stack(scenario, heavy, scenario), desired)
    out = jax.tree.map(np.asarray, out)
    desired = jax.tree.map(np.asarray, desired)
    return {name: jax.tree.map(lambda x, i=i: x[i], out) for i, name in enumerate(RUNS)}


def _summary(case1_path, rollout):
    return report.summarize(jax.tree.map(np.asarray, case1_path[1]), rollout, DT)


@pytest.mark.timeout(240)
def test_asmc_tracks_the_case1_path(case1_path, runs):
    scale, _ = case1_path
    summary = _summary(case1_path, runs["nominal"])
    worst = max(summary["rmse"], key=summary["rmse"].get)
    assert not summary["diverged"], "nominal ASMC run diverged"
    assert summary["rmse"][worst] < THESIS_WORST_RMSE_MM, (
        f"worst-axis RMSE {worst} = {summary['rmse'][worst]:.4f} mm (path × {scale}), "
        f"thesis {THESIS_WORST_RMSE_MM} mm"
    )


def test_five_times_plate_mass_stays_bounded(case1_path, runs):
    summary = _summary(case1_path, runs["5 Mp"])
    assert not summary["diverged"], f"5 Mp run diverged at {summary['diverged_at_s']} s"
    worst = max(summary["max_error"][k] for k in report.AXIS_KEYS[:3])
    assert worst < BOUNDED_ERROR_MM, f"5 Mp worst max position error {worst:.3f} mm"


def test_unstable_gains_are_reported_as_diverged(case1_path, runs):
    rollout = runs["unstable"]
    summary = _summary(case1_path, rollout)
    assert summary["diverged"], "Λ < 0 must diverge"
    assert 0 < summary["diverged_at_s"] < 10.0, f"diverged at {summary['diverged_at_s']} s"
    finite = all(np.all(np.isfinite(leaf)) for leaf in jax.tree.leaves(rollout.trace))
    assert finite, "a diverged run's trace holds its last healthy state, no NaN"
    after = rollout.trace.pose[int(rollout.diverged_step) + 1 :]
    assert np.all(after == after[:1]), "the plant state is frozen after divergence"


def test_adaptive_gains_match_direct_quadrature(config, case1_path, runs):
    """K(t) = K(0) + α ∫ (P2 q_e + P3 q̇_e) q_eᵀ dt (Eq. 4-38), diagonals, by the trapezoid rule.

    On the 5 Mp run, whose errors move the gains well above rounding.
    """
    _, desired = case1_path
    trace = runs["5 Mp"].trace
    q_e = np.asarray(desired.q) - trace.q
    q_e_dot = np.asarray(desired.q_dot) - trace.q_dot
    spec = config.control
    omega, xi = spec.natural_frequency, spec.damping_ratio
    d = np.block(
        [[np.zeros((6, 6)), np.eye(6)], [-(omega**2) * np.eye(6), -2 * xi * omega * np.eye(6)]]
    )
    p = scipy.linalg.solve_continuous_lyapunov(d.T, -spec.lyapunov_weight * np.eye(12))
    weighted = q_e @ p[6:, :6].T + q_e_dot @ p[6:, 6:].T
    t = np.asarray(desired.t)
    for name, rate, error, gains in [
        ("K_p", spec.kp_rate, q_e, trace.kp),
        ("K_d", spec.kd_rate, q_e_dot, trace.kd),
    ]:
        integrand = rate * weighted * error
        increment = gains[1:] - gains[0]
        for rule, expected, tol in [
            ("left rectangles", np.cumsum(integrand[:-1], axis=0) * DT, EULER_TOL),
            (
                "trapezoids",
                scipy.integrate.cumulative_trapezoid(integrand, t, axis=0),
                TRAPEZOID_TOL,
            ),
        ]:
            scale = np.max(np.abs(expected))
            assert scale > 0, f"{name} adapts"
            error_rel = np.max(np.abs(increment - expected)) / scale
            assert error_rel < tol, f"{name}(t) − {name}(0) against {rule}: {error_rel:.2e}"


@pytest.mark.timeout(240)
def test_sign_smc_chatters_more_than_asmc(config, model, case1_path, runs):
    _, desired = case1_path
    params = convert.controller_params(config.control).sliding
    run = jax.jit(
        lambda p, desired: CL.closed_loop(
            CL.analytic_plant(model),
            C.sliding_mode(model, "sign"),
            p,
            desired,
            convert.scenario(config),
            jax.random.key(0),
            DT,
        )
    )
    smc = _summary(case1_path, jax.tree.map(np.asarray, run(params, desired)))
    asmc = _summary(case1_path, runs["nominal"])
    assert smc["chattering"] > 5 * asmc["chattering"], (
        f"chattering SMC (sign) {smc['chattering']:.4g} against ASMC {asmc['chattering']:.4g} N·m/s"
    )


def test_summary_equals_trajectory_csv(case1_path, runs, tmp_path):
    _, desired = case1_path
    desired = jax.tree.map(np.asarray, desired)
    for name in ("nominal", "unstable"):
        rollout = runs[name]
        result = report.RunResult(
            desired, rollout, DT, report.summarize(desired, rollout, DT), 0.0, 0.0
        )
        out = tmp_path / name.replace(" ", "")
        out.mkdir()
        summary = report.write_run(out, result, name)
        table = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
        assert len(table) == desired.t.shape[0], "one row per control step"
        steps = int(round(summary["diverged_at_s"] / DT)) if summary["diverged"] else len(table)
        rows = table[:steps]
        for k, axis in enumerate(("x", "y", "z", "roll", "pitch", "yaw")):
            scale = 1e3 if k < 3 else 180 / np.pi
            error = (rows[axis] - rows[f"{axis}_des"]) * scale
            key = report.AXIS_KEYS[k]
            for metric, value in (
                ("rmse", np.sqrt(np.mean(error**2))),
                ("max_error", np.max(np.abs(error))),
            ):
                assert summary[metric][key] == pytest.approx(value, rel=SUMMARY_TOL, abs=1e-8), (
                    f"{name}: {metric} {key} against trajectory.csv"
                )
        tau = np.stack([rows[f"tau{i}"] for i in range(1, 7)], axis=1)
        chattering = np.sum(np.abs(np.diff(tau, axis=0))) / (steps * DT)
        assert summary["chattering"] == pytest.approx(chattering, rel=1e-6), f"{name}: chattering"
        assert summary["max_abs_torque_Nm"] == pytest.approx(np.max(np.abs(tau)), rel=1e-9)
        for png in ("path_3d", "pose_tracking", "joints", "servo1", "gains"):
            assert (out / f"{png}.png").stat().st_size > 0, f"{png}.png written"


def test_encoders_quantise_and_add_noise(config):
    scenario = convert.scenario(config)
    reading = CL.PlantReading(
        pose=jnp.zeros(6),
        q=jnp.linspace(-0.5, 0.5, 6),
        q_dot=jnp.ones(6),
        healthy=jnp.asarray(True),
    )
    noise = jax.random.normal(jax.random.key(0), (2, 6))
    ideal = CL.encoders(scenario, reading, noise)
    np.testing.assert_array_equal(ideal.q, reading.q, err_msg="ideal encoder angles")
    resolution = 2 * np.pi / 4096  # a 12-bit encoder
    coarse = CL.encoders(scenario._replace(encoder_resolution=resolution), reading, noise)
    np.testing.assert_allclose(
        coarse.q,
        resolution * np.round(np.asarray(reading.q) / resolution),
        rtol=0,
        atol=1e-15,
        err_msg="quantised angles",
    )
    offset = jnp.asarray(np.radians([0.1, -0.2, 0.15, 0.05, -0.1, 0.2]))
    zeroed = scenario._replace(encoder_resolution=resolution, encoder_offset=offset)
    np.testing.assert_allclose(
        CL.encoders(zeroed, reading, noise).q,
        resolution * np.round((np.asarray(reading.q) + np.asarray(offset)) / resolution),
        rtol=0,
        atol=1e-15,
        err_msg="an encoder reads from its own zero, then quantises",
    )
    # The quantised angle's derivative is straight-through: that of the angle itself, in
    # both modes, where the rounding's own is zero.
    read = lambda q: (
        CL.encoders(
            scenario._replace(encoder_resolution=resolution), reading._replace(q=q), noise
        ).q
    )
    np.testing.assert_array_equal(jax.jacfwd(read)(reading.q), np.eye(6), err_msg="forward")
    np.testing.assert_array_equal(jax.jacrev(read)(reading.q), np.eye(6), err_msg="reverse")
    sigma = 1e-3
    noisy = jax.vmap(
        lambda z: CL.encoders(scenario._replace(encoder_noise=sigma), reading, z).q - reading.q
    )(jax.random.normal(jax.random.key(1), (4000, 2, 6)))
    assert np.std(noisy) == pytest.approx(sigma, rel=0.05), "angle noise σ"
