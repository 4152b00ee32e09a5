"""The planner at thesis size, and its evaluation against a per-sample NumPy loop.

    python benchmarks/bench_plan.py [--particles 200] [--iterations 200] [--samples 1000]
        [--chunk 10] [--numpy-candidates 1]

1. **Run**: MOPSO on the thesis case (`hexjax.jobs.plan_problem.planning_problem` of the default
   config) with ``--particles`` × ``--iterations`` and ``--samples`` samples a trajectory.
   Host callbacks after each chunk time it: the first chunk includes the compilation, the
   others are run time only; compile ≈ first chunk − a later chunk.
2. **Throughput**: one jitted, vmapped evaluation of the whole swarm (objectives and
   constraint violation) against a faithful per-candidate, per-sample NumPy loop of the
   same objective, the way the thesis's MATLAB ran: closed-form IK per sample, crank speeds
   and accelerations and the Lagrangian's derivatives by central finite differences, the
   torque from `J⁻ᵀ (d/dt ∂T/∂Ẋ − ∂T/∂X + ∂V/∂X)`. The loop checks the same constraints,
   the spherical-joint cones included. The two agree to finite-difference accuracy (printed).
3. **Peers** (``--peers``): hypervolume of MOPSO's feasible front, polished and not, against
   pymoo's NSGA-II, MOPSO-CD and CMOPSO at equal evaluations-equivalent on the hexapod
   problem, at a smaller budget (``--peer-*``), every front re-evaluated at ``--samples``,
   and the share of each front that another's dominates.
4. **Gradient cost** (``--gradient-cost``): one polish gradient in low-fidelity evaluations.
5. **Fidelity** (``--fidelity-hv``): hypervolume of the front that a low-fidelity search finds
   against that of a full-fidelity search, equal sizes and iterations (``--peer-*``), both
   fronts re-evaluated at ``--samples``, seed by seed.
6. **Float type** (``--dtype-hv``): the same for a float32 search against a float64 one.
"""

import argparse
import functools
import time

import jax
import jax.numpy as jnp
import numpy as np
from bench_kinematics import geometry_dict, numpy_ik, numpy_rotation
from scipy.interpolate import BSpline as ScipyBSpline

jax.config.update("jax_enable_x64", True)

from hexjax.config import convert, load_config  # noqa: E402
from hexjax.jobs import plan_problem  # noqa: E402
from hexjax.mechanism.geometry import (  # noqa: E402
    base_joints,
    crank_axes,
    crank_directions,
    platform_angles,
)
from hexjax.moo import mopso, polish  # noqa: E402  (after x64 is on)
from hexjax.planning import front_polish, stack, trajectory  # noqa: E402
from hexjax.planning import search as planner_search  # noqa: E402
from hexjax.planning.settings import polish_batch  # noqa: E402
from hexjax.runtime import xla_cpu  # noqa: E402  (after x64 is on)

FD_STEP = 1e-6


