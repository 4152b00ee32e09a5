"""MOPSO on standard benchmarks against pymoo's reference fronts, plus its invariants.

Problems are written in JAX here (pymoo only supplies the reference fronts and IGD). The
budget is 100 particles x 100 iterations, repository 100, seeds 0-2 (the thresholds hold
for seeds 0-4, measured below); ZDT problems use
d = 10 variables, DTLZ2 d = 12 with 3 objectives, SRN (Deb's constrained problem) d = 2.
"""

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from numpy.testing import assert_array_equal
from pymoo.indicators.igd import IGD
from pymoo.problems import get_problem
from pymoo.util.ref_dirs import get_reference_directions

from hexjax.moo import archive, mopso
from hexjax.moo import standard_problems as problems
from hexjax.moo.archive import constrained_dominates, crowding_distance, nondominated_mask

N_PARTICLES = 100
N_REPOSITORY = 100
N_ITERATIONS = 100
SEEDS = range(3)
N_ZDT = 10


class Benchmark(NamedTuple):
    problem: mopso.Problem
    front: np.ndarray  # (K, m) reference Pareto front
    igd_threshold: dict[str, float]  # per archive


DAS_DENNIS = get_reference_directions("das-dennis", 3, n_partitions=12)
BENCHMARKS = {
    # IGD measured for seeds 0-4 (pymoo IGD), grid archive | crowding archive. Without swarm
    # moves (w = c1 = c2 = 0, mutation only) the worst grid seed reaches zdt1 1.15, zdt3 0.99,
    # dtlz2 0.40, srn 3.09.
    # zdt1 0.0140 0.0095 0.0092 0.0090 0.0099 | 0.0045 0.0038 0.0038 0.0039 0.0038
    "zdt1": Benchmark(
        problems.zdt("zdt1", N_ZDT),
        get_problem("zdt1").pareto_front(),
        {"grid": 0.025, "crowding": 0.01},
    ),
    # zdt2 0.0082 0.0090 0.0092 0.0105 0.0082 | 0.0042 0.0036 0.0040 0.0037 0.0040
    "zdt2": Benchmark(
        problems.zdt("zdt2", N_ZDT),
        get_problem("zdt2").pareto_front(),
        {"grid": 0.02, "crowding": 0.01},
    ),
    # zdt3 0.0097 0.0094 0.0114 0.0102 0.0107 | 0.0061 0.0056 0.0048 0.0047 0.0055
    "zdt3": Benchmark(
        problems.zdt("zdt3", N_ZDT),
        get_problem("zdt3").pareto_front(),
        {"grid": 0.02, "crowding": 0.012},
    ),
    # dtlz2 0.0961 0.0997 0.0857 0.0948 0.0893 | 0.0710 0.0729 0.0688 0.0684 0.0711
    "dtlz2": Benchmark(
        problems.dtlz2(12),
        get_problem("dtlz2", n_var=12, n_obj=3).pareto_front(DAS_DENNIS),
        {"grid": 0.15, "crowding": 0.12},
    ),
    # srn 1.750 1.802 1.826 1.581 1.922 | 0.842 0.856 0.765 0.912 0.890 (objectives span
    # ~200; mutation alone reaches 3.1). pymoo's front is Deb's x0 = -2.5 segment; the true
    # front goes on along the g[1] = 0 boundary to f0 ~ 10, which MOPSO finds too, so fewer
    # members cover the reference.
    "srn": Benchmark(
        problems.srn(),
        get_problem("srn").pareto_front(),
        {"grid": 2.5, "crowding": 1.5},
    ),
}
# The thesis's grid archive on every problem; the crowding archive on one problem of each kind
# (two objectives, three, constrained). Each case compiles a MOPSO of its own, 10-20 s on 2
# cores: the default run takes one problem of each kind with either archive (srn's crowding
# run is also the constrained-feasibility test's), the other fronts run with -m expensive.
_RUN_WITH_EXPENSIVE = {("zdt2", "grid"), ("zdt3", "grid"), ("zdt1", "crowding")}
CASES = [
    pytest.param(*case, marks=pytest.mark.expensive) if case in _RUN_WITH_EXPENSIVE else case
    for case in [(name, "grid") for name in BENCHMARKS]
    + [(name, "crowding") for name in ("zdt1", "dtlz2", "srn")]
]


@functools.cache
def results(name: str, archive: str = "grid") -> tuple[mopso.Result, ...]:
    problem = BENCHMARKS[name].problem
    return tuple(
        mopso.run(
            problem,
            jax.random.key(seed),
            N_PARTICLES,
            N_REPOSITORY,
            N_ITERATIONS,
            archive=archive,
        )
        for seed in SEEDS
    )


@pytest.mark.parametrize(("name", "archive"), CASES)
def test_reaches_reference_front(name, archive):
    benchmark = BENCHMARKS[name]
    igd = [IGD(benchmark.front)(result.F) for result in results(name, archive)]
    threshold = benchmark.igd_threshold[archive]
    assert max(igd) < threshold, f"{name}, {archive} archive: IGD per seed {np.round(igd, 4)}"


