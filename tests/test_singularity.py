"""Singularity measures against their definitions, by finite differences and by geometry."""

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.config import convert
from hexjax.mechanism import kinematics as K
from hexjax.mechanism.rotations import euler_zyx_to_matrix, matrix_to_euler_zyx, skew
from hexjax.mechanism.singularity import plucker_matrix, type1_measure, type2_measure

from .helpers import default_config, default_geometry, random_feasible_poses


def loop_closure(geom, q, pose):
    """(6,) φ_i = |B_i − D_i|² − s²."""
    rods = K.platform_joints(geom, pose) - K.crank_tips(geom, q)
    return jnp.sum(rods**2, axis=-1) - geom.rod_length**2


def twist(pose, delta):
    """The pose moved by a twist delta (6,): translation δp, then rotation exp(δθ) R."""
    rotation = jax.scipy.linalg.expm(skew(delta[3:])) @ euler_zyx_to_matrix(pose[3:])
    return jnp.concatenate([pose[:3] + delta[:3], matrix_to_euler_zyx(rotation)])


def test_plucker_rows_are_the_twist_derivative_of_the_loop_closure():
    config = default_config()
    geom, length = convert.geometry(config), config.characteristic_length
    for pose in random_feasible_poses(10, seed=4):
        q = K.inverse_kinematics(geom, pose)
        dphi = jax.jacfwd(lambda d, q=q, pose=pose: loop_closure(geom, q, twist(pose, d)))(
            jnp.zeros(6)
        )
        # ∂φ/∂(δp, δθ) = 2 s [û, R b × û]; scaling the rotation columns by 1/L gives the matrix.
        scale = jnp.concatenate([jnp.ones(3), jnp.full(3, 1.0 / length)])
        expected = dphi / (2 * geom.rod_length) * scale[None, :]
        np.testing.assert_allclose(
            plucker_matrix(geom, pose, length), expected, atol=1e-10, err_msg="Plücker rows"
        )


def test_type1_measure_is_the_normalised_dphi_dq():
    geom = default_geometry()
    for pose in random_feasible_poses(10, seed=5):
        q = K.inverse_kinematics(geom, pose)
        diag = jnp.diag(jax.jacfwd(lambda qq, pose=pose: loop_closure(geom, qq, pose))(q))
        expected = jnp.min(jnp.abs(diag)) / (2 * geom.crank_length * geom.rod_length)
        np.testing.assert_allclose(
            type1_measure(geom, pose),
            expected,
            rtol=1e-10,
            err_msg="type I measure = min |∂φ_i/∂q_i| / (2 a s)",
        )


def test_type1_measure_vanishes_where_a_leg_stretches_out():
    geom = default_geometry()
    # Raise the plate until the first leg loses reach: margin and type I measure go to 0 together.
    heights = jnp.linspace(0.0, float(geom.rod_length + geom.crank_length), 4001)
    margins = jax.vmap(lambda z: jnp.min(K.ik_margin(geom, jnp.array([0, 0, z, 0, 0, 0.0]))))(
        heights
    )
    edge = heights[int(np.argmax(np.asarray(margins) <= 0)) - 1]
    measure = type1_measure(geom, jnp.array([0, 0, edge, 0, 0, 0.0]))
    assert float(measure) < 0.05, f"type I measure at the edge of reach: {float(measure)}"
    assert float(type1_measure(geom, jnp.zeros(6))) > 0.3, "type I measure at home"


def vertical_rod_geometry(geom):
    """A geometry whose rods stand vertical at home: each platform joint above its crank tip."""
    tips = K.crank_tips(geom, jnp.zeros(6))
    angle = jnp.arctan2(tips[1, 1], tips[1, 0])  # leg 2 sits at −π/2 + ζ/2
    return geom.replace(
        platform_radius=jnp.linalg.norm(tips[0, :2]),
        platform_pair_angle=2 * (angle + np.pi / 2),
        home_height=geom.rod_length,
    )


def test_type2_measure_vanishes_at_a_parallel_singularity():
    config = default_config()
    length = config.characteristic_length
    geom = vertical_rod_geometry(convert.geometry(config))
    np.testing.assert_allclose(
        K.inverse_kinematics(geom, jnp.zeros(6)), 0.0, atol=1e-12, err_msg="cranks level at home"
    )
    # Six parallel rods: the plate can slide sideways, ∂φ/∂X has rank 3.
    assert float(type2_measure(geom, jnp.zeros(6), length)) < 1e-9, "type II at vertical rods"
    assert float(type1_measure(geom, jnp.zeros(6))) > 1 - 1e-9, "rods ⟂ cranks: type I = 1"
    lowered = jnp.array([0.0, 0.0, -0.3 * float(geom.crank_length), 0.0, 0.0, 0.0])
    assert float(type2_measure(geom, lowered, length)) > 1e-3, "type II once the rods tilt"
