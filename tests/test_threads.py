"""How the kernels' OpenMP threads wait: asleep unless the user chose otherwise.

The spinning default held a busy machine's core and made a call on a few designs take
8–16 ms instead of 0.4 ms (``benchmarks/bench_small_batch.py``); the policy is read by
the OpenMP library when numba starts its threads, so it must be in the environment
before the first parallel kernel runs — checked in a fresh interpreter.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

PROBE = """
import os
import numpy as np
import ehsd
from ehsd.compute import jit
ehsd.step_quality(ehsd.preset("paper"), ehsd.RealPD(k=np.linspace(2, 6, 40), T=0.04))  # parallel
import numba
print(os.environ.get("OMP_WAIT_POLICY"), numba.threading_layer())
"""


@pytest.mark.slow
@pytest.mark.parametrize(("given", "expected"), [(None, "PASSIVE"), ("active", "active")])
def test_the_threads_sleep_unless_the_user_chose(given: str | None, expected: str) -> None:
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    if given is not None:
        env["OMP_WAIT_POLICY"] = given
    out = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True
    ).stdout.split()
    assert out[0] == expected
