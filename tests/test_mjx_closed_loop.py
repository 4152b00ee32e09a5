"""ASMC on the MuJoCo (MJX) plant: a short run of the closed loop."""

import jax
import mujoco
import numpy as np
import pytest

from hexjax.config import convert, with_overlay
from hexjax.control import closed_loop as CL
from hexjax.control import controllers as C
from hexjax.errors import ConfigError, InputError
from hexjax.jobs import simulate as simulate_job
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


def _warp_installed() -> bool:
    from mujoco.mjx import warp as mjx_warp

    return mjx_warp.WARP_INSTALLED


def test_an_unknown_mjx_implementation_is_named(model):
    with pytest.raises(ValueError, match="impl = 'cpp'.*'jax', 'warp'"):
        mjx_plant.make_hexapod(model, 8.4, impl="cpp")


@pytest.mark.skipif(_warp_installed(), reason="NVIDIA Warp is installed here")
def test_warp_without_warp_names_the_package_and_the_field(model):
    with pytest.raises(InputError, match=r"mujoco-mjx\[warp\].*simulation.plant.mjx_impl"):
        mjx_plant.make_hexapod(model, 8.4, impl="warp")


@pytest.mark.skipif(not _warp_installed(), reason="needs NVIDIA Warp (mujoco-mjx[warp])")
@pytest.mark.timeout(600)
def test_the_warp_plant_tracks_as_the_jax_plant(config, model):
    """MuJoCo Warp (float32) and MJX's JAX pipeline (float64) run the same closed loop: a
    batch of two, so the Warp state's shared contact arrays go through the loop's freeze."""
    desired = thesis_path(config, 0.5, duration=0.05)
    controller = C.make_controller(model, "asmc", config.control.switching)
    params = convert.controller_params(config.control)

    def poses(impl):
        plant = mjx_plant.closed_loop_plant(
            mjx_plant.make_hexapod(model, config.servo.torque_limit, timestep=DT, impl=impl)
        )

        def run(key):
            rollout = CL.closed_loop(
                plant, controller, params, desired, convert.scenario(config), key, DT
            )
            return rollout.trace.pose, rollout.diverged

        return jax.jit(jax.vmap(run))(jax.random.split(jax.random.key(0), 2))

    (warp, warp_diverged), (reference, _) = poses("warp"), poses("jax")
    assert warp.dtype == reference.dtype  # the loop's precision, though Warp's state is f32
    assert not np.any(warp_diverged)
    np.testing.assert_allclose(warp[..., :3], reference[..., :3], atol=2e-6)  # m
    np.testing.assert_allclose(warp[..., 3:], reference[..., 3:], atol=2e-5)  # rad


@pytest.mark.parametrize("integrator", ["RK4", "Euler"])
def test_the_configs_mjx_integrator_reaches_the_plant(config, integrator):
    plant = {"kind": "mjx", "mjx_integrator": integrator}
    mjx_config = with_overlay(config, {"simulation": {"plant": plant, "duration_s": 0.01}})
    (hexapod, *_), static = simulate_job.rollout_inputs(mjx_config)
    expected = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
    assert hexapod.mj_model.opt.integrator == expected
    assert int(hexapod.model.opt.integrator) == int(expected)
    assert static["plant_of"] is mjx_plant.closed_loop_plant


def test_a_bad_mjx_integrator_names_the_field(config):
    with pytest.raises(ConfigError, match=r"simulation.plant.mjx_integrator.*implicitfast"):
        with_overlay(config, {"simulation": {"plant": {"mjx_integrator": "rk45"}}})
