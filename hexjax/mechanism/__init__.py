"""The mechanism layer: the 6-RSS rotary Stewart platform as pure, batched JAX functions.

The joint layout as a pytree and ZYX Euler angles (`geometry`, `rotations`, SPEC §1);
closed-form inverse kinematics, Newton forward kinematics, Jacobians (`kinematics`, §2);
type I and II singularity measures and the batched linear algebra they use (`singularity`,
`linalg`, §2); feasibility margins, scans and volumes of the workspace (`workspace`, thesis
Ch. 3.1); Lagrangian dynamics by autodiff, its joint-space form and RK4 (`dynamics`,
`joint_space`, `integrate`, §3); a sampled motion (`motion`); the crank motion, torques
and margins of a whole sampled path at once (`path_dynamics`, §2, §3, §5); and the task-space
terms and forward dynamics of many states at once, in closed form (`state_dynamics`, §3,
§7). Imports only `hexjax.runtime` and `hexjax.errors`.
"""

from hexjax.mechanism.dynamics import Model as Model
from hexjax.mechanism.dynamics import crank_torques as crank_torques
from hexjax.mechanism.dynamics import forward_dynamics as forward_dynamics
from hexjax.mechanism.dynamics import inverse_dynamics as inverse_dynamics
from hexjax.mechanism.geometry import Geometry as Geometry
from hexjax.mechanism.kinematics import UnreachablePoseError as UnreachablePoseError
from hexjax.mechanism.kinematics import forward_kinematics as forward_kinematics
from hexjax.mechanism.kinematics import inverse_kinematics as inverse_kinematics
from hexjax.mechanism.kinematics import jacobian as jacobian
from hexjax.mechanism.motion import Motion as Motion
from hexjax.mechanism.path_dynamics import crank_motion as crank_motion
from hexjax.mechanism.singularity import type1_measure as type1_measure
from hexjax.mechanism.singularity import type2_measure as type2_measure
from hexjax.mechanism.workspace import PoseLimits as PoseLimits
from hexjax.mechanism.workspace import pose_margins as pose_margins
