"""The planning layer: the thesis's B-spline trajectories and objectives (SPEC §4, §5, §8.1).

Clamped B-splines (`bspline`); the path parametrisation, its decoding from a decision vector,
the objectives and constraint violation at full fidelity (uniform samples) or low
(Gauss–Legendre quadrature on the knot spans), and the MOPSO problem they make
(`trajectory`). Imports `hexjax.mechanism` and `hexjax.moo`, never a config.
"""

from hexjax.planning.bspline import BSpline as BSpline
from hexjax.planning.trajectory import MotionLimits as MotionLimits
from hexjax.planning.trajectory import PlanningData as PlanningData
from hexjax.planning.trajectory import decode as decode
from hexjax.planning.trajectory import objectives as objectives
from hexjax.planning.trajectory import problem as problem
