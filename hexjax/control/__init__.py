"""The control layer: desired motions, controllers, the closed loop and its tuning (SPEC §7, §8.3).

Desired joint motion by inverse kinematics and autodiff (`reference`); sliding-mode, adaptive
sliding-mode and adaptive PD controllers as `init`/`update` pairs (`controllers`); the closed
loop as one `lax.scan` over a plant, the analytic one included (`closed_loop`), which may change
during the run (`plant_change`: a payload picked up or put down, friction rising), and a batch
of them with the batch as every array's last axis (`batched_loop`); a run's tracking figures
(`tracking`: RMSE, largest error, chattering); one run as a
jitted program over its models, the plant chosen by a static argument (`rollout.rollout`);
and the tuning loss over a vmapped batch of scenarios, its gradient and the optax step
(`tuning`). Imports `hexjax.mechanism`, never a config or a file.
"""

from hexjax.control.batched_loop import closed_loops as closed_loops
from hexjax.control.closed_loop import Plant as Plant
from hexjax.control.closed_loop import Rollout as Rollout
from hexjax.control.closed_loop import Scenario as Scenario
from hexjax.control.closed_loop import analytic_plant as analytic_plant
from hexjax.control.controllers import ASMCParams as ASMCParams
from hexjax.control.controllers import make_controller as make_controller
from hexjax.control.plant_change import PlantChange as PlantChange
from hexjax.control.plant_change import PlantShift as PlantShift
from hexjax.control.rollout import AnalyticPlant as AnalyticPlant
