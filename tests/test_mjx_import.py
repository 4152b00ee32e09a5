"""hexjax's MJX plant imports MJX without its notices about the optional Warp backend."""

import subprocess
import sys

from hexjax.mjx.mujoco_mjx import without_warp_notices


def test_importing_the_mjx_plant_prints_nothing():
    done = subprocess.run(
        [sys.executable, "-c", "import hexjax.mjx.plant"], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout == "", "no 'Failed to import warp' notices"
    assert "Failed to import" not in done.stderr


def test_only_the_warp_notices_are_dropped():
    printed = (
        "Failed to import warp: No module named 'warp'\n"
        "something else MJX said\n"
        "Failed to import mujoco_warp: No module named 'warp'\n"
    )
    assert without_warp_notices(printed) == "something else MJX said\n"
