"""IK + margin + Jacobian throughput: jitted, vmapped JAX against a per-pose NumPy loop.

    python benchmarks/bench_kinematics.py [--poses 100000] [--numpy-poses 2000]

Both evaluate, per pose, the closed-form IK (SPEC §2), the six IK margins and the 6×6
Jacobian ∂q/∂X. JAX takes the Jacobian by forward-mode autodiff; the NumPy loop, like the
thesis's MATLAB (Eq. 2-36/2-37), by central finite differences of the same IK (12 more IK
calls a pose). Compile time is reported apart from run time; the ratio of poses per second
is the figure.
"""

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.config import convert, load_config
from hexjax.mechanism import kinematics as K
from hexjax.mechanism.geometry import LEG_PAIR, LEG_SIDE, PAIR_OFFSET


def numpy_rotation(roll, pitch, yaw):
    """(3, 3) `Rz(yaw) Ry(pitch) Rx(roll)`, plain NumPy."""
    cg, cb, ca = np.cos([roll, pitch, yaw])
    sg, sb, sa = np.sin([roll, pitch, yaw])
    return np.array(
        [
            [ca * cb, ca * sb * sg - sa * cg, ca * sb * cg + sa * sg],
            [sa * cb, sa * sb * sg + ca * cg, sa * sb * cg - ca * sg],
            [-sb, cb * sg, cb * cg],
        ]
    )


def geometry_dict(config) -> dict:
    """The geometry of a config as plain floats (SI), keyed as `numpy_ik` reads them."""
    g = config.geometry
    return dict(
        rb=g.base_radius,
        rp=g.platform_radius,
        mu=g.base_pair_angle,
        zeta=g.platform_pair_angle,
        c=g.crank_plane_angle,
        a=g.crank_length,
        s=g.rod_length,
        h0=float(convert.geometry(config).home_height),
    )


def numpy_ik(p, pose):
    """Closed-form IK and margins for one pose, plain NumPy (the formulas of
    hexjax.mechanism.kinematics)."""
    x, y, z, roll, pitch, yaw = pose
    rotation = numpy_rotation(roll, pitch, yaw)
    q = np.empty(6)
    margin = np.empty(6)
    for i in range(6):
        mu = 2 * np.pi / 3 * LEG_PAIR[i] + PAIR_OFFSET + LEG_SIDE[i] * p["mu"] / 2
        zeta = 2 * np.pi / 3 * LEG_PAIR[i] + PAIR_OFFSET + LEG_SIDE[i] * p["zeta"] / 2
        beta = mu + LEG_SIDE[i] * p["c"]
        a_i = np.array([p["rb"] * np.cos(mu), p["rb"] * np.sin(mu), 0.0])
        b_local = np.array([p["rp"] * np.cos(zeta), p["rp"] * np.sin(zeta), 0.0])
        leg = np.array([x, y, p["h0"] + z]) + rotation @ b_local - a_i
        delta = leg @ leg + p["a"] ** 2 - p["s"] ** 2
        m = 2 * p["a"] * leg[2]
        n = 2 * p["a"] * (leg[0] * np.cos(beta) + leg[1] * np.sin(beta))
        ratio = delta / np.hypot(m, n)
        margin[i] = 1 - abs(ratio)
        lam = np.arcsin(np.clip(ratio, -1, 1)) - np.arctan2(n, m)
        q[i] = np.arctan2(np.sin(lam), np.cos(lam))
    return q, margin


def numpy_all(p, pose, step=1e-6):
    q, margin = numpy_ik(p, pose)
    jac = np.empty((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = step
        jac[:, j] = (numpy_ik(p, pose + e)[0] - numpy_ik(p, pose - e)[0]) / (2 * step)
    return q, margin, jac


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/thesis.yaml")
    parser.add_argument("--poses", type=int, default=100_000)
    parser.add_argument("--numpy-poses", type=int, default=2_000)
    parser.add_argument("--float32", action="store_true", help="JAX in float32 (default float64)")
    args = parser.parse_args()
    jax.config.update("jax_enable_x64", not args.float32)

    config = load_config(args.config)
    geom = convert.geometry(config)
    rng = np.random.default_rng(0)
    scale = np.array([0.05, 0.05, 0.03, 0.1, 0.1, 0.1])
    poses = rng.uniform(-1, 1, (args.poses, 6)) * scale

    @jax.jit
    def batch(x):
        return jax.vmap(
            lambda p: (K.inverse_kinematics(geom, p), K.ik_margin(geom, p), K.jacobian(geom, p))
        )(x)

    x = jnp.asarray(poses)
    t0 = time.perf_counter()
    jax.block_until_ready(batch(x))
    compile_s = time.perf_counter() - t0
    runs = []
    for _ in range(5):
        t0 = time.perf_counter()
        jax.block_until_ready(batch(x))
        runs.append(time.perf_counter() - t0)
    jax_rate = args.poses / np.median(runs)

    p = geometry_dict(config)
    t0 = time.perf_counter()
    reference = [numpy_all(p, pose) for pose in poses[: args.numpy_poses]]
    numpy_rate = args.numpy_poses / (time.perf_counter() - t0)

    q_jax, m_jax, j_jax = (np.asarray(a)[: args.numpy_poses] for a in batch(x))
    err_q = max(np.max(np.abs(r[0] - q)) for r, q in zip(reference, q_jax, strict=True))
    err_j = max(np.max(np.abs(r[2] - j)) for r, j in zip(reference, j_jax, strict=True))
    dtype = "float32" if args.float32 else "float64"
    print(f"device {jax.devices()[0].platform}, {dtype}, {args.poses} poses")
    print(
        f"JAX   compile {compile_s:.2f} s, run {np.median(runs) * 1e3:.1f} ms "
        f"-> {jax_rate:,.0f} poses/s"
    )
    print(f"NumPy loop {numpy_rate:,.0f} poses/s ({args.numpy_poses} poses)")
    print(
        f"speed-up {jax_rate / numpy_rate:,.0f}x; agreement: |Δq| {err_q:.1e} rad, "
        f"|ΔJ| {err_j:.1e} (finite differences)"
    )


if __name__ == "__main__":
    main()
