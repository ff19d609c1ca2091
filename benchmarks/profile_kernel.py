"""Where a design's time goes in the compiled grid search, or (``--search certified``, the
default search) the certified one, stage by stage, on one core.

The kernel's own stages (feeddrive.analysis._kernel) run on N random designs of
bench_evaluate.py, stopping after each stage in turn; each stage's time is the difference
between two consecutive runs. Unstable designs stop after the eigenvalues, as in the kernel.
The last stage runs the kernel's whole pass of a design (``_design``): what it adds is the
margins from the roots, the bandwidth's bracket and root and the circle's predictions, and
so the cumulative column ends at the kernel's own time a design. The certified search's
stages are those of ``_design_certified``: the eigenvalues and the grid, the grid's records,
its bounds, the search itself (every interval's verdicts and the bisections), and the whole
pass (the roots, margins, bandwidth and circle).

Run: python benchmarks/profile_kernel.py [--designs N] [--search grid|certified]
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
from bench_evaluate import EXAMPLE, random_variations

import feeddrive as fd
from feeddrive.analysis import _kernel as k
from feeddrive.analysis import certify
from feeddrive.analysis import frequency_grid as grid
from feeddrive.analysis._kernel import (
    _layout,
    certified_search,
    closed_loop,
    eigen,
    grid_search,
    responses,
)
from feeddrive.analysis.metrics import DISTINCT
from feeddrive.design.batch import make_batch
from feeddrive.model.controller import controller_from_values
from feeddrive.model.plant import build_plant

CHUNK, ROUNDS = 1000, 100
STAGES = ("closed-loop matrix and eigenvalues", "G_o matrix and eigenvalues", "the grid",
          "responses and searched functions", "crossing brackets",
          "roots and the responses there", "modulus margin and peak gain",
          "margins, bandwidth, circle (all)")
k._drivers()
_eig, _grid, _responses = eigen.eigvals, grid_search.grid, responses.grid_responses
_params, _matrix, _go_eigvals = closed_loop.params, closed_loop.loop_matrix, closed_loop.go_eigvals
_brackets, _roots = grid_search.crossing_brackets, grid_search.refined_roots
_minimum, _design, _KF = grid_search.minimum, grid_search.design, _layout.P_KF
CERTIFIED_STAGES = ("eigenvalues and the grid", "the grid's records", "the grid's bounds",
                    "verdicts and bisections", "roots, margins, bandwidth, circle (all)")
_cs = certified_search
_stable_grid, _grid_records, _constants = _cs.stable_grid, _cs.grid_records, _cs.constants
_grid_bounds, _search, _design_certified = (_cs.grid_bounds, _cs.certified_search,
                                            _cs.design_certified)
_RTOL, _BUDGET, _DEPTH = certify.RTOL, _layout.BUDGET, _layout.MAX_DEPTH


@numba.njit(error_model="numpy")
def _run(stop, zoh, q, delay, fixed, u):
    acc = 0.0
    out = np.empty(_layout.N_OUT)
    no_go = np.empty(0, np.complex128)
    for i in range(q.shape[0]):
        if stop == 7:  # the kernel's whole pass of a design, as closed_loop_compiled runs it
            _design(zoh[i], q[i], delay, fixed, u, grid._N_CL_CLUSTERS, grid._N_GO_CLUSTERS,
                    grid.THETA_MIN, DISTINCT, no_go, out)
            acc += out[0]
            continue
        p = _params(q[i])
        poles = _eig(_matrix(zoh[i], p, delay, False))
        if stop < 1:
            acc += poles[0].real
            continue
        gop = _go_eigvals(_matrix(zoh[i], p, delay, True), 4 + delay, 1.0 - p[_KF])
        if stop < 2 or not np.abs(poles).max() < 1.0:
            acc += gop[0].real
            continue
        th = _grid(p, poles, gop, fixed, u, grid._N_CL_CLUSTERS, grid._N_GO_CLUSTERS,
                   grid.THETA_MIN)
        f = th.size
        if stop < 3:
            acc += th[4]
            continue
        y = np.empty((_layout.N_Y, f))
        _responses(p, delay, th, y)
        if stop < 4:
            acc += y[0, 3]
            continue
        kinds = np.empty(4 * f + 1, np.int64)
        br = np.empty((4 * f + 1, 4))
        nb = _brackets(y, th, kinds, br)
        if stop < 5:
            acc += nb
            continue
        roots, at_root = np.empty(nb), np.empty(nb, np.complex128)
        _roots(kinds, br, nb, p, delay, roots, at_root)
        if stop < 6:
            acc += (roots[0] + at_root[0].real) if nb else 0.0
            continue
        acc += _minimum(5, y[_layout.Y_MODULUS], th, p, delay, DISTINCT) + _minimum(
            6, y[_layout.Y_PEAK], th, p, delay, DISTINCT)
    return acc


@numba.njit(error_model="numpy")
def _run_certified(stop, zoh, q, delay, fixed, u):
    acc = 0.0
    out = np.empty(_layout.N_OUT)
    no_go = np.empty(0, np.complex128)
    for i in range(q.shape[0]):
        if stop == 4:  # the kernel's whole pass of a design
            _design_certified(zoh[i], q[i], delay, fixed, u, grid._N_CL_CLUSTERS,
                              grid._N_GO_CLUSTERS, grid.THETA_MIN, DISTINCT, no_go, _RTOL,
                              _BUDGET, out)
            acc += out[0]
            continue
        p, th = _stable_grid(zoh[i], q[i], delay, fixed, u, grid._N_CL_CLUSTERS,
                             grid._N_GO_CLUSTERS, grid.THETA_MIN, no_go, out)
        f = th.size
        if stop < 1 or f == 0:
            acc += f
            continue
        rr, mm = np.empty((_layout.N_R, f)), np.empty((_layout.N_M, f))
        _grid_records(p, delay, th, rr, mm)
        if stop < 2:
            acc += rr[0, 1]
            continue
        bnd = np.empty((_layout.N_B, f - 1))
        c = _constants(p)
        _grid_bounds(p, delay, c, th, rr, mm, bnd)
        if stop < 3:
            acc += bnd[0, 0]
            continue
        work = (np.empty((_DEPTH + 4, 7)), np.empty((_layout.N_R, _DEPTH + 4)),
                np.empty((_layout.N_M, _DEPTH + 4)), np.empty((_layout.N_B, 1)), np.zeros(1))
        acc += _search(th, rr, mm, bnd, p, delay, c, work, _RTOL, _BUDGET, DISTINCT)[4]
    return acc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=20_000)
    parser.add_argument("--search", choices=("grid", "certified"), default="certified")
    options = parser.parse_args()
    n = options.designs
    run, stages = ((_run_certified, CERTIFIED_STAGES) if options.search == "certified"
                   else (_run, STAGES))
    batch = make_batch(fd.load_design(EXAMPLE), vary=random_variations(n))
    _, plant = build_plant(batch.values, batch.reference_diameter)
    plant, ctrl = plant.broadcast_to((n,)), controller_from_values(batch.values).broadcast_to((n,))
    values = batch.values
    q = k._table(plant, ctrl, np.broadcast_to(values["operation.circle_radius"], (n,)),
                 np.broadcast_to(values["operation.feed"], (n,)))
    args = (k._zoh_rows(plant, ctrl), q, int(ctrl.delay), k._fixed_grid(), grid._CLUSTER_U)
    warm = (args[0][:10], q[:10], *args[2:])
    for stop in range(len(stages)):
        run(stop, *warm)
    # the stages' runs interleaved on chunks of the designs, round after round, so that the
    # machine's drift (some 30 % over minutes here) falls on every stage alike
    spent = np.zeros(len(stages))
    chunk = min(CHUNK, n)
    for r in range(ROUNDS):
        j = (r * chunk) % (n - chunk + 1)
        part = (args[0][j:j + chunk], args[1][j:j + chunk], *args[2:])
        for stop in range(len(stages)):
            t0 = time.perf_counter()
            run(stop, *part)
            spent[stop] += time.perf_counter() - t0
    cumulative = spent / (ROUNDS * chunk) * 1e6
    before = 0.0
    for name, total in zip(stages, cumulative, strict=True):
        print(f"{name:34s} {total - before:5.1f} us per design (cumulative {total:5.1f})")
        before = total
    print(f"{n} designs, one core, the {options.search} search")


if __name__ == "__main__":
    main()
