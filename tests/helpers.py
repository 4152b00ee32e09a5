"""Shared test fixtures: the default config, small planner configs, random reachable poses,
an interrupted sweep, what a command printed, the float64 values of a traced program."""

import json
import shutil
from functools import lru_cache
from pathlib import Path

import jax
import jax.extend
import jax.numpy as jnp
import numpy as np
import yaml

from hexjax.config import Config, convert, load_config
from hexjax.jobs import simulate as simulate_job
from hexjax.mechanism.geometry import Geometry
from hexjax.mechanism.workspace import is_feasible, sample_box

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_CONFIG = ROOT / "configs" / "thesis.yaml"

# Box of test poses: |x|, |y| ≤ 60 mm, |z| ≤ 40 mm, |angles| ≤ 8°.
TEST_BOX = np.array([[-0.06, 0.06]] * 2 + [[-0.04, 0.04]] + [[-np.radians(8), np.radians(8)]] * 3)


@lru_cache
def default_config() -> Config:
    return load_config(DEFAULT_CONFIG)


def default_geometry() -> Geometry:
    return convert.geometry(default_config())


def random_feasible_poses(n: int, seed: int = 0, box: np.ndarray = TEST_BOX) -> jax.Array:
    """(n, 6) poses uniform in `box` and feasible for the default config (rejection sampling)."""
    config = default_config()
    geom, limits = convert.geometry(config), convert.pose_limits(config)
    key = jax.random.PRNGKey(seed)
    box = jnp.asarray(box)
    found = []
    count = 0
    while count < n:
        key, sub = jax.random.split(key)
        poses = sample_box(sub, box, 2 * n)
        ok = np.asarray(jax.vmap(lambda p: is_feasible(geom, limits, p))(poses))
        found.append(np.asarray(poses)[ok])
        count += int(ok.sum())
    return jnp.asarray(np.concatenate(found)[:n])


def thesis_path(config, scale, duration=10.0):
    """The desired motion of the thesis test path × scale, over duration s."""
    cfg = config.model_copy(
        update={
            "simulation": config.simulation.model_copy(
                update={"reference_scale": scale, "duration": duration}
            )
        }
    )
    return simulate_job.build_reference(cfg)


# The planner's tiny budget of the fast tests: swarm, repository, iterations, samples, chunk.
TINY_BUDGET = dict(n_particles=8, n_repository=8, n_iterations=4, n_samples=32, checkpoint_every=2)


def planner_config(path: Path, **planner) -> Path:
    """The default config with these `planner` values, written to `path`."""
    data = yaml.safe_load(DEFAULT_CONFIG.read_text())
    data["planner"] = data.get("planner", {}) | planner
    path.write_text(yaml.safe_dump(data))
    return path


def interrupted_sweep(run: Path, into: Path) -> Path:
    """A copy of a finished sweep's run directory as if interrupted before its second chunk."""
    shutil.copytree(run, into)
    (into / "chunks" / "00001.npz").unlink()
    manifest = json.loads((into / "manifest.json").read_text())
    (into / "manifest.json").write_text(json.dumps(manifest | {"status": "interrupted"}))
    return into


def printed(capsys) -> str:
    """What was printed so far, stdout then stderr, its whitespace collapsed to single spaces
    (rich wraps a long message at the terminal's width)."""
    return " ".join(" ".join(capsys.readouterr()).split())


def float64_values(closed: jax.extend.core.ClosedJaxpr) -> list[str]:
    """The primitives (and where they were traced) of every equation of a traced program,
    nested programs included, that makes a float64 value."""
    found = []

    def walk(jaxpr):
        for eqn in jaxpr.eqns:
            if any(getattr(v.aval, "dtype", None) == jnp.float64 for v in eqn.outvars):
                where = jax.extend.source_info_util.summarize(eqn.source_info)
                found.append(f"{eqn.primitive.name} at {where}")
            for param in eqn.params.values():
                for inner in param if isinstance(param, (tuple, list)) else [param]:
                    if isinstance(inner, jax.extend.core.ClosedJaxpr):
                        walk(inner.jaxpr)
                    elif isinstance(inner, jax.extend.core.Jaxpr):
                        walk(inner)

    walk(closed.jaxpr)
    return found