class NumpyHexapod:
    """The planner's per-sample quantities in plain NumPy, derivatives by finite differences."""

    def __init__(self, config):
        self.p = geometry_dict(config)
        self.config = config
        inertia = config.inertia
        self.m_p, self.m_c, self.m_r = inertia.platform_mass, inertia.crank_mass, inertia.rod_mass
        self.i_p = np.asarray(inertia.platform_inertia)
        self.com = np.asarray(inertia.platform_com)
        self.i_c = inertia.crank_inertia + inertia.rotor_inertia
        self.g = inertia.gravity
        self.friction = config.friction
        geom = convert.geometry(config)
        self.shafts = np.asarray(base_joints(geom))
        self.beta = np.asarray(crank_directions(geom))
        zeta = np.asarray(platform_angles(geom))
        self.local = self.p["rp"] * np.stack([np.cos(zeta), np.sin(zeta), np.zeros(6)], 1)
        self.shaft_axes = np.asarray(crank_axes(geom))
        joints = config.joints
        self.cone_limits = np.array([joints.crank_cone_limit, joints.platform_cone_limit])
        self.home_rods = self.rods_in_joint_frames(np.zeros(6))

    def points(self, pose):
        """Crank angles (6,), rotation (3, 3), plate COM (3,), crank COMs, tips, joints (6, 3)."""
        q, _ = numpy_ik(self.p, pose)
        x, y, z, roll, pitch, yaw = pose
        rotation = numpy_rotation(roll, pitch, yaw)
        origin = np.array([x, y, self.p["h0"] + z])
        arm = np.stack([np.cos(q) * np.cos(self.beta), np.cos(q) * np.sin(self.beta), np.sin(q)], 1)
        tips = self.shafts + self.p["a"] * arm
        joints = origin + self.local @ rotation.T
        crank_coms = self.shafts + (self.config.inertia.crank_com / self.p["a"]) * (
            tips - self.shafts
        )
        return q, rotation, origin + rotation @ self.com, crank_coms, tips, joints

    def kinetic(self, pose, pose_dot):
        h = FD_STEP
        ahead, behind = self.points(pose + h * pose_dot), self.points(pose - h * pose_dot)
        vel = [(a - b) / (2 * h) for a, b in zip(ahead, behind, strict=True)]
        rotation = self.points(pose)[1]
        skew = rotation.T @ vel[1]
        omega = 0.5 * np.array(
            [skew[2, 1] - skew[1, 2], skew[0, 2] - skew[2, 0], skew[1, 0] - skew[0, 1]]
        )
        v_d, v_b = vel[4], vel[5]
        return (
            0.5 * self.m_p * vel[2] @ vel[2]
            + 0.5 * omega @ (self.i_p * omega)
            + 0.5 * self.i_c * vel[0] @ vel[0]
            + self.m_r / 6 * np.sum(v_d**2 + v_d * v_b + v_b**2)
        )

    def potential(self, pose):
        _, _, com, crank_coms, tips, joints = self.points(pose)
        heights = self.m_p * com[2] + self.m_c * crank_coms[:, 2].sum()
        return self.g * (heights + 0.5 * self.m_r * (tips[:, 2].sum() + joints[:, 2].sum()))

    def torque(self, pose, pose_dot, pose_ddot):
        h = 1e-4
        eye = np.eye(6) * h

        def momentum(x, x_dot):
            return np.array(
                [(self.kinetic(x, x_dot + e) - self.kinetic(x, x_dot - e)) / (2 * h) for e in eye]
            )

        rate = (
            momentum(pose + h * pose_dot, pose_dot + h * pose_ddot)
            - momentum(pose - h * pose_dot, pose_dot - h * pose_ddot)
        ) / (2 * h)
        d_kinetic = np.array(
            [
                (self.kinetic(pose + e, pose_dot) - self.kinetic(pose - e, pose_dot)) / (2 * h)
                for e in eye
            ]
        )
        d_potential = np.array(
            [(self.potential(pose + e) - self.potential(pose - e)) / (2 * h) for e in eye]
        )
        jac = np.stack(
            [
                (numpy_ik(self.p, pose + e)[0] - numpy_ik(self.p, pose - e)[0]) / (2 * h)
                for e in eye
            ],
            1,
        )
        q_dot = jac @ pose_dot
        f = self.friction
        friction = f.viscous * q_dot + f.coulomb * np.tanh(q_dot / f.coulomb_speed)
        return np.linalg.solve(jac.T, rate - d_kinetic + d_potential) + friction

    def unit_rods(self, pose):
        """Crank angles (6,), rotation (3, 3) and unit rod directions tip → joint (6, 3)."""
        q, rotation, _, _, tips, joints = self.points(pose)
        rod = joints - tips
        return q, rotation, rod / np.linalg.norm(rod, axis=1, keepdims=True)

    def rods_in_joint_frames(self, pose):
        """Unit rod directions (6, 3) in each crank's (arm, shaft, normal) frame and the plate's."""
        q, rotation, rod = self.unit_rods(pose)
        c, s = np.cos(q)[:, None], np.sin(q)[:, None]
        planar = np.stack([np.cos(self.beta), np.sin(self.beta), np.zeros(6)], 1)
        arm, normal = c * planar + s * [0, 0, 1], -s * planar + c * [0, 0, 1]
        in_crank = np.stack([np.sum(rod * v, 1) for v in (arm, self.shaft_axes, normal)], 1)
        return in_crank, rod @ rotation

    def cone_margin(self, pose):
        """Least `limit − deflection` of the 12 spherical joints from their home axes, rad."""
        margins = []
        for now, home, limit in zip(
            self.rods_in_joint_frames(pose), self.home_rods, self.cone_limits, strict=True
        ):
            sine = np.linalg.norm(np.cross(now, home), axis=1)
            margins.append(limit - np.arctan2(sine, np.sum(now * home, axis=1)))
        return np.min(margins)

    def type2(self, pose, length):
        _, rotation, rod = self.unit_rods(pose)
        arms = self.local @ rotation.T
        sigma = np.linalg.svd(np.hstack([rod, np.cross(arms, rod) / length]), compute_uv=False)
        return sigma[-1] / sigma[0]


