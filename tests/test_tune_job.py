"""The tuning loop: a few steps lower the loss; a resumed tuning ends where an uninterrupted
one does (`hexjax.jobs.tune.run`, checkpoints); the summary's loss is the tuned parameters'. And
what `hexjax tune` refuses before it tunes."""

import json
import os

import jax.numpy as jnp
import numpy as np
import pytest
import yaml

from hexjax import cli
from hexjax.config import convert, with_overlay
from hexjax.control import tuning
from hexjax.errors import ConfigError, InputError
from hexjax.files import saved
from hexjax.jobs import tune as job
from tests.helpers import DEFAULT_CONFIG, printed

SMALL = {"duration_s": 0.2, "training": ["tune/multisine-heavy", "tune/multisine-friction"]}


@pytest.fixture(scope="module")
def small_config(config):
    return with_overlay(config, {"tune": SMALL})


@pytest.fixture(scope="module")
def small(small_config):
    return job.problem(small_config)


@pytest.mark.expensive  # minutes of compilation on 2 cores
@pytest.mark.timeout(300)
def test_a_few_steps_lower_the_loss(small_config, small):
    opt = tuning.optimizer(0.1, 4, 1.0)
    step = tuning.make_step(small.loss_of, opt, "forward")
    state = tuning.start(step, small.theta, opt, len(small.titles))
    initial = small.evaluate(small.theta)
    np.testing.assert_allclose(state.initial, initial, rtol=1e-12, err_msg="measured reference")
    first = None
    for _ in range(4):
        state, info = step(state)
        first = float(info["loss"]) if first is None else first
    spec, limit = small_config.tune, small_config.servo.torque_limit
    hinge = spec.chattering_weight * max(1.0 - spec.chattering_margin, 0.0) ** 2  # ratio 1
    torque = spec.torque_weight * float(np.mean(initial.excess)) / limit**2
    start = 1.0 + hinge + torque  # each worst-axis RMSE is its own reference at the start
    assert first == pytest.approx(start, rel=1e-9), f"the loss starts at {start}"
    after = float(small.loss_of(state.theta, initial)[0])
    assert after < 0.97 * first, f"loss {first:.4f} → {after:.4f} after four steps"


@pytest.mark.expensive  # minutes of compilation on 2 cores
@pytest.mark.timeout(400)
def test_resumed_tuning_ends_where_an_uninterrupted_one_does(config, tmp_path):
    cfg = with_overlay(config, {"tune": SMALL | {"held_out": [], "checkpoint_every": 1}})
    (tmp_path / "whole").mkdir()
    whole = job.run(cfg, tmp_path / "whole", steps=2)

    def interrupt(done, total, loss, grad_norm):
        raise KeyboardInterrupt

    (tmp_path / "cut").mkdir()
    with pytest.raises(KeyboardInterrupt):
        job.run(cfg, tmp_path / "cut", steps=2, progress=interrupt)
    resumed = job.run(cfg, tmp_path / "cut", steps=2, resume=True)
    assert resumed["loss_history"] == whole["loss_history"], "the same losses, step by step"
    assert resumed["tuned"] == whole["tuned"], "the same tuned parameters"
    assert (tmp_path / "cut" / "loss.png").stat().st_size > 0


# --- the command line -------------------------------------------------------------------------


class _Tuned(Exception):
    """Raised in place of the tune job: the command reached it."""


@pytest.fixture
def no_tuning(monkeypatch):
    """`hexjax.jobs.tune.run` raises `_Tuned`; XLA_FLAGS restored after the test."""
    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))

    def reached(*args, **kwargs):
        raise _Tuned

    monkeypatch.setattr(job, "run", reached)


def _files(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir()} if folder.exists() else None


@pytest.mark.parametrize("verb", ["workspace", "plan", None], ids=["workspace", "plan", "none"])
def test_resume_of_no_tune_run_exits_2_and_writes_nothing(verb, tmp_path, no_tuning, capsys):
    run = tmp_path / "run"
    if verb is not None:
        run.mkdir()
        status = "ok" if verb == "workspace" else "interrupted"
        manifest = {"verb": verb, "seed": 0, "status": status, "command": ["hexjax", verb]}
        (run / "manifest.json").write_text(json.dumps(manifest))
        (run / "config.yaml").write_text(DEFAULT_CONFIG.read_text())
        (run / "summary.json").write_text("{}")
    before = _files(run)
    capsys.readouterr()
    assert cli.main(["tune", "--resume", str(run)]) == 2
    said = printed(capsys)
    assert f"--resume {run}: no tune run to continue there" in said, said
    assert _files(run) == before, "nothing written"