@pytest.mark.parametrize("archive", mopso.ARCHIVES)
def test_constrained_front_is_feasible(archive):
    for result in results("srn", archive):
        assert np.all(result.CV <= 0), f"violations in the repository: {result.CV.max()}"


@pytest.mark.parametrize(("name", "archive"), CASES)
def test_repository_fills_to_capacity_with_distinct_nondominated_members(name, archive):
    for result in results(name, archive):
        sizes = result.history["repository_size"]
        assert sizes.shape == (N_ITERATIONS,), "one history entry per iteration"
        assert sizes.max() == N_REPOSITORY == result.F.shape[0], "filled, then truncated"
        assert bool(jnp.all(nondominated_mask(result.F, result.CV))), "mutually nondominated"
        assert np.unique(result.F, axis=0).shape[0] == result.F.shape[0], "no duplicates"
        # Every particle is evaluated once per iteration and once at the start, plus mutants.
        assert (
            N_PARTICLES * (N_ITERATIONS + 1)
            < result.evaluations
            < N_PARTICLES * (2 * N_ITERATIONS + 1)
        ), "evaluations"


def test_resume_from_npz_checkpoint_is_bit_identical(tmp_path):
    problem = BENCHMARKS["zdt1"].problem
    checkpoints = {}

    def save(iteration, state):
        checkpoints[iteration] = tmp_path / f"state-{iteration}.npz"
        np.savez(checkpoints[iteration], **mopso.state_arrays(state))

    key = jax.random.key(7)
    whole = mopso.run(problem, key, N_PARTICLES, N_REPOSITORY, 20, chunk=10, callback=save)
    assert sorted(checkpoints) == [10, 20], "callback after every chunk"
    with np.load(checkpoints[10]) as arrays:
        state = mopso.state_from_arrays(arrays)
    resumed = mopso.run(problem, None, n_iterations=20, chunk=10, state=state)
    for name in ("X", "F", "CV"):
        assert_array_equal(getattr(resumed, name), getattr(whole, name), err_msg=name)
    assert resumed.evaluations == whole.evaluations, "evaluation count"
    assert_array_equal(
        resumed.history["repository_size"], whole.history["repository_size"][10:], "history"
    )


def test_chunk_function_compiles_once():
    traces = []

    def sphere_pair(data, x):  # a fresh function, so nothing is cached yet
        traces.append(None)
        return jnp.stack([jnp.sum(x**2), jnp.sum((x - 1) ** 2)]), jnp.zeros(())

    problem = mopso.Problem(sphere_pair, -jnp.ones(3), jnp.ones(3))
    checkpoints = []
    mopso.run(problem, jax.random.key(0), 16, 8, 10, chunk=10)
    traced_once = len(traces)  # init, and one chunk (swarm and mutant evaluations)
    mopso.run(
        problem,
        jax.random.key(1),
        16,
        8,
        25,  # three chunks, the last one partly no-op
        chunk=10,
        callback=lambda it, state: checkpoints.append(jax.tree.map(np.asarray, state)),
    )
    mopso.run(problem, None, n_iterations=25, chunk=10, state=checkpoints[0])
    assert len(traces) == traced_once, "no retrace across chunks, runs and a numpy resume"


def test_nan_objectives_are_treated_as_infeasible():
    def half_nan(data, x):
        f = jnp.stack([x[0], 1 - x[0] + x[1]])
        return jnp.where(x[0] > 0.5, jnp.nan, f), jnp.zeros(())

    problem = mopso.Problem(half_nan, jnp.zeros(2), jnp.ones(2))
    result = mopso.run(problem, jax.random.key(0), 16, 8, 10)
    assert np.all(np.isfinite(result.F)) and np.all(result.CV <= 0), "no NaN members kept"
    assert np.all(result.X[:, 0] <= 0.5), "members come from the defined half"