def numpy_evaluate(hexapod, config, decision, start, end, n_samples):
    """Objectives and constraint violation of one candidate, one sample at a time."""
    spline = trajectory.decode(jnp.asarray(decision), jnp.asarray(start), jnp.asarray(end))
    curve = ScipyBSpline(np.asarray(spline.knots), np.asarray(spline.ctrl), trajectory.DEGREE)
    servo, box = config.servo, config.workspace.bounds()
    length = config.characteristic_length
    times = np.linspace(0.0, float(spline.knots[-1]), n_samples)
    speed, torque_sum, violation = np.empty(n_samples), 0.0, 0.0
    h = 1e-5
    for k, t in enumerate(times):
        x, x_dot, x_ddot = curve(t), curve(t, 1), curve(t, 2)
        q, reach = numpy_ik(hexapod.p, x)
        ahead = numpy_ik(hexapod.p, x + h * x_dot + 0.5 * h**2 * x_ddot)[0]
        behind = numpy_ik(hexapod.p, x - h * x_dot + 0.5 * h**2 * x_ddot)[0]
        q_dot, q_ddot = (ahead - behind) / (2 * h), (ahead - 2 * q + behind) / h**2
        tau = hexapod.torque(x, x_dot, x_ddot)
        speed[k] = np.sqrt(x_dot[:3] @ x_dot[:3] + length**2 * x_dot[3:] @ x_dot[3:])
        torque_sum += np.abs(tau).sum()
        margins = [
            reach.min(),
            1 - np.abs(q).max() / servo.angle_limit,
            hexapod.cone_margin(x) / hexapod.cone_limits.min(),
            hexapod.type2(x, length) - config.singularity.type2_threshold,
            (np.minimum(x - box[:, 0], box[:, 1] - x) / (box[:, 1] - box[:, 0])).min(),
            1 - np.abs(q_dot).max() / servo.speed_limit,
            1 - np.abs(q_ddot).max() / servo.acceleration_limit,
            1 - np.abs(tau).max() / servo.torque_limit,
        ]
        violation += sum(max(-m, 0.0) for m in margins)
    path_length = np.sum(0.5 * (speed[1:] + speed[:-1]) * np.diff(times))
    return np.array([times[-1], path_length, torque_sum / (6 * n_samples)]), violation


def jitted_evaluation(problem):
    """``x (k, d) -> (f (k, m), cv (k,))`` as MOPSO evaluates: in batches, over its devices."""

    @jax.jit
    def evaluate(x):
        points = mopso.evaluate(problem, x)
        return points.f, points.cv

    return evaluate


def time_run(planning, args):
    """Wall seconds to the first callback (compile + first chunk) and per later chunk, and
    the process's CPU seconds over the same spans (the CPU is shared: wall includes waits)."""
    stamps, cpu = [], [time.process_time()]
    started = time.perf_counter()
    result = mopso.run(
        planning.problem,
        jax.random.key(0),
        args.particles,
        100,
        args.iterations,
        chunk=args.chunk,
        **args.mopso,
        callback=lambda done, state: (
            stamps.append(time.perf_counter()),
            cpu.append(time.process_time()),
        ),
    )
    return np.diff([started] + stamps), np.diff(cpu), result


