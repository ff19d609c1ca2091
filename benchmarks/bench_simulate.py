"""Wall time of the circular-test simulator, its numba and numpy time loops, against a naive
scipy solve_ivp simulation.

Cases (lower-axis example with Coulomb friction at the table and the motor, T_s = 0.5 ms):
1. one two-axis circular test of about 4 s, with the compiled (numba, the default) and the
   numpy time loop;
2. a batch of 1000 designs (K_p and K_v varied), all in one batched simulation, compiled; the
   numpy loop on the first 100 of them (measured, not extrapolated).

The naive simulation runs the same controller sample by sample and integrates the continuous
nonlinear plant between samples with solve_ivp (RK45, friction smoothed by tanh(v/1e-4) so that
the integrator can step over it). It is timed on one axis pair; its batch time is that times the
number of designs, since it has no batch dimension.

Run: python benchmarks/bench_simulate.py [--batch N]
"""

from __future__ import annotations

import os

# the kernels timed here are compiled ones: no numpy while a first run's warm-up compiles them
# (feeddrive._compiling); this machine's cache is compiled by the benchmark's own first call
os.environ.setdefault("FEEDDRIVE_COMPILE", "foreground")

import argparse
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import feeddrive as fd
from feeddrive.design import with_values
from feeddrive.model import two_mass_of
from feeddrive.timedomain import circle as circle_module
from feeddrive.timedomain import circle_command, circular_tests
from feeddrive.timedomain.simulate import simulated

EXAMPLE = Path(__file__).resolve().parents[1] / "src/feeddrive/examples/xy_table_lower_axis.toml"
FRICTION = {"friction.table_coulomb": 30.0, "friction.motor_coulomb": 0.02}
REVOLUTIONS = 1.2  # about 4 s at 3000 mm/min on R = 25 mm with the acceleration ramps


def naive_axis(design: fd.Design, command: np.ndarray) -> np.ndarray:
    """The same sampled loop, the plant integrated by solve_ivp between samples."""
    m = two_mass_of(design)
    j, mass, r, eta = (float(getattr(m, k)) for k in ("motor_side_inertia", "table_mass",
                                                      "lead_ratio", "efficiency"))
    k_eq, b_m, b_t, k_t = (float(getattr(m, k)) for k in ("equivalent_stiffness", "motor_damping",
                                                          "table_damping", "torque_per_volt"))
    c = design.controller
    f_c, t_c = design.friction.table_coulomb, design.friction.motor_coulomb
    t = c.sampling_period
    p = np.exp(-t / c.tau_vi)
    g = t / c.tau_vi

    def rhs(_, s, u):
        theta, omega, x, v = s
        f = k_eq * (r * theta - x)
        return [omega,
                (k_t * u - b_m * omega - r / eta * f - t_c * np.tanh(omega / 1e-2)) / j,
                v,
                (f - b_t * v - f_c * np.tanh(v / 1e-4)) / mass]

    state = [command[0] / r, 0.0, command[0], 0.0]
    w, q, prev = 0.0, command[0], command[0]
    out = np.empty(command.size)
    for k, xc in enumerate(command):
        y = r * state[0]  # motor-side position feedback (the example's configuration)
        out[k] = state[2]
        e = c.kp * (xc - y) + c.kf * (xc - prev) / t - (y - q) / t
        u = c.kv * (1 + g * c.ki) * e + c.kv * g * c.ki * p * w
        w, q, prev = p * w + e, y, xc
        sol = solve_ivp(rhs, (0.0, t), state, args=(u,), rtol=1e-8, atol=1e-12)
        state = sol.y[:, -1]
    return out


def with_engine(engine: str) -> None:
    """circular_tests with the simulator's time loop chosen."""
    circle_module.simulated = lambda *a, **k: simulated(*a, engine=engine, **k)


def best_of(repeat: int, fun) -> float:
    runs = []
    for _ in range(repeat):  # the best: the machine is shared
        t0 = time.perf_counter()
        fun()
        runs.append(time.perf_counter() - t0)
    return min(runs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=1000)
    args = parser.parse_args()
    design = with_values(fd.load_design(EXAMPLE), FRICTION)
    op = design.operation
    t_s = design.controller.sampling_period
    times, s, _ = circle_command(op.circle_radius, op.feed, op.max_acceleration, REVOLUTIONS, t_s)
    duration = times[-1]

    t0 = time.perf_counter()
    circular_tests([(design, design)], revolutions=0.2)  # compiles, or loads numba's cache
    first = time.perf_counter() - t0
    one = {}
    for engine, repeat in (("numba", 3), ("numpy", 2)):
        with_engine(engine)
        one[engine] = best_of(repeat, lambda: circular_tests([(design, design)],
                                                             revolutions=REVOLUTIONS))
    ours_one = one["numba"]

    rng = np.random.default_rng(0)
    batch = [with_values(design, {"controller.kp": rng.uniform(80, 250),
                                  "controller.kv": rng.uniform(60, 200)})
             for _ in range(args.batch)]
    batch_s = {}
    for engine, designs in (("numba", batch), ("numpy", batch[:100])):
        with_engine(engine)
        t0 = time.perf_counter()
        circular_tests([(d, d) for d in designs], revolutions=REVOLUTIONS)
        batch_s[engine] = (len(designs), time.perf_counter() - t0)
    ours_batch = batch_s["numba"][1]

    phi = s / op.circle_radius
    t0 = time.perf_counter()
    naive_axis(design, op.circle_radius * np.cos(phi))
    naive_axis(design, op.circle_radius * np.sin(phi))
    naive_one = time.perf_counter() - t0

    print(f"circle: {duration:.2f} s of motion at T_s = {t_s * 1e3:g} ms, with friction")
    print(f"first call of the compiled loop (compile, or load numba's cache): {first:.2f} s")
    print(f"one two-axis test : feeddrive {ours_one * 1e3:.1f} ms (numba, best of 3), numpy loop "
          f"{one['numpy'] * 1e3:.1f} ms (ratio {one['numpy'] / ours_one:.1f}x), naive solve_ivp "
          f"{naive_one:.2f} s (ratio {naive_one / ours_one:,.0f}x)")
    n_np, t_np = batch_s["numpy"]
    print(f"batch of {n_np} designs with the numpy loop: {t_np:.2f} s, "
          f"{t_np / n_np * 1e3:.1f} ms per design; numba {ours_batch / args.batch * 1e3:.2f} ms "
          f"per design (ratio {(t_np / n_np) / (ours_batch / args.batch):.1f}x)")
    print(f"batch of {args.batch} designs: feeddrive {ours_batch:.2f} s, naive (estimated "
          f"{args.batch} x one test) {naive_one * args.batch:,.0f} s, "
          f"ratio {naive_one * args.batch / ours_batch:,.0f}x")


if __name__ == "__main__":
    main()
