"""ASMC on the MuJoCo (MJX) plant: a short run of the closed loop."""

import jax
import numpy as np
import pytest

from hexjax.config import convert
from hexjax.control import closed_loop as CL
from hexjax.control import controllers as C
from hexjax.jobs import simulate_report as report
from hexjax.mjx import plant as mjx_plant

from .helpers import thesis_path

DT = 1e-3  # s
MJX_DURATION = 0.2  # s
MJX_ERROR_TOL_MM = 1.0  # worst max error on the MJX plant over MJX_DURATION


@pytest.mark.timeout(300)
def test_asmc_on_the_mjx_plant(config, model):
    desired = thesis_path(config, 0.5, duration=MJX_DURATION)
    plant = mjx_plant.make_hexapod(model, config.servo.torque_limit, timestep=DT)
    run = jax.jit(
        lambda p, desired: CL.closed_loop(
            mjx_plant.closed_loop_plant(plant),
            C.make_controller(model, "asmc", config.control.switching),
            p,
            desired,
            convert.scenario(config),
            jax.random.key(0),
            DT,
        )
    )
    rollout = jax.tree.map(np.asarray, run(convert.controller_params(config.control), desired))
    summary = report.summarize(jax.tree.map(np.asarray, desired), rollout, DT)
    assert not summary["diverged"], f"MJX run diverged at {summary['diverged_at_s']} s"
    worst = max(summary["max_error"][k] for k in report.AXIS_KEYS[:3])
    assert worst < MJX_ERROR_TOL_MM, f"MJX worst max position error {worst:.3f} mm"
