"""The excitation design (`hexjax identify --design-excitation`): its B-spline, its
information against a dense reference, the run folder, and bad input named.

The spline rests at its rest pose at both ends and stays in the workspace box for any
decision in its bounds; the information's Schur-eliminated Gauss–Newton matrix equals the
parameter block's inverse of the whole normal matrix (states and parameters together,
assembled densely by `jax.jacfwd`); a tiny design writes a motion within the limits, whose
information is at least its first swarm's best. The last two compile the information's
programs (minutes on the 2 cores): `-m expensive`.
"""

import functools
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import yaml

from hexjax import cli
from hexjax.config import convert, load_config
from hexjax.identification import excitation
from hexjax.identification.shooting import Recording
from hexjax.jobs import excitation as excitation_job
from hexjax.jobs import simulate as simulate_job
from hexjax.jobs.plan_outputs import TRAJECTORY_COLUMNS
from hexjax.planning.bspline import sample
from hexjax.planning.trajectory import Margins

from .helpers import DEFAULT_CONFIG, printed

REST_TOL = 1e-12  # m, rad: the spline's ends at the rest pose, at rest
SCHUR_TOL = 1e-7  # relative: the eliminated matrix against the dense normal matrix's block
TINY = {
    "fit": ["torque_lag", "torque_bias"],
    "window_s": 0.01,
    "windows": 2,
    "use_pose": False,
    "excitation": {
        "duration_s": 0.1,
        "control_points": 2,
        "amplitude": 0.02,
        "margin": 0.05,
        "particles": 2,
        "iterations": 1,
    },
}


def config_file(tmp_path, identify: dict) -> str:
    data = yaml.safe_load(DEFAULT_CONFIG.read_text())
    data["identify"] = identify
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return config_file(tmp_path_factory.mktemp("excitation"), TINY)


def test_the_spline_rests_at_its_ends_and_stays_in_the_box(config):
    limits = convert.motion_limits(config)
    rest = np.array([0.01, -0.02, 0.0, 0.0, np.radians(2.0), 0.0])
    required = Margins(*(0.0,) * 8)
    motion = excitation.Excitation(
        convert.model(config), limits, jnp.asarray(rest), required, jnp.asarray(2.0)
    )
    lower, upper = excitation.decision_bounds(limits, rest, n_inner=4, amplitude=0.9)
    box = np.asarray(limits.box)
    assert lower.shape == (24,), "four inner points of six coordinates"
    rng = np.random.default_rng(0)
    t = jnp.linspace(0.0, 2.0, 2001)
    spline_of = jax.jit(lambda decision: excitation.spline(motion, decision))
    sample_at = jax.jit(lambda spline: sample(spline, t))
    half = 0.5 * (box[:, 1] - box[:, 0])
    for corner in (lower, upper, rng.uniform(lower, upper)):
        spline = spline_of(jnp.asarray(corner))
        inner = np.asarray(spline.ctrl[3:-3])
        assert inner.shape == (4, 6)
        assert np.all(np.abs(inner - rest) <= 0.9 * half + 1e-12), "within ± 0.9 half-widths"
        pose, velocity, acceleration = map(np.asarray, sample_at(spline))
        ends = (("pose", pose, rest), ("velocity", velocity, 0), ("acceleration", acceleration, 0))
        for name, x, value in ends:
            np.testing.assert_allclose(x[0], value, atol=REST_TOL, err_msg=f"{name} at the start")
            np.testing.assert_allclose(x[-1], value, atol=REST_TOL, err_msg=f"{name} at the end")
        assert np.all(pose >= box[:, 0] - REST_TOL) and np.all(pose <= box[:, 1] + REST_TOL)


