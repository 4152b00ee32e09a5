"""`hexjax.planning.plan_batch`: a batch of problems searched, checked, polished and picked
together gives each problem the `plan` it gets alone (fronts, picks, rejected rows, the
polish's counts), every stage one program over the batch's lanes."""

import jax
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from hexjax.config import convert, load_config, with_overlay
from hexjax.jobs.plan_problem import planning_problem, with_overrides
from hexjax.planning import plan, plan_batch, stack
from tests.helpers import TINY_BUDGET, planner_config

# Tiny sizes: a lane for each problem, few polish steps and rows a batch, a 100 Hz re-check.
TINY_PLANNER = TINY_BUDGET | dict(
    batch_problems=3, polish=True, polish_steps=2, polish_batch=2, check_step_s=0.01
)
TARGETS = ([-50, 50, -20, -4, -6, -5], [30, 0, 10, 0, 0, 2], [0, -40, 15, 3, 0, 0])
SEEDS = (0, 1, 2)
RTOL = 1e-12  # the same program a lane, whichever lanes the other problems fill
POLISH_COUNTS = ("members", "accepted", "gap_rays", "gap_members", "rejected_at_check")


@pytest.fixture(scope="module")
def tiny_config(tmp_path_factory):
    return load_config(planner_config(tmp_path_factory.mktemp("config") / "t.yaml", **TINY_PLANNER))


def _plannings(config):
    return [planning_problem(with_overrides(config, target_mm_deg=t)) for t in TARGETS]


def _assert_same_plan(batched, alone, problem):
    where = f"problem {problem}"
    for name in ("X", "F", "CV"):
        assert_allclose(
            getattr(batched.front, name), getattr(alone.front, name), rtol=RTOL, err_msg=name
        )
    assert batched.pick.index == alone.pick.index, f"{where}: the pick's row"
    assert_array_equal(batched.pick.decision, alone.pick.decision, f"{where}: the pick")
    assert_allclose(batched.pick.objectives, alone.pick.objectives, rtol=RTOL, err_msg=where)
    for name, least in batched.pick.min_margins.items():
        assert least == pytest.approx(alone.pick.min_margins[name], rel=RTOL), f"{where}: {name}"
    assert batched.rejected == alone.rejected, f"{where}: rows rejected at the re-check"
    for name in POLISH_COUNTS:
        assert batched.polished[name] == alone.polished[name], f"{where}: polish {name}"


@pytest.mark.parametrize(
    "climb_steps",
    [0, pytest.param(2, marks=pytest.mark.expensive)],  # the climb: its compilation
)
def test_a_batch_plans_each_problem_as_a_lone_plan(tiny_config, climb_steps):
    config = with_overlay(tiny_config, {"planner": {"polish_hypervolume_steps": climb_steps}})
    settings = convert.planner_settings(config.planner)
    plannings = _plannings(config)
    keys = jax.numpy.stack([jax.random.key_data(jax.random.key(s)) for s in SEEDS])
    batched = plan_batch(stack(plannings), settings, keys)
    for problem, (planning, seed) in enumerate(zip(plannings, SEEDS, strict=True)):
        alone = plan(planning, settings, jax.random.key(seed))
        _assert_same_plan(batched[problem], alone, problem)
        if climb_steps:
            climbed = batched[problem].polished["hypervolume"]
            assert climbed == pytest.approx(alone.polished["hypervolume"], rel=RTOL)
    assert not np.array_equal(batched[0].front.F, batched[1].front.F), "each lane its problem"
    assert any(p.polished["members"] for p in batched), "the polish had members to polish"
