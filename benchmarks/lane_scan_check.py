"""`hexjax.runtime.lane_scan` against `lax.scan` on this machine's device (its test, as a
script for a machine without the test dependencies).

    PYTHONPATH=. python benchmarks/lane_scan_check.py
"""

import jax

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")

from tests import test_lane_scan  # noqa: E402

if __name__ == "__main__":
    for seed in (0, 1):
        test_lane_scan.test_scan_equals_lax_scan(seed)
    print(jax.devices(), "lane_scan equals lax.scan")
