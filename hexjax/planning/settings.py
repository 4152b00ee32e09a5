"""The planner's settings: budget, fidelity, polish and pick, as one typed, hashable tuple.

`PlannerSettings` is what `hexjax.planning.plan` takes besides the problem and the key; its
fields are the config's ``planner`` section's (`hexjax.config.convert.planner_settings` builds
it), in SI. A few sizes left None mean "the default for JAX's backend": `evaluation_batch`,
`batch_problems` and `polish_batch` resolve them.
"""

import math
from typing import NamedTuple

import jax

from hexjax.moo.mopso import Params
from hexjax.planning.trajectory import N_INTERVALS

__all__ = [
    "PlannerSettings",
    "batch_problems",
    "check_capacity",
    "check_samples",
    "evaluation_batch",
    "polish_batch",
]


class PlannerSettings(NamedTuple):
    """The planner's settings; the defaults are the thesis's (Tables 5-2, 5-3) and the config's.

    Every field is a Python value (static: a changed value may be a new program).
    """

    n_particles: int = 200  # nPop
    n_repository: int = 100  # nRep
    n_iterations: int = 200  # MaxIt
    n_samples: int = 1000  # samples per trajectory at full fidelity
    fidelity: str = "low"  # the search's evaluation: "low" (quadrature, SPEC §8.1) or "full"
    quadrature_nodes: int = 4  # low fidelity: Gauss–Legendre nodes a knot span
    search_dtype: str = "float64"  # the search's float type; every later step is float64
    polish: bool = True  # gradient polish of the front (SPEC §8.2)
    polish_steps: int = 40  # adam steps a front member
    polish_learning_rate: float = 0.03  # in decision units (intervals: s)
    polish_hypervolume_steps: int = 0  # adam steps of the members together up the hypervolume
    polish_hypervolume_learning_rate: float = 0.003  # in decision units
    polish_gap_fill: bool = True  # polish the rays the front leaves uncovered, to capacity
    polish_batch: int | None = None  # members a device polishes together (`polish_batch`)
    evaluation_batch: int | None = None  # candidates evaluated together (`evaluation_batch`)
    check_step: float = 1e-3  # s, the pick's re-check step (Table 5-2)
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0)  # the pick's weights on (t, L, τ)
    checkpoint_every: int = 10  # iterations a device call (and between callbacks)
    batch_problems: int | None = None  # problems a batched search holds (`batch_problems`)
    interval: tuple[float, float] = (0.01, 1.0)  # s, bounds of each knot interval Δt_j
    increment: tuple[float, float] = (0.01, 1.0)  # bounds of each increment C_n (Eq. 3-13)
    # MOPSO's hyperparameters (Coello 2004, thesis Table 5-3); their ``n_iterations`` is
    # ignored: the search runs this tuple's.
    mopso: Params = Params()


def _chosen_or_default(chosen: int | None, on_cpu: int | None, otherwise: int | None):
    """A size: ``chosen`` where set, else the default for JAX's backend."""
    return chosen or (on_cpu if jax.default_backend() == "cpu" else otherwise)


def evaluation_batch(settings: PlannerSettings, quadrature_nodes: int | None) -> int | None:
    """Candidates evaluated together at full fidelity (``quadrature_nodes`` None) or by
    quadrature: ``settings.evaluation_batch``, or its default (on a CPU 1 at full fidelity
    and 4 by quadrature, on a GPU None: the whole swarm)."""
    on_cpu = 1 if quadrature_nodes is None else 4
    return _chosen_or_default(settings.evaluation_batch, on_cpu, None)


def batch_problems(settings: PlannerSettings) -> int:
    """Problems a batched MOPSO program holds: ``settings.batch_problems``, or its default
    (1 on a CPU, 8 on a GPU)."""
    return _chosen_or_default(settings.batch_problems, 1, 8)


def polish_batch(settings: PlannerSettings) -> int | None:
    """Members a device polishes together: ``settings.polish_batch``, or its default (8 on a
    CPU; on a GPU None, each device's whole share at once)."""
    return _chosen_or_default(settings.polish_batch, 8, None)


def check_samples(duration: float, step: float) -> int:
    """Samples of a ``duration`` s motion re-checked at most ``step`` s apart, ends included."""
    return math.ceil(round(duration / step, 9)) + 1


def check_capacity(settings: PlannerSettings) -> int:
    """Samples of the longest motion the bounds allow (six longest intervals), at check_step."""
    return check_samples(N_INTERVALS * settings.interval[1], settings.check_step)
