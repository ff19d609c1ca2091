"""What a first run costs in a fresh environment (an empty numba cache), against compiling in
the foreground as feeddrive did before (``FEEDDRIVE_COMPILE=foreground``): the first
``fd.evaluate`` of ``--designs`` random designs of the lower axis, each in a process of its
own with a new ``NUMBA_CACHE_DIR``. With the default (background), the time until the warm-up's
markers appear and a third run, once they have (the kernels loaded from the cache), are
printed too. The foreground run starts after the warm-up has finished, so that the two do
not share the cores.

Run: python benchmarks/bench_first_run.py [--designs N]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SNIPPET = """
import sys, time
sys.path.insert(0, {here!r})
from bench_evaluate import EXAMPLE, random_variations
import feeddrive as fd
d = fd.load_design(EXAMPLE)
t = time.perf_counter()
ds = fd.evaluate(d, vary=random_variations({n}))
print(time.perf_counter() - t, int(ds.certified.sum()))
"""


def first_evaluation(cache: Path, mode: str, n: int) -> tuple[float, float, int]:
    """(wall time of the process, of the evaluation, certified designs)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "FEEDDRIVE_COMPILE": mode}
    code = SNIPPET.format(here=str(Path(__file__).resolve().parent), n=n)
    t = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       check=True)
    wall = time.perf_counter() - t
    seconds, certified = r.stdout.split()
    return wall, float(seconds), int(certified)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--designs", type=int, default=3000)
    n = parser.parse_args().designs
    with tempfile.TemporaryDirectory() as root:
        cache = Path(root) / "background"
        start = time.perf_counter()
        wall, seconds, certified = first_evaluation(cache, "background", n)
        print(f"first evaluation, default (numpy while compiling in the background): {seconds:.1f} s "
              f"({wall:.1f} s with the process; {certified}/{n} certified)")
        while not list(cache.glob("feeddrive-ready-timedomain-*")):
            time.sleep(1.0)
        warm = time.perf_counter() - start
        print(f"  the background warm-up left its markers after {warm:.0f} s")
        wall2, seconds2, _ = first_evaluation(cache, "background", n)
        print(f"  the next evaluation, the kernels loaded from the cache: {seconds2:.1f} s")
        wall3, seconds3, certified3 = first_evaluation(Path(root) / "foreground", "foreground", n)
        print(f"first evaluation, compiling in the foreground (before): {seconds3:.1f} s "
              f"({wall3:.1f} s with the process; {certified3}/{n} certified)")
        print(f"foreground / default time of the first evaluation: {seconds3 / seconds:.1f}x; "
              f"target: the first evaluation of a few thousand designs in <= 30 s, "
              f"{'met' if seconds <= 30 else 'not met'}")


if __name__ == "__main__":
    main()
