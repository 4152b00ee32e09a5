"""The config layer: YAML in, a validated, frozen `Config` out, and the one conversion to pytrees.

Every physical value in YAML carries its unit in its key and is converted to SI once, here.
The unit suffixes, unit-checked field types and error messages (`fields`); the sections and
the `Config` with its parsing and loading (`schema`); case overlays and case files (`cases`);
and the one conversion from a `Config` to the library's pytrees (`convert`: geometry, model,
limits, scenario, controller and MOPSO parameters). Below the config only pytrees and arrays
travel: no library module imports this layer. `convert` is imported by name (it imports the
library); the rest is re-exported here.
"""

from hexjax.config.cases import DEFAULT_CONFIG as DEFAULT_CONFIG
from hexjax.config.cases import case_base as case_base
from hexjax.config.cases import case_on as case_on
from hexjax.config.cases import load_case as load_case
from hexjax.config.cases import merge as merge
from hexjax.config.cases import with_overlay as with_overlay
from hexjax.config.fitting import TunedName as TunedName
from hexjax.config.fitting import TuneSpec as TuneSpec
from hexjax.config.schema import Config as Config
from hexjax.config.schema import ControlSpec as ControlSpec
from hexjax.config.schema import FrictionSpec as FrictionSpec
from hexjax.config.schema import GeometrySpec as GeometrySpec
from hexjax.config.schema import InertiaSpec as InertiaSpec
from hexjax.config.schema import JointSpec as JointSpec
from hexjax.config.schema import MopsoSpec as MopsoSpec
from hexjax.config.schema import PlannerSpec as PlannerSpec
from hexjax.config.schema import PlantSpec as PlantSpec
from hexjax.config.schema import PoseSpec as PoseSpec
from hexjax.config.schema import ServoSpec as ServoSpec
from hexjax.config.schema import SimulationSpec as SimulationSpec
from hexjax.config.schema import SingularitySpec as SingularitySpec
from hexjax.config.schema import WorkspaceSpec as WorkspaceSpec
from hexjax.config.schema import load_config as load_config
from hexjax.config.schema import parse_config as parse_config
from hexjax.errors import ConfigError as ConfigError
