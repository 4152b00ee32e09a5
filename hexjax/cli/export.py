"""`hexjax export-mjcf`: the MuJoCo model (MJCF) of a config (`hexjax.mjx.mjcf`)."""

from hexjax.cli.common import console, run_directory
from hexjax.cli.options import add_verb, config_file
from hexjax.config import load_config
from hexjax.files.json_file import write_json


def add_parsers(sub) -> None:
    add_verb(sub, "export-mjcf", run, "Write the MuJoCo model (MJCF) of the config.")


def run(args) -> int:
    from hexjax.config import convert
    from hexjax.mjx import mjcf

    config = load_config(config_file(args))
    with run_directory(args, args.out, config, seed=args.seed) as out:
        path = mjcf.write(convert.model(config), config.servo.torque_limit, out)
        write_json(out / "summary.json", {"mjcf": path.name})
        console.print(f"wrote {path} (open it with `python -m mujoco.viewer --mjcf {path}`)")
    return 0
