"""The array shapes in the signatures of `hexjax.mechanism`, `hexjax.planning` and
`hexjax.control` are checked (jaxtyping's import hook with beartype, as `tests/conftest.py`
installs it for `SHAPE_CHECKED`): the two batch layouts, component-first
(6, ...) and sample-first (n, 6), each accepted where its signature says and refused where
it does not, naming the parameter (without the hook these calls broadcast or fail otherwise:
only the hook raises `TypeCheckError`)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jaxtyping import TypeCheckError

from hexjax.control import reference
from hexjax.mechanism import dynamics, kinematics, workspace
from hexjax.planning import trajectory

N = 5  # samples, not 6, so that (n, 6) and (6, n) differ


def test_component_first_poses_batch_and_sample_first_ones_are_refused(config):
    from hexjax.config import convert

    geom = convert.geometry(config)
    q = kinematics.inverse_kinematics(geom, np.zeros((6, N)))
    assert q.shape == (6, N), "(6, n) poses give (6, n) angles"
    with pytest.raises(TypeCheckError, match="pose"):
        kinematics.inverse_kinematics(geom, np.zeros((N, 6)))
    with pytest.raises(TypeCheckError, match="pose"):
        kinematics.jacobian(geom, np.zeros((6, N)))  # one pose only


def test_the_layouts_meet_where_samples_are_drawn_and_checked(config):
    from hexjax.config import convert

    geom, limits = convert.geometry(config), convert.pose_limits(config)
    box = jnp.asarray(config.workspace.bounds())
    poses = workspace.sample_box(jax.random.key(0), box, N)
    assert poses.shape == (N, 6), "sampled poses are sample-first"
    margins = workspace.pose_margins(geom, limits, poses.T)  # component-first, transposed
    assert margins.reach.shape == (N,)
    assert workspace.feasible_fraction(geom, limits, poses).shape == ()
    with pytest.raises(TypeCheckError, match="poses"):
        workspace.feasible_fraction(geom, limits, poses.T)


def test_a_model_refuses_a_field_of_another_shape(model):
    with pytest.raises(TypeCheckError, match="platform_inertia"):
        model.replace(platform_inertia=jnp.ones(3))
    heavier = model.replace(platform_mass=2.0)  # a number is a () parameter
    assert dynamics.mass_matrix(heavier, jnp.zeros(6)).shape == (6, 6)


def test_a_desired_motion_is_sample_first_and_a_decision_has_36_entries(config):
    from hexjax.config import convert

    geom = convert.geometry(config)
    times = np.arange(N) * 1e-3
    still = np.zeros((N, 6))
    desired = reference.joint_reference(geom, times, still, still, still)
    assert desired.q.shape == (N, 6), "crank angles sample-first, as the poses"
    with pytest.raises(TypeCheckError, match="pose"):
        reference.joint_reference(geom, times, still.T, still.T, still.T)
    start, end = np.zeros(6), np.full(6, 0.01)
    assert trajectory.decode(np.ones(36), start, end).ctrl.shape == (11, 6)
    with pytest.raises(TypeCheckError, match="decision"):
        trajectory.decode(np.ones(35), start, end)
