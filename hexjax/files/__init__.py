"""Files of runs, read and written defensively: above the library, below the config and jobs.

The one YAML loader, alias expansion and size bounded, duplicate keys refused
(`yaml_loader`); the one CSV reader (`csv_reader`) and the pose paths read with it
(`pose_csv`); JSON of numpy values (`json_file`); run directories, their manifest and lock
(`runs`); checkpoints and chunks with the fingerprint of their run (`saved`). No library
module imports this layer.
"""

from hexjax.files.csv_reader import read_table as read_table
from hexjax.files.saved import load as load
from hexjax.files.saved import save as save
from hexjax.files.yaml_loader import read_yaml as read_yaml
