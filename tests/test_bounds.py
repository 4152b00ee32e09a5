"""Which decision variables of a front sit on a bound of the decision box (`planning.bounds`),
and what `hexjax plan`'s summary and `hexjax sweep plan`'s fastest map make of it, against
element-by-element references."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from hexjax.jobs import plan_outputs, sweep_plan
from hexjax.moo.mopso import Result
from hexjax.planning import PlannerSettings, trajectory
from hexjax.planning.bounds import BOUND_RTOL, bound_contacts, fastest_feasible
from hexjax.planning.pick import Pick

SETTINGS = PlannerSettings(interval=(0.05, 1.0), increment=(0.01, 1.0))
LOWER, UPPER = trajectory.decision_bounds(SETTINGS.increment, SETTINGS.interval)
WIDTH = UPPER - LOWER
INTERVALS = slice(30, 36)  # Δt_1 … Δt_6 in the decision vector


def inside(rng, k):
    """(k, 36) decisions a tenth of the box's width away from every bound."""
    return rng.uniform(LOWER + 0.1 * WIDTH, UPPER - 0.1 * WIDTH, (k, LOWER.size))


def test_a_variable_is_at_a_bound_within_a_share_of_the_box_width():
    x = inside(np.random.default_rng(0), 4)
    x[0, INTERVALS] = LOWER[INTERVALS]  # every interval at its lower bound, exactly
    x[1, 31] = LOWER[31] + 0.5 * BOUND_RTOL * WIDTH[31]  # within the tolerance
    x[1, 32] = LOWER[32] + 2.0 * BOUND_RTOL * WIDTH[32]  # just past it
    x[2, 3], x[2, 7] = UPPER[3], LOWER[7]  # increments at either bound
    x[3] = np.nan  # a padding row
    contacts = bound_contacts(x, LOWER, UPPER)
    lower, upper = np.zeros_like(x, bool), np.zeros_like(x, bool)
    lower[0, INTERVALS], lower[1, 31], lower[2, 7], upper[2, 3] = True, True, True, True
    assert_array_equal(contacts.lower, lower, "variables at their lower bound")
    assert_array_equal(contacts.upper, upper, "variables at their upper bound")
    assert_array_equal(contacts.intervals_at_lower, [6, 1, 0, 0], "intervals at the lower bound")
    assert contacts.members() == {
        "increment": {"lower": 1, "upper": 1},
        "interval": {"lower": 2, "upper": 0},
    }


def test_a_float32_search_on_its_bounds_is_at_them():
    on_bounds = np.vstack([LOWER, UPPER]).astype(np.float32).astype(float)  # rounded either way
    contacts = bound_contacts(on_bounds, LOWER, UPPER)
    assert contacts.lower[0].all() and contacts.upper[1].all()
    assert not contacts.lower[1].any() and not contacts.upper[0].any()


def test_the_fastest_feasible_member_of_each_front():
    rng = np.random.default_rng(1)
    objectives = rng.uniform(0.1, 2.0, (5, 7, 3))
    violation = np.where(rng.uniform(size=(5, 7)) < 0.5, 0.0, 1.0)
    violation[2] = 1.0  # nothing feasible
    objectives[3, 4:], violation[3, 4:] = np.nan, np.nan  # padding
    expected = [
        min((i for i in range(7) if v[i] <= 0), key=lambda i: f[i, 0], default=-1)
        for f, v in zip(objectives, violation, strict=True)
    ]
    assert_array_equal(fastest_feasible(objectives, violation), expected)


def test_a_plans_summary_names_what_sits_on_a_bound():
    x = inside(np.random.default_rng(2), 3)
    x[1, [30, 33]] = LOWER[[30, 33]]  # the pick: Δt_1 and Δt_4 at their lower bound
    x[1, 0] = UPPER[0]  # and c3_x at its upper
    x[2, INTERVALS] = LOWER[INTERVALS]  # the fastest, but infeasible
    f = np.array([[0.9, 1.0, 1.0], [0.6, 1.0, 1.0], [0.3, 1.0, 1.0]])
    front = Result(x, f, np.array([0.0, 0.0, 0.5]), {}, 0, None)
    pick = Pick(1, x[1], None, f[1], None)
    summary = plan_outputs.bounds_summary(front, pick, SETTINGS)
    assert summary["members"]["interval"] == {"lower": 2, "upper": 0}
    assert summary["pick"] == {
        "increment": {"lower": [], "upper": ["c3_x"]},
        "interval": {"lower": ["dt1_s", "dt4_s"], "upper": []},
    }
    assert summary["fastest_feasible"]["time_s"] == 0.6, "the infeasible 0.3 s member is not it"
    assert summary["interval_s"] == [0.05, 1.0]


@pytest.mark.parametrize("n_seeds", [1, 3])
def test_a_sweeps_fastest_motion_over_the_seeds_and_its_intervals_on_the_bound(n_seeds):
    rng = np.random.default_rng(n_seeds)
    n_inputs, capacity = 4, 5
    n = n_inputs * n_seeds
    rows = {
        "F": rng.uniform(0.1, 2.0, (n, capacity, 3)),
        "CV": np.where(rng.uniform(size=(n, capacity)) < 0.6, 0.0, 1.0),
    }
    rows["CV"][:n_seeds] = 1.0  # the first input: nothing feasible under any seed
    at_lower = rng.integers(0, 7, (n, capacity))
    time, fastest_at_lower = sweep_plan._fastest_feasible(rows, at_lower, n_inputs)
    for i in range(n_inputs):
        members = [
            (rows["F"][p, k, 0], at_lower[p, k])
            for p in range(i * n_seeds, (i + 1) * n_seeds)
            for k in range(capacity)
            if rows["CV"][p, k] <= 0
        ]
        want = min(members, default=(np.nan, 0))
        assert_array_equal([time[i], fastest_at_lower[i]], want, f"input {i}")
