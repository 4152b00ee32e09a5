"""The tuning loop: a few steps lower the loss; a resumed tuning ends where an uninterrupted
one does (`hexjax.jobs.tune.run`, checkpoints)."""

import pytest

from hexjax import tune
from hexjax.config import with_overlay
from hexjax.jobs import tune as job

SMALL = {"duration_s": 0.2, "training": ["tune/multisine-heavy", "tune/multisine-friction"]}


@pytest.fixture(scope="module")
def small(config):
    return job.problem(with_overlay(config, {"tune": SMALL}))


@pytest.mark.expensive  # minutes of compilation on 2 cores
@pytest.mark.timeout(300)
def test_a_few_steps_lower_the_loss(small):
    opt = tune.optimizer(0.1, 4, 1.0)
    step = tune.make_step(small.loss_of, opt, "forward")
    state = tune.init(small.theta, opt)
    first = None
    for _ in range(4):
        state, info = step(state)
        first = float(info["loss"]) if first is None else first
    assert first == pytest.approx(1.0, rel=1e-9), "the loss starts at 1 (its own reference)"
    after = float(small.loss_of(state.theta)[0])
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
