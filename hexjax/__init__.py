"""hexjax: a 6-RSS rotary Stewart platform in JAX.

Kinematics, singularities, workspace, dynamics, B-spline trajectories planned by MOPSO,
and adaptive sliding-mode control, as pure, batched, differentiable JAX functions.
"""

from hexjax.config import Config, ConfigError, load_config
from hexjax.geometry import Geometry
from hexjax.kinematics import UnreachablePoseError

__all__ = ["Config", "ConfigError", "Geometry", "UnreachablePoseError", "load_config"]
__version__ = "0.1.0"
