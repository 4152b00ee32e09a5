"""The multi-objective layer: problem-agnostic MOPSO (SPEC §5) and the gradient polish (§8.2).

It knows nothing of hexapods (it imports only `hexjax.runtime`): a box-bounded problem whose
data are traced arrays, and its batched, sharded evaluation (`problem`); the swarm and one
iteration (`swarm`); the repository, constraint domination and the adaptive-grid and crowding
archives (`archive`); the run, one compiled program for a batch of problems (`mopso`); the
hypervolume of a front, exact and differentiable (`indicators`); the gradient polish of a
front (`polish`); and standard test problems (`standard_problems`: ZDT, DTLZ2, SRN).
"""

from hexjax.moo.indicators import hypervolume as hypervolume
from hexjax.moo.mopso import Params as Params
from hexjax.moo.mopso import Result as Result
from hexjax.moo.mopso import Sizes as Sizes
from hexjax.moo.mopso import run as run
from hexjax.moo.mopso import run_batch as run_batch
from hexjax.moo.problem import Points as Points
from hexjax.moo.problem import Problem as Problem
from hexjax.moo.problem import evaluate as evaluate