def test_a_resumed_tune_keeps_its_steps(tmp_path, no_tuning, monkeypatch, capsys):
    run, asked = tmp_path / "run", []

    def interrupted(config, out, *, steps=None, **kwargs):
        asked.append((config.tune.steps, steps))
        raise KeyboardInterrupt

    monkeypatch.setattr(job, "run", interrupted)
    argv = ["tune", "--config", str(DEFAULT_CONFIG), "--out", str(run), "--steps", "3"]
    assert cli.main(argv) == 130
    assert cli.main(["tune", "--resume", str(run)]) == 130
    assert asked == [(3, 3), (3, 3)], "the resumed run tunes the 3 steps it was started with"
    capsys.readouterr()
    assert cli.main(["tune", "--resume", str(run), "--steps", "5"]) == 2
    said = printed(capsys)
    assert "--steps would change it" in said and "--steps 3)" in said, said
    assert len(asked) == 2, "not run"


@pytest.mark.parametrize("field", ["training", "held_out"])
def test_an_unknown_case_exits_2_before_the_run(field, tmp_path, no_tuning, capsys):
    data = yaml.safe_load(DEFAULT_CONFIG.read_text())
    data["tune"] = {field: ["tune/held-heavy", "tune/nope"]}
    path, run = tmp_path / "config.yaml", tmp_path / "run"
    path.write_text(yaml.safe_dump(data))
    capsys.readouterr()
    assert cli.main(["tune", "--config", str(path), "--out", str(run)]) == 2
    said = printed(capsys)
    assert f"tune.{field}: case 'tune/nope'" in said, said
    assert not run.exists(), "no run folder written"


@pytest.mark.parametrize("field", ["training", "held_out"])
def test_the_job_checks_every_case_before_it_tunes(field, config, tmp_path, monkeypatch):
    def tuned(config):
        raise AssertionError("the tuning problem built: the case was not checked before")

    monkeypatch.setattr(job, "problem", tuned)
    bad = with_overlay(config, {"tune": {field: ["tune/nope"]}})
    with pytest.raises(ConfigError, match=f"tune.{field}: case 'tune/nope'"):
        job.run(bad, tmp_path)
    assert not list(tmp_path.iterdir()), "nothing written"


@pytest.fixture
def toy(config, monkeypatch):
    """`hexjax.jobs.tune.problem` gives a quadratic stand-in for the closed loop (it compiles
    at once); the toy `Tuning`."""
    base = convert.controller_params(config.control)
    theta = tuning.from_params(base, False)

    def loss_of(th, initial, multipliers=None):
        value = jnp.sum((th - theta - 1.0) ** 2)
        return value, (value[None], tuning.unit_metrics(1, th.dtype))

    toy = job.Tuning(["toy"], None, base, theta, loss_of, None)
    monkeypatch.setattr(job, "problem", lambda config, seed=0: toy)
    return toy


def test_the_summarys_loss_is_that_of_the_tuned_parameters(config, tmp_path, toy):
    theta, loss_of = toy.theta, toy.loss_of
    summary = job.run(with_overlay(config, {"tune": {"held_out": []}}), tmp_path, steps=1)
    with np.load(tmp_path / job.CHECKPOINT) as saved:
        tuned = saved["leaf0"]  # the state's first leaf: θ after the step
    assert summary["loss"] == pytest.approx(float(loss_of(tuned, None)[0]), rel=1e-12)
    assert summary["loss_history"] == [float(loss_of(theta, None)[0]), summary["loss"]]
    assert summary["loss"] < summary["loss_history"][0], "one step lowered it"


@pytest.mark.parametrize(
    "change, named",
    [
        ({"steps": 2}, "steps: 1 there, 2 here"),
        ({"seed": 3}, "seed: 0 there, 3 here"),
        ({"learning_rate": 0.5}, "tune.learning_rate"),
    ],
)
def test_a_checkpoint_of_another_tuning_is_refused_before_any_step(
    config, tmp_path, toy, monkeypatch, change, named
):
    cfg = with_overlay(config, {"tune": {"held_out": []}})
    job.run(cfg, tmp_path, steps=1)
    options = {"steps": change.get("steps", 1), "seed": change.get("seed", 0)}
    other = with_overlay(cfg, {"tune": {k: v for k, v in change.items() if k not in options}})
    monkeypatch.setattr(tuning, "make_step", lambda *a: pytest.fail("a step was made"))
    with pytest.raises(InputError, match=f"checkpoint.npz was saved by another run: .*{named}"):
        job.run(other, tmp_path, resume=True, **options)


def test_a_checkpoint_of_another_tuner_state_is_refused(config, tmp_path, toy):
    """A checkpoint whose state has other arrays than this version's (an older tuner's) is
    refused by name, not unflattened into the wrong leaves."""
    cfg = with_overlay(config, {"tune": {"held_out": []}})
    job.run(cfg, tmp_path, steps=1)
    path = tmp_path / job.CHECKPOINT
    mark = saved.fingerprint("tune", cfg, steps=1, seed=0)
    arrays = saved.load(path, mark)
    last = max(int(name[4:]) for name in arrays if name.startswith("leaf"))
    saved.save(path, {k: v for k, v in arrays.items() if k != f"leaf{last}"}, mark)
    with pytest.raises(saved.SavedFileError, match=r"checkpoint.npz: its tuner state .* not this"):
        job.run(cfg, tmp_path, resume=True, steps=1)
