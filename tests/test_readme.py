"""The README's Python example runs as written (at smaller sizes), and its precision statement
holds: hexjax computes in the float type JAX is set to, and importing it changes nothing."""

import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from tests.helpers import ROOT

MARKER = "<!-- tests/test_readme.py runs the next python block -->"
# The example's sizes → the test's: each must be found, so that an edit of the README's
# sizes fails here rather than running minutes (the polish compiles for minutes: off).
SMALLER = {
    "PlannerSettings(n_particles=40, n_iterations=20)": (
        "PlannerSettings(n_particles=8, n_iterations=4, n_samples=32, polish=False)"
    ),
    "np.arange(1000) * dt": "np.arange(100) * dt",
    "steps=10, clip_norm": "steps=2, clip_norm",
    "for _ in range(10):": "for _ in range(2):",
}


def readme_example() -> str:
    """The python block that follows `MARKER` in README.md."""
    text = (ROOT / "README.md").read_text()
    found = re.search(re.escape(MARKER) + r"\n```python\n(.*?)\n```", text, re.S)
    assert found, f"README.md: no python block after {MARKER}"
    return found.group(1)


@pytest.mark.slow  # minutes: the planner's, the closed loop's and the tuning's programs compile
def test_the_readme_example_runs_and_does_what_it_says(tmp_path, monkeypatch):
    code = readme_example()
    for large, small in SMALLER.items():
        assert code.count(large) == 1, f"README example: {large!r} not found once"
        code = code.replace(large, small)
    code = code.replace('"front.png"', repr(str(tmp_path / "front.png")))
    monkeypatch.chdir(ROOT)
    names: dict = {}
    exec(compile(code, "README.md", "exec"), names)

    plan = names["plan"]
    assert plan.pick.objectives.dtype == np.float64, "the example runs in float64"
    assert np.all(np.isfinite(plan.pick.objectives)), "the pick's objectives"
    assert plan.pick.motion.t[-1] == pytest.approx(plan.pick.objectives[0], rel=1e-12)
    assert (tmp_path / "front.png").read_bytes()[:4] == b"\x89PNG", "the front plotted"
    rmse = np.asarray(names["tracking"].figures(names["run"], names["desired"], 1e-3).rmse)
    assert rmse.shape == (6,) and np.all(np.isfinite(rmse)) and not bool(names["run"].diverged)
    runs = names["tracking"].figures(names["runs"], names["desired"], 1e-3)
    assert runs.rmse.shape == (8, 6) and np.all(np.isfinite(runs.rmse)), "eight runs' figures"
    assert np.ptp(np.asarray(runs.chattering)) > 0, "the switching gains matter"
    assert int(names["state"].step) == 2 and np.isfinite(float(names["info"]["loss"]))
    tuned, start = names["tuned"], names["params"]
    assert not np.allclose(tuned.sliding.switching_gain, start.sliding.switching_gain), (
        "the tuning moved the switching gain"
    )


PRECISION = """
import json, jax, numpy as np
if {enable}:
    jax.config.update("jax_enable_x64", True)
before = bool(jax.config.jax_enable_x64)
import hexjax, hexjax.planning, hexjax.control, hexjax.mechanism
from hexjax.mechanism.kinematics import inverse_kinematics
after = bool(jax.config.jax_enable_x64)
q = inverse_kinematics(hexjax.geometry_of(hexjax.load_config("configs/thesis.yaml")), np.zeros(6))
print(json.dumps(dict(before=before, after=after, dtype=str(q.dtype))))
"""


@pytest.mark.parametrize(("enable", "dtype"), [(False, "float32"), (True, "float64")])
def test_hexjax_computes_in_the_float_type_jax_is_set_to(enable, dtype):
    env = {k: v for k, v in os.environ.items() if k != "JAX_ENABLE_X64"}
    env["PYTHONPATH"] = str(ROOT)
    done = subprocess.run(
        [sys.executable, "-c", PRECISION.format(enable=enable)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    assert seen["before"] is enable and seen["after"] is enable, "importing hexjax changes nothing"
    assert seen["dtype"] == dtype, f"inverse kinematics in {seen['dtype']}"
