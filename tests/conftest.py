"""Shared fixtures: the bundled examples and a generator of random designs; the compiled
kernels built in a background process while the first tests run."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import feeddrive as fd
from feeddrive.design import with_values

# the suite compiles its kernels itself (below), in the foreground of the tests that need
# them: a first run's background warm-up (feeddrive._compiling) is tested apart, in
# tests/test_first_run.py
os.environ["FEEDDRIVE_COMPILE"] = "foreground"

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "src" / "feeddrive" / "examples"
sys.path.insert(0, str(Path(__file__).parent))

_COMPILING: list[subprocess.Popen] = []


@pytest.fixture(scope="session", autouse=True)
def _compile_kernels_in_the_background():
    """Start compiling the simulator's loop and the closed-loop kernels into numba's cache
    (``_compile_kernels.py``) on the core the first tests leave idle; the kernel tests wait
    (:func:`kernels_compiled`). From a clean checkout this takes about 3 minutes; with the
    cache warm, a few seconds."""
    from feeddrive.analysis import _kernel

    if _kernel.AVAILABLE:
        _COMPILING.append(subprocess.Popen(
            [sys.executable, str(Path(__file__).with_name("_compile_kernels.py"))],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    yield
    for proc in _COMPILING:
        proc.kill()
        proc.wait()


def kernels_compiled(timeout: float = 900.0) -> None:
    """Wait until the background compilation has finished (whatever its outcome: a test that
    then finds no cached kernel compiles it itself)."""
    for proc in _COMPILING:
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()


@pytest.fixture(scope="session")
def lower_axis() -> fd.Design:
    return fd.load_design(EXAMPLES / "xy_table_lower_axis.toml")


@pytest.fixture(scope="session")
def upper_axis() -> fd.Design:
    return fd.load_design(EXAMPLES / "xy_table_upper_axis.toml")


def random_design(base: fd.Design, rng: np.random.Generator, **fixed) -> fd.Design:
    """A random variation of ``base``: mechanics, gains, T_s in [50 us, 2 ms], every feedback
    configuration and integrator form, a computation delay of 0-2 samples."""
    t = float(np.exp(rng.uniform(np.log(50e-6), np.log(2e-3))))
    values = {
        "screw.diameter": rng.uniform(0.012, 0.05),
        "screw.lead": rng.uniform(0.004, 0.03),
        "table.mass": rng.uniform(10, 150),
        "table.damping": float(np.exp(rng.uniform(np.log(5), np.log(2000)))),
        "motor.damping": float(np.exp(rng.uniform(np.log(1e-5), np.log(1e-2)))),
        "structure.damping": float(rng.choice([0.0, rng.uniform(0, 3000)])),
        "controller.sampling_period": t,
        "controller.kp": rng.uniform(10, 300),
        "controller.kv": float(np.exp(rng.uniform(np.log(5), np.log(400)))),
        "controller.ki": rng.uniform(0, 3),
        "controller.tau_vi": rng.uniform(2e-3, 0.1),
        "controller.kf": rng.uniform(0, 1),
        "controller.integrator": str(rng.choice(["lag", "pi"])),
        "controller.position_feedback": str(rng.choice(["table", "motor"])),
        "controller.velocity_feedback": str(rng.choice(["table", "motor"])),
        "controller.computation_delay": int(rng.choice([0, 0, 1, 2])),
    }
    values.update(fixed)
    return with_values(base, values)