def peer_search(planning, spec, args, seed: int) -> mopso.Result:
    """MOPSO on the planning problem at the comparisons' budget: ``--peer-particles`` ×
    ``--peer-iterations``, the repository of ``spec``, from ``seed``."""
    return mopso.run(
        planning.problem,
        jax.random.key(seed),
        args.peer_particles,
        spec.n_repository,
        args.peer_iterations,
        **args.mopso,
    )


def compare_with_peers(planning, config, args):
    """Hypervolume of MOPSO's front, polished and not, against pymoo's NSGA-II, MOPSO-CD and
    CMOPSO at equal cost.

    Every optimiser sees the same jitted search evaluation (the config's fidelity); each peer
    gets MOPSO's evaluations plus the polish's evaluations-equivalent. Every front is
    re-evaluated at full fidelity (``--samples``) and only its feasible members count; the
    fronts are normalised by the ideal and nadir points of their union, reference point 1.1
    in every objective; the ratio to the best peer is also given normalised by the union of
    the fronts that the issue's target compares (the polished front and the peers'), without
    the unpolished front's far members. The peers get the constraint violation as their one
    inequality constraint (pymoo's MOPSO-CD and CMOPSO do not use it: their infeasible
    members drop out at the re-evaluation).
    """
    from pymoo.algorithms.moo.cmopso import CMOPSO
    from pymoo.algorithms.moo.mopso_cd import MOPSO_CD
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem as PymooProblem
    from pymoo.optimize import minimize

    search, exact = (jitted_evaluation(p) for p in (planning.problem, planning.exact))
    lower, upper = (np.asarray(b) for b in (planning.problem.lower, planning.problem.upper))

    def numpy(evaluate, x):
        return tuple(np.asarray(a) for a in evaluate(jnp.asarray(x)))

    class Hexapod(PymooProblem):
        def __init__(self):
            super().__init__(n_var=lower.size, n_obj=3, n_ieq_constr=1, xl=lower, xu=upper)

        def _evaluate(self, x, out, *args, **kwargs):
            f, cv = numpy(search, x)
            out["F"], out["G"] = f, cv[:, None]

    def feasible_front(x):
        if x is None or not len(x):
            return np.zeros((0, 3))
        x = np.atleast_2d(x)
        rows = -(-len(x) // 100) * 100  # few shapes, few compilations
        f, cv = numpy(exact, np.pad(x, ((0, rows - len(x)), (0, 0)), mode="edge"))
        return f[: len(x)][cv[: len(x)] <= 0]

    peers = {"NSGA-II": NSGA2, "MOPSO-CD": MOPSO_CD, "CMOPSO": CMOPSO}
    fronts = {name: [] for name in ("MOPSO", "MOPSO polished", *peers)}
    spec = config.planner
    settings = convert.planner_settings(spec)
    budgets = []
    for seed in range(args.peer_seeds):
        result = peer_search(planning, spec, args, seed)
        lanes = stack([planning])
        low = spec.fidelity == "low"
        (front,) = planner_search.exact_fronts(lanes, [result]) if low else (result,)
        fronts["MOPSO"].append(front.F[front.CV <= 0])
        (polished,), (cost,) = front_polish.polish_fronts(lanes, [front], settings)
        fronts["MOPSO polished"].append(polished.F[polished.CV <= 0])
        budgets.append(result.evaluations + int(cost["evaluations_equivalent"]))
        for name, algorithm in peers.items():
            found = minimize(
                Hexapod(),
                algorithm(pop_size=args.peer_particles),
                ("n_eval", budgets[-1]),
                seed=seed,
            )
            fronts[name].append(feasible_front(found.X))
    compared = ["MOPSO polished", *peers]  # the fronts the target compares
    hypervolumes = normalised_hypervolumes(fronts)
    hypervolumes_compared = normalised_hypervolumes({name: fronts[name] for name in compared})
    print(
        f"hexapod problem, {args.peer_particles} x {args.peer_iterations}, search at "
        f"{spec.fidelity} fidelity, fronts at {args.samples} samples, budgets {budgets} "
        f"evaluations-equivalent, seeds 0-{args.peer_seeds - 1}:"
    )
    means = {}
    for name, runs in fronts.items():
        hv = hypervolumes[name]
        means[name] = np.mean(hv)
        sizes = [len(f) for f in runs]
        print(f"  {name:15s} HV {np.mean(hv):.4f} ± {np.std(hv):.4f}, feasible front sizes {sizes}")
    best = max(means[name] for name in peers)
    print(
        f"  polished / best peer, normalised by the union of every front: "
        f"{means['MOPSO polished'] / best:.1%}"
    )
    means = {name: np.mean(hypervolumes_compared[name]) for name in compared}
    best = max(means[name] for name in peers)
    print(
        "  normalised by the union of the polished front and the peers' only: "
        + ", ".join(f"{name} HV {means[name]:.4f}" for name in compared)
        + f"; polished / best peer: {means['MOPSO polished'] / best:.1%}"
    )
    print("  share of a front dominated by another's, same seed, mean over seeds (row by column):")
    print("  " + " " * 16 + "".join(f"{name:>16s}" for name in fronts))
    for name, runs in fronts.items():
        shares = [
            np.mean([dominated_share(b, a) for a, b in zip(runs, others, strict=True)])
            for others in fronts.values()
        ]
        print(f"  {name:16s}" + "".join(f"{share:16.0%}" for share in shares))


def normalised_hypervolumes(fronts: dict[str, list[np.ndarray]]) -> dict[str, list[float]]:
    """Each front's hypervolume, the fronts normalised by the ideal and nadir points of their
    union, reference point 1.1 in every objective (an empty front: 0)."""
    from pymoo.indicators.hv import HV

    union = np.concatenate([f for runs in fronts.values() for f in runs])
    ideal, nadir = union.min(axis=0), union.max(axis=0)
    indicator = HV(ref_point=np.full(union.shape[1], 1.1))
    return {
        name: [indicator((f - ideal) / (nadir - ideal)) if len(f) else 0.0 for f in runs]
        for name, runs in fronts.items()
    }


def compare_searches(config, args, field: str, values: tuple[str, str]):
    """Hypervolume of the front a search finds with ``planner.<field>`` at ``values[0]``
    against at ``values[1]``, at equal swarm size and iterations (``--peer-*``), seed by
    seed, as `hexjax.planning.search.search` runs it; both fronts re-evaluated at full
    fidelity (``--samples``), only their feasible members counted."""
    budget = dict(n_particles=args.peer_particles, n_iterations=args.peer_iterations)
    specs = {v: config.planner.model_copy(update={field: v} | budget) for v in values}
    plannings = {
        v: plan_problem.planning_problem(config.model_copy(update=dict(planner=spec)))
        for v, spec in specs.items()
    }
    fronts = {v: [] for v in values}
    for seed in range(args.peer_seeds):
        for v, planning in plannings.items():
            settings = convert.planner_settings(specs[v])
            keys = jax.random.key(seed)[None]
            (result,) = planner_search.search(stack([planning]), keys, settings)
            (front,) = planner_search.exact_fronts(stack([planning]), [result])
            fronts[v].append(front.F[front.CV <= 0])
    hv = normalised_hypervolumes(fronts)
    first, second = values
    ratios = np.array(hv[first]) / np.array(hv[second])
    of_means = np.mean(hv[first]) / np.mean(hv[second])
    print(
        f"{field}, {args.peer_particles} x {args.peer_iterations}, fronts at {args.samples} "
        f"samples, seeds 0-{args.peer_seeds - 1}: HV {first} {np.round(hv[first], 4).tolist()}, "
        f"{second} {np.round(hv[second], 4).tolist()}; {first} / {second} per seed "
        f"{np.round(ratios, 4).tolist()}, of the means {of_means:.2%}"
    )


def gradient_cost(planning, config, n_members=100, steps=20):
    """The polish's three costs in low-fidelity evaluations, per member
    (`hexjax.planning.front_polish.GRADIENT_EVALUATIONS`, `CLIMB_EVALUATIONS` and
    `FULL_EVALUATIONS`):
    seconds of one polish gradient as the job takes them (`polish_batch` rows at a time on
    each of the search's devices), of one step of the hypervolume's climb (every row at once)
    and of one full-fidelity evaluation as `hexjax.planning.search.exact_fronts` runs it, each over
    one low-fidelity evaluation as the search runs it."""
    spec = config.planner
    problem = planning.problem
    batch = polish_batch(convert.planner_settings(spec))
    x = jax.random.uniform(
        jax.random.key(1),
        (n_members, problem.lower.size),
        minval=problem.lower,
        maxval=problem.upper,
    )
    search, exact = (jitted_evaluation(p) for p in (problem, planning.exact))
    f = np.asarray(search(x)[0])
    lowest, spread = f.min(axis=0), f.max(axis=0) - f.min(axis=0)
    weights = jax.vmap(polish.chebyshev_weights, (0, None, None))(f, lowest, spread)
    settings = polish.Settings(spec.polish_learning_rate, **front_polish.POLISH_SETTINGS)
    descent = front_polish._descent(stack([planning]))  # one lane, as a lone plan on a CPU
    lane = functools.partial(jax.tree.map, lambda a: jnp.asarray(a)[None])

    def repeated(fn):
        def work():
            for _ in range(steps):
                jax.block_until_ready(fn(x))

        return work

    works = {
        "polish": lambda: front_polish._polish_lanes(
            *(descent, *lane((x, weights, lowest, spread)), settings, lane(n_members)),
            n_nodes=spec.quadrature_nodes,
            steps=steps,
            batch_size=batch,
            n_devices=problem.n_devices,
        ),
        "climb": lambda: front_polish._climb_lanes(
            *(descent, *lane((x, lowest, spread)), spec.polish_hypervolume_learning_rate),
            *(front_polish.POLISH_SETTINGS["penalty"], lane(n_members)),
            n_nodes=spec.quadrature_nodes,
            steps=steps,
            n_devices=problem.n_devices,
        ),
        "search evaluations": repeated(search),
        "full evaluations": repeated(exact),
    }
    for work in works.values():
        jax.block_until_ready(work())
    seconds = {name: [] for name in works}
    for _ in range(3):
        for name, work in works.items():
            t0 = time.perf_counter()
            jax.block_until_ready(work())
            seconds[name].append(time.perf_counter() - t0)
    seconds = {name: np.array(s) for name, s in seconds.items()}
    gradient, climb, full = (
        seconds[name] / seconds["search evaluations"]
        for name in ("polish", "climb", "full evaluations")
    )
    print(
        f"polish of {n_members} members x {steps} steps ({batch or 'all'} at a time on each of "
        f"{problem.n_devices} devices), their climb of the hypervolume ({steps} steps, all "
        f"together) and {steps} full-fidelity evaluations of them as exact_fronts runs them, "
        f"against {steps} low-fidelity evaluations of them as the search runs them: one "
        f"gradient = {np.round(gradient, 2).tolist()} evaluations by round, one step of the "
        f"climb = {np.round(climb, 2).tolist()}, a full-fidelity evaluation = "
        f"{np.round(full, 1).tolist()}"
    )


def dominated_share(dominating: np.ndarray, front: np.ndarray) -> float:
    """Share of the points of front (k, m) that some point of dominating (j, m) dominates."""
    if not len(front) or not len(dominating):
        return 0.0
    weakly = np.all(dominating[:, None] <= front[None], axis=-1)
    return float(np.mean(np.any(weakly & np.any(dominating[:, None] < front[None], axis=-1), 0)))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/thesis.yaml")
    parser.add_argument("--particles", type=int, default=200)
    parser.add_argument("--iterations", type=int, default=200)
    parser.add_argument("--samples", type=int, default=1000)
    parser.add_argument("--chunk", type=int, default=10)
    parser.add_argument("--numpy-candidates", type=int, default=1)
    parser.add_argument(
        "--peers", action="store_true", help="also compare HV with NSGA-II, MOPSO-CD, CMOPSO"
    )
    parser.add_argument("--peer-particles", type=int, default=40)
    parser.add_argument("--peer-iterations", type=int, default=40)
    parser.add_argument("--peer-seeds", type=int, default=5)
    parser.add_argument(
        "--hypervolume-steps",
        type=int,
        default=None,
        help="override planner.polish_hypervolume_steps",
    )
    parser.add_argument("--skip-run", action="store_true", help="skip parts 1 and 2")
    parser.add_argument(
        "--gradient-cost", action="store_true", help="one polish gradient in evaluations"
    )
    parser.add_argument(
        "--fidelity-hv", action="store_true", help="HV of a low- against a full-fidelity search"
    )
    parser.add_argument(
        "--dtype-hv", action="store_true", help="HV of a float32 against a float64 search"
    )
    parser.add_argument(
        "--single-device", action="store_true", help="one CPU device, not one per core"
    )
    parser.add_argument(
        "--archive", choices=mopso.ARCHIVES, default=None, help="override planner.mopso.archive"
    )
    args = parser.parse_args()
    if not args.single_device:
        xla_cpu.one_device_per_core()  # as `hexjax plan`

    config = load_config(args.config)
    spec = config.planner.model_copy(update=dict(n_samples=args.samples))
    if args.hypervolume_steps is not None:
        spec = spec.model_copy(update=dict(polish_hypervolume_steps=args.hypervolume_steps))
    if args.archive:
        spec = spec.model_copy(
            update=dict(mopso=spec.mopso.model_copy(update=dict(archive=args.archive)))
        )
    args.mopso = spec.mopso.model_dump(exclude_none=True)  # the hyperparameters it sets
    config = config.model_copy(update=dict(planner=spec))
    planning = plan_problem.planning_problem(config)
    print(
        f"{jax.device_count()} {jax.devices()[0].platform} devices, float64, thesis case, "
        f"{args.samples} samples a trajectory, MOPSO archive {args.mopso.get('archive', 'grid')}"
    )

    if args.gradient_cost:
        gradient_cost(planning, config)
    if args.peers:
        compare_with_peers(planning, config, args)
    if args.fidelity_hv:
        compare_searches(config, args, "fidelity", ("low", "full"))
    if args.dtype_hv:
        compare_searches(config, args, "search_dtype", ("float32", "float64"))
    if args.skip_run:
        return
    chunks, cpu, result = time_run(planning, args)
    later = np.median(chunks[1:]) if len(chunks) > 1 else np.nan
    samples = result.evaluations * args.samples
    print(
        f"MOPSO {args.particles} x {args.iterations}: {result.evaluations} evaluations, "
        f"{samples / 1e6:.1f} M samples; wall {chunks.sum():.1f} s = first chunk {chunks[0]:.1f} s "
        f"(compile ≈ {chunks[0] - later:.1f} s) + {len(chunks) - 1} chunks of {args.chunk} "
        f"iterations at {later:.1f} s median; front {len(result.F)}, "
        f"feasible {np.mean(result.CV <= 0):.0%}"
    )
    print(f"  wall seconds per chunk: {np.round(chunks, 1).tolist()}")
    print(f"  CPU seconds per chunk: {np.round(cpu, 1).tolist()}")

    evaluate = jitted_evaluation(planning.problem)
    swarm = np.asarray(result.state.swarm.x)
    jax.block_until_ready(evaluate(swarm))
    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        f_jax, cv_jax = jax.block_until_ready(evaluate(swarm))
        runs.append(time.perf_counter() - t0)
    jax_rate = len(swarm) / np.median(runs)

    hexapod = NumpyHexapod(config)
    t0 = time.perf_counter()
    reference = [
        numpy_evaluate(hexapod, config, x, planning.start, planning.end, args.samples)
        for x in swarm[: args.numpy_candidates]
    ]
    numpy_rate = args.numpy_candidates / (time.perf_counter() - t0)
    f_np = np.array([r[0] for r in reference])
    error = np.max(np.abs(f_np - np.asarray(f_jax)[: args.numpy_candidates]) / np.abs(f_np))
    print(
        f"evaluation: JAX {jax_rate:,.1f} candidates/s "
        f"({jax_rate * args.samples / 1e6:.3f} M samples/s, "
        f"swarm of {len(swarm)}), NumPy loop {numpy_rate:.3f} candidates/s "
        f"({args.numpy_candidates} candidates) -> {jax_rate / numpy_rate:,.0f}x; "
        f"objectives agree to {error:.1e} relative"
    )


if __name__ == "__main__":
    main()
