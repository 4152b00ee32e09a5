"""`hexjax.runtime.sharding`: padding, blocks over devices, one computation over two processes."""

import os
import signal
import socket
import subprocess
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from numpy.testing import assert_array_equal

from hexjax.runtime import sharding
from tests.helpers import ROOT
from tests.subprocesses import finish, start

# Two processes of one CPU device each join, lay 6 rows (padded to 8) over their 2 devices,
# square them block by block, and each print the whole result.
TWO_PROCESSES = """
import sys
import jax, numpy as np
from hexjax.runtime import sharding
jax.config.update("jax_num_cpu_devices", 1)
sharding.join(sys.argv[1], 2, int(sys.argv[2]))
grid = sharding.mesh()
rows = sharding.pad(np.arange(6.0)[:, None], sharding.padded_length(6, grid.size))
shift = sharding.put(np.array(0.5), grid, batched=False)
square = jax.jit(sharding.map_blocks(lambda x, s: x**2 + s, grid, n_batched=1))
print(grid.size, sharding.fetch(square(sharding.put(rows, grid), shift))[:6, 0].tolist())
"""


def test_padding_repeats_the_last_row():
    assert [sharding.padded_length(n, 4) for n in (0, 1, 4, 5)] == [4, 4, 4, 8]
    padded = sharding.pad({"a": jnp.arange(3.0), "b": jnp.ones((3, 2))}, 4)
    assert_array_equal(padded["a"], [0, 1, 2, 2])
    assert padded["b"].shape == (4, 2)


@pytest.mark.parametrize("n_devices", [1, 2])
def test_blocks_over_devices_give_the_rows_of_one_program(n_devices):
    grid = sharding.mesh(n_devices)
    rows = jnp.arange(8.0).reshape(4, 2)

    def block(x, scale):
        assert x.shape[0] == 4 // n_devices, "each device gets its block"
        return jnp.sum(x, axis=1) * scale

    got = jax.jit(sharding.map_blocks(block, grid, n_batched=1))(rows, jnp.asarray(3.0))
    assert_array_equal(sharding.fetch(got), np.sum(np.asarray(rows), axis=1) * 3.0)


def test_rows_dealt_in_turn_and_batches_run_up_to_the_last_live_row():
    deal = sharding.dealt(6, 2)
    assert_array_equal(deal, [0, 2, 4, 1, 3, 5]), "block j holds rows j, j + 2, ..."
    assert_array_equal(deal[np.argsort(deal)], np.arange(6)), "argsort finds a row's position"
    rows = (jnp.arange(9.0),)
    for count, touched in ((0, 0), (1, 3), (3, 3), (4, 6), (9, 9)):
        out = jax.jit(sharding.batch_loop, static_argnums=(0, 3))(
            lambda a: a * 10, rows, count, 3, jnp.full(9, -1.0)
        )
        want = np.where(np.arange(9) < touched, np.arange(9.0) * 10, -1.0)
        assert_array_equal(out, want), f"count {count}: batches of 3 up to row {touched}"


def test_too_many_devices_is_refused():
    with pytest.raises(ValueError, match="n_devices"):
        sharding.mesh(jax.device_count() + 1)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


@pytest.mark.timeout(120)
def test_two_processes_compute_one_sharded_batch():
    coordinator = f"localhost:{_free_port()}"
    env = os.environ | {"PYTHONPATH": str(ROOT)}
    env.pop("XLA_FLAGS", None)
    command = [sys.executable, "-c", TWO_PROCESSES, coordinator]
    workers = [
        subprocess.Popen([*command, str(i)], cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)
        for i in range(2)
    ]
    outputs = [w.communicate(timeout=100)[0] for w in workers]
    assert [w.returncode for w in workers] == [0, 0], outputs
    expected = f"2 {[float(x) ** 2 + 0.5 for x in range(6)]}"
    for output in outputs:
        assert output.strip().splitlines()[-1] == expected, output


def _lone_process(process_id: int, port: int, timeout: str) -> subprocess.Popen:
    """`hexjax sweep gains` as one of two processes whose peer never comes."""
    argv = ["sweep", "gains", "--param", "kp_rate=0.1:1:2", "--coordinator", f"localhost:{port}"]
    argv += ["--processes", "2", "--process-id", str(process_id)]
    return start([*argv, "--coordinator-timeout", timeout, "--out", "runs/never-written"])


@pytest.mark.timeout(120)
@pytest.mark.parametrize("process_id", [0, 1])
def test_a_process_whose_peer_never_comes_exits_2_after_its_timeout(process_id):
    began = time.monotonic()
    status, output = finish(_lone_process(process_id, _free_port(), "3"))
    assert status == 2, f"exit {status}:\n{output}"
    assert "the other processes did not join within 3 s" in output, output
    assert "--coordinator-timeout" in output and "Check failure" not in output, output
    assert time.monotonic() - began < 60, "its own timeout, not JAX's five minutes"


@pytest.mark.timeout(120)
def test_ctrl_c_stops_a_process_waiting_for_its_peer():
    port = _free_port()
    process = _lone_process(0, port, "100")
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # process 0 listens once it waits for its peer
        with socket.socket() as s:
            if s.connect_ex(("localhost", port)) == 0:
                break
        time.sleep(0.1)
    time.sleep(0.5)
    began = time.monotonic()
    process.send_signal(signal.SIGINT)
    status, output = finish(process)
    assert status == 130, f"exit {status}:\n{output}"
    assert "interrupted" in output and "Traceback" not in output, output
    assert time.monotonic() - began < 20, "Ctrl-C heard while waiting"
