"""`hexjax bench`: timings and XLA's cost (`runtime.measure`), and the kinematics benchmark's
run."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hexjax import cli
from hexjax.runtime import measure


def test_cost_of_an_elementwise_program_counts_its_operations_and_bytes():
    n = 1000
    x, y, z = (jnp.linspace(0.0, 1.0, n) + k for k in range(3))
    measurement, out = measure.measure(lambda x, y, z: jnp.sin(x * y + z), x, y, z, repeats=2)
    np.testing.assert_allclose(out, np.sin(np.asarray(x) * y + z), err_msg="the program's output")
    cost = measurement.cost
    assert cost.flops == 2 * n, "one multiply and one add an element"
    assert cost.transcendentals == n, "one sine an element"
    assert cost.bytes_accessed == 4 * n * 8, "three float64 inputs read, one output written"
    assert measurement.compile_s > 0 and len(measurement.runs_s) == 2
    assert measurement.best_s <= measurement.median_s
    summary = measurement.summary(n, "element")
    assert summary["cost_per_unit"] == {
        "flops": 2.0,
        "transcendentals": 1.0,
        "bytes_accessed": 32.0,
    }
    np.testing.assert_allclose(summary["achieved"]["flop_per_s"], 2 * n / measurement.median_s)
    assert summary["per_s"] == pytest.approx(n / measurement.median_s)


def test_fma_chain_counts_two_flops_a_step_and_xla_agrees():
    rate = measure.fma_chain_rate(4096, depth=8, repeats=1)
    assert rate["xla_flops"] == 2 * 8 * 4096, "XLA's count of the chain"
    assert rate["flop_per_s"] == pytest.approx(2 * 8 * 4096 / rate["seconds"])


def test_relative_difference_is_the_norm_of_the_difference_over_the_reference():
    a, b = np.array([1.0, 2.0, 2.0]), np.array([1.0, 2.0, 3.0])
    assert measure.relative_difference(a, b) == pytest.approx(1 / np.sqrt(14))
    assert measure.relative_difference(b, b) == 0.0
    assert measure.relative_difference(a, np.zeros(3)) == float("inf")


def test_bench_kinematics_writes_timings_and_positive_costs(tmp_path):
    out = tmp_path / "bench"
    argv = ["bench", "kinematics", "--poses", "16", "--no-fk", "--repeats", "1", "--out", str(out)]
    assert cli.main(argv) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["benchmark"] == "kinematics" and summary["dtype"] == "float64"
    assert summary["jax_version"] == jax.__version__
    assert summary["device"].startswith(jax.default_backend())
    assert "git_commit" in summary and summary["sizes"] == {"poses": 16}
    assert set(summary["programs"]) == {"IK, margins, Jacobian"}, "--no-fk: IK alone"
    for name, program in summary["programs"].items():
        assert program["compile_s"] > 0 and program["run_s_median"] > 0, name
        assert program["count"] == 16 and program["unit"] == "pose", name
        assert program["per_s"] == pytest.approx(16 / program["run_s_median"]), name
        for key, value in program["cost_per_unit"].items():
            assert value > 0, f"{name}: {key} per pose"
        assert program["achieved"]["flop_per_s"] > 0, name
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "ok" and manifest["verb"] == "bench"


def test_sweep_problems_grid_the_targets_and_stack_their_problems():
    from hexjax.config import load_config, with_overlay
    from hexjax.errors import InputError
    from hexjax.jobs import bench as bench_job
    from hexjax.jobs.plan_problem import planning_problem, with_overrides

    config = load_config("configs/thesis.yaml")
    targets, stacked = bench_job._sweep_problems(config, 5)
    span = bench_job.SWEEP_SPAN_MM
    xy = np.array(targets)[:, :2]
    np.testing.assert_allclose(xy[:3], [[-span, -span], [-span, 0.0], [-span, span]])
    np.testing.assert_allclose(xy[3:], [[0.0, -span], [0.0, 0.0]])
    target = config.planner.target.array()
    np.testing.assert_allclose(np.array(targets)[:, 2], target[2] * 1e3)
    np.testing.assert_allclose(
        np.array(targets)[:, 3:], np.broadcast_to(np.degrees(target[3:]), (5, 3))
    )
    # Each problem's data is that of its target's lone planning problem.
    lone = planning_problem(with_overrides(config, target_mm_deg=targets[4]))
    for leaf, own in zip(
        jax.tree.leaves(stacked.data), jax.tree.leaves(lone.problem.data), strict=True
    ):
        assert leaf.shape == (5, *np.shape(own))
        np.testing.assert_array_equal(leaf[4], own)
    far = with_overlay(config, {"planner": {"target": {"z_mm": 500}}})
    with pytest.raises(InputError, match="bench sweep: target"):
        bench_job._sweep_problems(far, 4)


@pytest.mark.expensive
def test_bench_sweep_times_the_batch_against_one_problem(tmp_path):
    out = tmp_path / "sweep"
    argv = ["bench", "sweep", "--problems", "2", "--particles", "4", "--iterations", "2"]
    assert cli.main([*argv, "--repeats", "1", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    batch, one = (summary["programs"][f"MOPSO, {n}"] for n in ("2 problems", "1 problem"))
    assert summary["evaluations"] == batch["count"] > one["count"] > 0
    assert summary["batch_over_one"] == pytest.approx(batch["run_s_median"] / one["run_s_median"])
    assert len(summary["front_sizes"]) == 2 and min(summary["front_sizes"]) >= 1


@pytest.mark.parametrize(
    "args, named",
    [
        (["--loop", "kernel"], "--loop kernel"),
        (["--plant", "mjx", "--loop", "lanes"], "--plant mjx"),
    ],
)
def test_bench_simulate_refuses_a_loop_this_device_or_plant_cannot_run(
    args, named, tmp_path, capsys
):
    argv = ["bench", "simulate", "--batch", "2", *args, "--out", str(tmp_path / "run")]
    assert cli.main(argv) == 2
    assert named in capsys.readouterr().out