@pytest.mark.expensive  # compiles the shooting Jacobian twice: 160 s on the loaded 2 cores
def test_the_information_is_the_dense_normal_matrix_eliminated(tiny):
    """F = (JᵀJ)⁻¹'s parameter block, inverted: the windows' states eliminated, as the fit
    reports its errors; and log det(S F S + I) as numpy's."""
    design = excitation_job.design_problem(load_config(tiny))
    info, motion = design.info, design.excitation
    decision = jnp.asarray(np.random.default_rng(1).uniform(design.lower, design.upper))
    moving = excitation.motion(motion, decision, design.dt, design.n_samples)
    matrix = np.asarray(jax.jit(functools.partial(excitation.gauss_newton, info))(moving))
    starts = info.windows.starts
    states = jnp.concatenate([moving.pose[starts], moving.pose_dot[starts]], axis=1)
    recording = (Recording(q=moving.q, tau=moving.tau),)
    n = info.z.size
    flat = lambda p: info.residuals(p[:n], p[n:].reshape(states.shape), recording).ravel()
    jac = np.asarray(jax.jit(jax.jacfwd(flat))(jnp.concatenate([info.z, states.ravel()])))
    dense = np.linalg.inv(np.linalg.inv(jac.T @ jac)[:n, :n])
    np.testing.assert_allclose(matrix, dense, rtol=SCHUR_TOL, err_msg="Gauss–Newton matrix F")
    scaled = matrix * np.outer(info.span, info.span) + np.eye(n)
    np.testing.assert_allclose(
        excitation.log_information(matrix, info.span),
        np.linalg.slogdet(scaled)[1],
        rtol=1e-12,
        err_msg="log det(S F S + I)",
    )


@pytest.mark.expensive  # compiles the swarm's evaluation of the information: minutes
@pytest.mark.timeout(1800)
def test_the_default_excitation_is_the_multisine_simulate_records(config):
    """summary.json's default excitation is the path `hexjax simulate` records, band and all."""
    band = tuple(4 * f for f in config.simulation.multisine_band)
    update = dict(reference="multisine", multisine_seed=3, multisine_band=band, duration=0.2)
    case = config.model_copy(update={"simulation": config.simulation.model_copy(update=update)})
    recorded = simulate_job.build_reference(case)
    n = recorded.t.shape[0]
    dt = case.simulation.time_step
    default = excitation_job._default_motion(case, convert.model(case), dt, n)
    np.testing.assert_allclose(default.pose, recorded.pose, atol=1e-12, err_msg="pose")
    np.testing.assert_allclose(default.q_dot, recorded.q_dot, atol=1e-9, err_msg="crank speed")


def test_design_excitation_writes_a_motion_within_the_limits(tmp_path, tiny, capsys):
    out = tmp_path / "run"
    status = cli.main(["identify", "--design-excitation", "--config", tiny, "--out", str(out)])
    assert status == 0, printed(capsys)
    summary = json.loads((out / "summary.json").read_text())
    designed = summary["designed"]
    margins = designed["least_margins"]
    assert all(m >= 0 for m in margins.values()), margins
    for servo in ("speed", "acceleration", "torque"):
        assert margins[servo] >= TINY["excitation"]["margin"], (servo, margins)
    assert set(designed["predicted_sigma"]) == {"torque_lag", "torque_bias"}
    assert np.isfinite(designed["log_information"])
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert tuple(header) == TRAJECTORY_COLUMNS, "the columns of hexjax plan's trajectory.csv"
    rows = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(rows[[0, -1], 0], [0.0, 0.1], atol=1e-12, err_msg="t")
    np.testing.assert_allclose(rows[[0, -1], 1:7], 0.0, atol=1e-9, err_msg="rests at home")
    assert (out / "joint_space.png").stat().st_size > 0
    assert "designed" in printed(capsys)
    # the swarm's first iteration alone: the design's information is at least its best
    first = dict(TINY, excitation=dict(TINY["excitation"], iterations=0))
    start = excitation_job.run(load_config(config_file(tmp_path, first)), tmp_path)
    assert designed["log_information"] >= start["designed"]["log_information"]


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["identify", "--design-excitation", "rec.csv"], "no recording to fit (given: rec.csv)"),
        (["identify"], "give at least one RECORDING.csv to fit, or --design-excitation"),
    ],
)
def test_design_excitation_arguments_are_checked(tmp_path, capsys, arguments, message):
    out = tmp_path / "run"
    assert cli.main([*arguments, "--out", str(out)]) == 2
    assert message in printed(capsys)
    assert not out.exists(), "no run folder for refused arguments"


@pytest.mark.parametrize(
    ("excitation_section", "message"),
    [
        ({"amplitude": 2.0}, "identify.excitation.amplitude = 2"),
        ({"duration_s": 0.005}, "identify.excitation.duration_s = 0.005: shorter than one window"),
    ],
)
def test_a_bad_excitation_section_is_named(tmp_path, capsys, excitation_section, message):
    config = config_file(tmp_path, dict(TINY, excitation=excitation_section))
    out = tmp_path / "run"
    assert cli.main(["identify", "--design-excitation", "--config", config, "--out", str(out)]) == 2
    assert message in printed(capsys), printed(capsys)
    assert not out.exists()