@pytest.mark.parametrize("n_devices", [1, 2])
@pytest.mark.parametrize("batch_size", [1, 3, 7])
def test_evaluation_computes_only_active_rows(batch_size, n_devices):
    """Active rows equal a direct evaluation; inactive rows are +inf and never computed.

    On two devices each evaluates its share, active rows dealt out in turn.
    """
    computed = []

    def evaluate(data, x):
        jax.debug.callback(lambda v: computed.append(np.asarray(v).reshape(-1, 2)), x)
        return jnp.stack([x[0], x[0] * x[1]]), x[1] - 0.5

    problem = mopso.Problem(evaluate, jnp.zeros(2), jnp.ones(2), n_devices=n_devices)
    x = jax.random.uniform(jax.random.key(1), (10, 2))
    active = jnp.array([1, 0, 0, 1, 1, 0, 0, 0, 1, 0], bool)
    points = jax.jit(mopso.evaluate, static_argnames="batch_size")(
        problem, x, active, batch_size=batch_size
    )
    jax.effects_barrier()
    rows = np.concatenate(computed)
    on = np.asarray(active)
    per_device = [len(range(j, on.sum(), n_devices)) for j in range(n_devices)]
    expected = sum(-(-n // batch_size) * batch_size for n in per_device)
    assert len(rows) == expected, f"{len(rows)} rows computed for {on.sum()} active"
    direct_f, direct_cv = jax.vmap(evaluate, (None, 0))(None, x)
    np.testing.assert_array_equal(points.f[on], direct_f[on])
    np.testing.assert_array_equal(points.cv[on], direct_cv[on])
    assert np.all(np.isinf(points.f[~on])) and np.all(np.isinf(points.cv[~on])), "inactive: +inf"
    assert all(any(np.array_equal(r, a) for r in rows) for a in np.asarray(x)[on]), "all active"


def test_device_count_is_checked():
    with pytest.raises(ValueError, match="n_devices"):
        mopso.Problem(
            lambda data, x: (x, x[0]), jnp.zeros(2), jnp.ones(2), n_devices=jax.device_count() + 1
        )


def test_constrained_dominates_truth_table():
    f_good, f_bad, f_other = (
        jnp.asarray([0.0, 0.0]),
        jnp.asarray([1.0, 1.0]),
        jnp.asarray([-1.0, 2.0]),
    )
    cases = [  # (fa, cva, fb, cvb, a dominates b)
        (f_good, 0.0, f_bad, 0.0, True),  # both feasible, Pareto better
        (f_bad, 0.0, f_good, 0.0, False),  # both feasible, Pareto worse
        (f_good, 0.0, f_good, 0.0, False),  # equal
        (f_good, 0.0, f_other, 0.0, False),  # incomparable
        (f_bad, 0.0, f_good, 0.5, True),  # feasible beats infeasible
        (f_good, 0.5, f_bad, 0.0, False),  # infeasible loses to feasible
        (f_bad, 0.2, f_good, 0.5, True),  # smaller violation wins
        (f_good, 0.5, f_bad, 0.2, False),  # larger violation loses
        (f_good, 0.5, f_bad, 0.5, False),  # equal violation: neither
    ]
    for fa, cva, fb, cvb, expected in cases:
        got = bool(constrained_dominates(fa, jnp.asarray(cva), fb, jnp.asarray(cvb)))
        assert got is expected, f"dominates({fa}, {cva}; {fb}, {cvb})"


def test_crowding_distance_matches_a_direct_loop():
    """NSGA-II's crowding distance against a per-objective loop over the valid points."""
    rng = np.random.default_rng(3)
    f = rng.normal(size=(15, 3))
    f[4] = f[9]  # a duplicate point
    valid = np.ones(15, bool)
    valid[[2, 11]] = False
    expected = np.zeros(15)
    members = np.flatnonzero(valid)
    for j in range(3):
        order = members[np.argsort(f[members, j], kind="stable")]
        span = f[order[-1], j] - f[order[0], j]
        expected[order[[0, -1]]] = np.inf
        for before, here, after in zip(order[:-2], order[1:-1], order[2:], strict=True):
            expected[here] += (f[after, j] - f[before, j]) / span
    got = np.asarray(crowding_distance(jnp.asarray(f), jnp.asarray(valid)))
    np.testing.assert_allclose(got[valid], expected[valid], rtol=1e-12, err_msg="members")
    assert np.all(got[~valid] == -np.inf), "non-members"
    single = crowding_distance(jnp.asarray(f), jnp.asarray(np.arange(15) == 5))
    assert single[5] == np.inf, "a lone member is an extreme"


def test_grid_truncation_draws_each_victim_from_the_counts_of_the_members_left():
    """The deletion roulette against a loop that recounts every cell's members before each
    draw, with the same keys: the same members remain."""
    rng = np.random.default_rng(5)
    gamma = jnp.asarray(2.0)
    for trial in range(20):
        cell = jnp.asarray(rng.integers(0, 3, (60, 3)), jnp.int32)
        valid = jnp.asarray(rng.random(60) < 0.7)
        key = jax.random.key_data(jax.random.key(trial))
        same_cell = archive._same_cell(cell)
        expected, draw_key = valid, key
        while int(jnp.sum(expected)) > 20:
            draw_key, draw = jax.random.split(draw_key)
            count = jnp.sum(same_cell & expected[None, :], axis=1)
            logits = jnp.where(expected, gamma * count - jnp.log(jnp.maximum(count, 1)), -jnp.inf)
            expected = expected.at[jax.random.categorical(draw, logits)].set(False)
        got = archive._truncate(key, same_cell, valid, 20, gamma)
        assert_array_equal(got, expected, err_msg=f"trial {trial}")


def test_unknown_archive_is_rejected():
    with pytest.raises(ValueError, match="archive 'cells'"):
        mopso.Params(archive="cells")
