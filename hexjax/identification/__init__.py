"""The identification layer: the plant's parameters fitted to recorded runs, by gradient.

What can be fitted and the coordinates that keep it physical (`parameters`); a recording cut
into windows replayed through the analytic plant, multiple shooting (`shooting`);
Levenberg–Marquardt with the windows' states eliminated (`least_squares`); the fit with its
standard errors and unidentifiable directions (`fit`); a motion to record, the planner's
B-spline of most information for the fit (`excitation`). Imports `hexjax.mechanism`,
`hexjax.control`, `hexjax.planning` and `hexjax.moo`, never a config or a file.
"""

from hexjax.identification.excitation import Excitation as Excitation
from hexjax.identification.excitation import Information as Information
from hexjax.identification.fit import Identification as Identification
from hexjax.identification.fit import Settings as Settings
from hexjax.identification.fit import identify as identify
from hexjax.identification.parameters import Free as Free
from hexjax.identification.parameters import PlantParameters as PlantParameters
from hexjax.identification.parameters import plant_model as plant_model
from hexjax.identification.shooting import Noise as Noise
from hexjax.identification.shooting import Recording as Recording
