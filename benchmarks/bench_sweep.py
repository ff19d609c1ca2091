"""End-to-end sweep throughput: the CLI writing a 10^6-design 4-D grid to zarr.

The sweep runs with the default search (certified) and with ``--search grid``, one after the
other. Prints designs/s of each against the target of 10^6 designs in 12 s, the sweep
process's peak memory (RSS), and the ratio to python-control's per-design rate, measured in
the same run on a sample of the same grid (see bench_evaluate.py).

Run: python benchmarks/bench_sweep.py [--size small|full] [--sample M] [--search certified grid]
"""

from __future__ import annotations

import os

# the kernels timed here are compiled ones: no numpy while a first run's warm-up compiles them
# (feeddrive._compiling); this machine's cache is compiled by the benchmark's own first call
os.environ.setdefault("FEEDDRIVE_COMPILE", "foreground")

import argparse
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_evaluate import EXAMPLE, python_control_design  # noqa: E402

import feeddrive as fd  # noqa: E402
from feeddrive.design import key_info, with_values  # noqa: E402
from feeddrive.design.units import to_si  # noqa: E402

AXES = {  # 25 x 20 x 40 x 50 = 10^6 designs
    "screw.diameter": ("16mm", "40mm", 25),
    "screw.lead": ("5mm", "20mm", 20),
    "controller.kp": (30, 250, 40),
    "controller.kv": (20, 200, 50),
}


def tree_rss(root: int) -> int:
    """Resident bytes of ``root`` and all its descendants, from /proc."""
    parents = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        parents[int(stat.parent.name)] = int(fields[1])
    tree, grew = {root}, True
    while grew:
        new = {pid for pid, ppid in parents.items() if ppid in tree} - tree
        grew = bool(new)
        tree |= new
    total = 0
    for pid in tree:
        try:
            rss_pages = int(Path(f"/proc/{pid}/statm").read_text().split()[1])
        except OSError:
            continue
        total += rss_pages * 4096
    return total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", choices=["small", "full"], default="full")
    parser.add_argument("--sample", type=int, default=60)
    parser.add_argument("--chunk", type=int, default=65536)
    parser.add_argument("--search", nargs="+", default=["certified", "grid"])
    args = parser.parse_args()
    axes = dict(AXES)
    if args.size == "small":  # 10^4 designs, for a quick look
        axes = {k: (a, b, max(2, n // 3)) for k, (a, b, n) in AXES.items()}
    total = int(np.prod([n for _, _, n in axes.values()]))
    vary = [f"--vary={k}={a}:{b}:{n}" for k, (a, b, n) in axes.items()]

    timed = {search: _sweep(vary, args.chunk, search) for search in args.search}

    design = fd.load_design(EXAMPLE)
    rng = np.random.default_rng(0)
    sample = []
    for _ in range(args.sample):
        values = {}
        for k, (a, b, _) in axes.items():
            lo, hi = (float(to_si(x, key_info(k)[0], k)) for x in (a, b))
            values[k] = rng.uniform(lo, hi)
        sample.append(with_values(design, values))
    t0 = time.perf_counter()
    for d in sample:
        python_control_design(d)
    ref_rate = args.sample / (time.perf_counter() - t0)
    print(f"python-control     : {ref_rate:,.1f} designs/s on {args.sample} sampled designs")
    for search, (wall, peak_tree, peak_one) in timed.items():
        rate = total / wall
        print(f"sweep (CLI -> zarr), --search {search}: {total:,} designs in {wall:.1f} s = "
              f"{rate:,.0f} designs/s; target {total:,} in 12 s, ratio {12.0 / wall * total / 1e6:.2f}"
              f"; {rate / ref_rate:,.0f}x python-control")
        print(f"  peak memory (RSS): {peak_tree / 2**20:,.0f} MB for the sweep and its workers "
              f"together (largest single process {peak_one:,.0f} MB)")


def _sweep(vary: list[str], chunk: int, search: str) -> tuple[float, int, float]:
    """One CLI sweep to a fresh zarr store: (wall seconds, peak RSS of the process tree,
    largest single process's peak RSS in MB)."""
    tmp = Path(tempfile.mkdtemp())
    try:
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "feeddrive", "sweep", str(EXAMPLE), *vary,
                                 "--out", str(tmp / "bench.zarr"), "--chunk", str(chunk),
                                 "--search", search], stdout=subprocess.DEVNULL)
        peak_tree = 0
        while proc.poll() is None:  # the sweep and its block workers, summed
            peak_tree = max(peak_tree, tree_rss(proc.pid))
            time.sleep(0.2)
        wall = time.perf_counter() - t0
        if proc.returncode:
            raise SystemExit(f"the sweep failed ({proc.returncode})")
        peak_one = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return wall, peak_tree, peak_one


if __name__ == "__main__":
    main()
