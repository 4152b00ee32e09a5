"""Kinematics against identities: loop lengths, FK∘IK, finite differences, symmetry."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hexjax.mechanism import kinematics as K
from hexjax.mechanism.geometry import N_LEGS
from hexjax.mechanism.rotations import euler_zyx_to_matrix, matrix_to_euler_zyx

from .helpers import default_geometry, random_feasible_poses

LENGTH_TOL = 1e-9  # m
POSE_TOL = 1e-9  # m and rad
FD_STEP = 1e-6
FD_TOL = 1e-7  # central differences at step 1e-6: error ~1e-10 plus round-off


@pytest.fixture(scope="module")
def geom():
    return default_geometry()


@pytest.fixture(scope="module")
def poses():
    return random_feasible_poses(10_000, seed=1)


def central_difference(f, x, step=FD_STEP):
    """(m, n) Jacobian of f: (n,) -> (m,) by central differences."""
    cols = [(f(x + step * e) - f(x - step * e)) / (2 * step) for e in np.eye(x.shape[0])]
    return jnp.stack(cols, axis=-1)


def test_loop_lengths_on_random_poses(geom, poses):
    q = jax.vmap(lambda p: K.inverse_kinematics(geom, p))(poses)
    tips = jax.vmap(lambda qi: K.crank_tips(geom, qi))(q)
    plate = jax.vmap(lambda p: K.platform_joints(geom, p))(poses)
    rod = np.linalg.norm(plate - tips, axis=-1)
    crank = np.linalg.norm(tips - K.base_joints(geom)[None], axis=-1)
    np.testing.assert_allclose(rod, float(geom.rod_length), atol=LENGTH_TOL, err_msg="rod length")
    np.testing.assert_allclose(
        crank, float(geom.crank_length), atol=LENGTH_TOL, err_msg="crank length"
    )


def test_legs_broadcast_over_any_sample_axes(geom, poses):
    """`legs` of poses (6, 4, 5) is `legs` of each pose (6,), the case without a sample axis
    (of which the per-pose functions are made)."""
    batch = poses[:20]
    grid = K.legs(geom, batch.T.reshape(6, 4, 5))
    for k, pose in enumerate(batch):
        for name, field, one in zip(K.Legs._fields, grid, K.legs(geom, pose), strict=True):
            got = field.reshape(field.shape[:-2] + (20,))[..., k]
            np.testing.assert_allclose(got, one, rtol=0, atol=1e-15, err_msg=name)


def test_margins_positive_iff_reachable(geom):
    # Far outside the workspace the rods cannot reach: margins go negative.
    far = jnp.array([0.0, 0.0, 2.0 * float(geom.rod_length + geom.crank_length), 0, 0, 0])
    assert np.all(np.asarray(K.ik_margin(geom, far)) < 0), "margins of an unreachable pose"
    assert np.all(np.asarray(K.ik_margin(geom, jnp.zeros(6))) > 0), "margins at home"


def test_forward_kinematics_inverts_ik(geom, poses):
    sample = poses[:500]
    q = jax.vmap(lambda p: K.inverse_kinematics(geom, p))(sample)
    solved, info = jax.jit(jax.vmap(lambda qi: K.forward_kinematics(geom, qi)))(q)
    assert np.all(np.asarray(info.converged)), "FK converged from home"
    np.testing.assert_allclose(solved, sample, atol=POSE_TOL, err_msg="FK(IK(pose))")
    assert int(np.max(info.iterations)) <= 10, "Newton iterations"


def test_forward_kinematics_from_guess_reports_failure(geom):
    q = K.inverse_kinematics(geom, jnp.array([0.01, 0.02, 0.0, 0.0, 0.05, 0.0]))
    _, info = K.forward_kinematics(geom, q, max_iterations=1)
    assert not bool(info.converged), "one Newton step must not meet the tolerance"
    assert float(info.residual) > 0, "residual reported"


def test_jacobian_matches_finite_differences(geom, poses):
    for pose in poses[:20]:
        exact = K.jacobian(geom, pose)
        numeric = central_difference(lambda p: K.inverse_kinematics(geom, p), pose)
        np.testing.assert_allclose(exact, numeric, atol=FD_TOL, err_msg="∂q/∂X")


def test_jacobian_dot_and_joint_motion_match_finite_differences(geom):
    # A smooth motion X(t) = X0 + v t + ½ a t².
    x0 = jnp.array([0.01, -0.02, 0.01, 0.03, -0.02, 0.05])
    v = jnp.array([0.1, 0.05, -0.08, 0.3, 0.2, -0.4])
    a = jnp.array([-0.5, 0.4, 0.3, 1.0, -2.0, 0.7])
    path = lambda t: x0 + v * t + 0.5 * a * t**2
    h = 1e-5
    jdot = K.jacobian_dot(geom, x0, v)
    jdot_fd = (K.jacobian(geom, path(h)) - K.jacobian(geom, path(-h))) / (2 * h)
    np.testing.assert_allclose(jdot, jdot_fd, atol=1e-6, err_msg="dJ/dt")
    q, qd, qdd = K.joint_motion(geom, x0, v, a)
    ik = lambda t: K.inverse_kinematics(geom, path(t))
    qd_fd = (ik(h) - ik(-h)) / (2 * h)
    qdd_fd = (ik(h) - 2 * ik(0.0) + ik(-h)) / h**2
    np.testing.assert_allclose(q, ik(0.0), atol=1e-14, err_msg="q")
    np.testing.assert_allclose(qd, qd_fd, atol=1e-8, err_msg="q̇")
    np.testing.assert_allclose(qdd, qdd_fd, atol=1e-4, err_msg="q̈")
    np.testing.assert_allclose(qdd, K.jacobian(geom, x0) @ a + jdot @ v, atol=1e-12, err_msg="q̈")


def test_implicit_ik_derivatives_equal_the_closed_forms(geom, poses):
    """The loop-closure JVP rule of the IK against differentiating its closed form (clip,
    square root, atan2, wrap), to first and second order in the pose and first order in the
    geometry."""
    closed_form = K.inverse_kinematics.fun  # the function without its custom JVP
    first = jax.jit(jax.vmap(jax.jacfwd(K.inverse_kinematics, (0, 1)), (None, 0)))
    first_ref = jax.jit(jax.vmap(jax.jacfwd(closed_form, (0, 1)), (None, 0)))
    second = jax.jit(jax.vmap(jax.hessian(K.inverse_kinematics, 1), (None, 0)))
    second_ref = jax.jit(jax.vmap(jax.hessian(closed_form, 1), (None, 0)))
    batch = poses[:200]
    (geom_grad, pose_grad), (geom_ref, pose_ref) = first(geom, batch), first_ref(geom, batch)
    np.testing.assert_allclose(pose_grad, pose_ref, rtol=1e-10, atol=1e-12, err_msg="∂q/∂X")
    for leaf, ref in zip(jax.tree.leaves(geom_grad), jax.tree.leaves(geom_ref), strict=True):
        np.testing.assert_allclose(leaf, ref, rtol=1e-10, atol=1e-12, err_msg="∂q/∂geometry")
    np.testing.assert_allclose(
        second(geom, batch), second_ref(geom, batch), rtol=1e-9, atol=1e-10, err_msg="∂²q/∂X²"
    )


@pytest.mark.parametrize("branch", [1, -1])
def test_crank_solution_derivatives_equal_the_closed_forms(branch):
    """`legs`'s written-out derivative of the crank angle (`_crank_solution`) against
    differentiating its closed form, forward, reverse and to second order, where the legs
    reach; where they do not (the ratio clipped) the closed form's is NaN, the written one
    holds ψ at ±π/2: `λ̇ = −φ̇`."""
    rng = np.random.default_rng(0)
    m, n = rng.normal(size=(2, N_LEGS, 50))
    ratio = rng.uniform(-1.5, 1.5, size=m.shape)  # a third of the legs out of reach
    primals = (m, n, ratio * np.hypot(m, n))
    written = functools.partial(K._crank_solution, branch)
    closed_form = functools.partial(K._crank_solution.fun, branch)
    reaches = np.abs(ratio) < 1
    tangents = tuple(rng.normal(size=(3, *m.shape)))
    cotangents = tuple(rng.normal(size=(4, *m.shape)))

    def second(f):
        return jax.jvp(lambda *p: jax.jvp(f, p, tangents)[1], primals, tangents)[1]

    derivatives = {
        "forward": lambda f: jax.jvp(f, primals, tangents)[1],
        "reverse": lambda f: jax.vjp(f, *primals)[1](cotangents),
        "second order": second,
    }
    for name, derivative in derivatives.items():
        for got, want in zip(derivative(written), derivative(closed_form), strict=True):
            np.testing.assert_allclose(got[reaches], want[reaches], atol=1e-12, err_msg=name)
    _, (_, angle_dot, _, _) = jax.jvp(written, primals, tangents)
    phi_dot = (m * tangents[1] - n * tangents[0]) / (m**2 + n**2)
    np.testing.assert_allclose(angle_dot[~reaches], -phi_dot[~reaches], atol=1e-12)


def test_gradients_through_fk_match_finite_differences(geom, poses):
    q0 = K.inverse_kinematics(geom, poses[3])
    weights = jnp.array([1.0, -2.0, 0.5, 3.0, 1.5, -1.0])
    f = jax.jit(lambda g, q: weights @ K.forward_kinematics(g, q)[0])
    grad_geom, grad_q = jax.jit(jax.grad(f, argnums=(0, 1)))(geom, q0)
    np.testing.assert_allclose(
        grad_q, central_difference(lambda q: f(geom, q)[None], q0)[0], atol=1e-7, err_msg="∂FK/∂q"
    )
    fields = ["base_radius", "platform_radius", "crank_length", "rod_length", "home_height"]
    for name in fields:
        value = getattr(geom, name)

        def at(v, name=name):
            return f(geom.replace(**{name: v}), q0)

        numeric = (at(value + FD_STEP) - at(value - FD_STEP)) / (2 * FD_STEP)
        np.testing.assert_allclose(
            getattr(grad_geom, name), numeric, rtol=1e-6, atol=1e-8, err_msg=f"∂FK/∂{name}"
        )


def _rotate_pose_about_z(pose, angle):
    rz = euler_zyx_to_matrix(jnp.array([0.0, 0.0, angle]))
    # The plate has the same symmetry, so its orientation is conjugated: Rz R Rzᵀ.
    rotation = rz @ euler_zyx_to_matrix(pose[3:]) @ rz.T
    return jnp.concatenate([rz @ pose[:3], matrix_to_euler_zyx(rotation)])


def test_threefold_symmetry_maps_legs_onto_legs(geom, poses):
    for pose in poses[:50]:
        q = K.inverse_kinematics(geom, pose)
        turned = K.inverse_kinematics(geom, _rotate_pose_about_z(pose, 2 * np.pi / 3))
        # Rotating the pose by +120° about z moves leg i's role to leg i + 2.
        np.testing.assert_allclose(turned, jnp.roll(q, 2), atol=1e-12, err_msg="120° symmetry")


def test_mirror_symmetry_swaps_odd_and_even_legs(geom, poses):
    # The mirror x → −x maps the layout onto itself with legs (1,2), (3,6), (4,5) swapped.
    swap = np.array([1, 0, 5, 4, 3, 2])
    for pose in poses[:50]:
        x, y, z, roll, pitch, yaw = pose
        mirrored = jnp.stack([-x, y, z, roll, -pitch, -yaw])
        q = K.inverse_kinematics(geom, pose)
        np.testing.assert_allclose(
            K.inverse_kinematics(geom, mirrored), q[swap], atol=1e-12, err_msg="mirror symmetry"
        )


def test_check_reachable_names_the_legs(geom):
    K.check_reachable(geom, np.zeros(6))
    far = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    with pytest.raises(K.UnreachablePoseError, match=r"leg 1 \(margin") as err:
        K.check_reachable(geom, far)
    assert all(f"leg {i}" in str(err.value) for i in range(1, N_LEGS + 1)), str(err.value)


def test_branch_minus_one_is_the_other_assembly(geom, poses):
    other = geom.replace(branch=-1)
    pose = poses[0]
    q = K.inverse_kinematics(other, pose)
    tips = K.crank_tips(other, q)
    rod = np.linalg.norm(K.platform_joints(other, pose) - tips, axis=-1)
    np.testing.assert_allclose(rod, float(geom.rod_length), atol=LENGTH_TOL, err_msg="rod length")
    assert np.all(np.abs(q - K.inverse_kinematics(geom, pose)) > 1e-3), "branches differ"
