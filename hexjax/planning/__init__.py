"""The planning layer: the thesis's trajectories and the optimal path planner (SPEC §4, §5, §8).

Clamped B-splines (`bspline`); the path parametrisation, its decoding from a decision vector,
its motion, objectives and constraint margins (`trajectory`); one candidate's evaluation at
full fidelity (uniform samples) or low (Gauss–Legendre quadrature on the knot spans) and the
MOPSO problem it makes (`candidate`). The planner after them: its typed `PlannerSettings`
(`settings`), a `Planning` problem and its batched MOPSO search (`search`), the front's
gradient polish (`front_polish`), the pick re-checked at 1 kHz (`pick`), where a front sits
on the decision box (`bounds`), and the pipeline as one call, `plan` and `plan_batch`
(`planner`). Imports `hexjax.mechanism` and `hexjax.moo`, never a config.
"""

from hexjax.planning.bspline import BSpline as BSpline
from hexjax.planning.candidate import PlanningData as PlanningData
from hexjax.planning.candidate import problem as problem
from hexjax.planning.pick import Pick as Pick
from hexjax.planning.planner import Plan as Plan
from hexjax.planning.planner import conclude as conclude
from hexjax.planning.planner import plan as plan
from hexjax.planning.planner import plan_batch as plan_batch
from hexjax.planning.search import Planning as Planning
from hexjax.planning.search import make_planning as make_planning
from hexjax.planning.search import stack as stack
from hexjax.planning.settings import PlannerSettings as PlannerSettings
from hexjax.planning.trajectory import OBJECTIVE_NAMES as OBJECTIVE_NAMES
from hexjax.planning.trajectory import MotionLimits as MotionLimits
from hexjax.planning.trajectory import decode as decode
from hexjax.planning.trajectory import objectives as objectives
