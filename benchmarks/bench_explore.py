"""How fast the explorer answers a slider: one change of K_p, evaluated and redrawn.

Measured in this run on the bundled lower axis, the median of 20 changes (K_p stepped along
its slider), each split into its stages: the evaluation shared by every view (metrics, check
table, responses: ``snapshot``), and the rest of ``Explorer.refresh`` (the new data of the
Bokeh Bode and Nyquist plots, the text panes, the URL) and the JSON the page sends the browser
for those plots' new data. The issue's target is 150 ms for the Bode, margins and check table;
printed as a ratio. The design map (a 21 x 21 sweep) is computed after the page has sent those
(on the server's next tick); it is timed on its own here. The browser's own drawing is not
included.

Run: python benchmarks/bench_explore.py
"""

from __future__ import annotations

import os

# the kernels timed here are compiled ones: no numpy while a first run's warm-up compiles them
# (feeddrive._compiling); this machine's cache is compiled by the benchmark's own first call
os.environ.setdefault("FEEDDRIVE_COMPILE", "foreground")

import json
import statistics
import time
from pathlib import Path

from bokeh.core.serialization import Serializer

import feeddrive as fd
from feeddrive.explore import app
from feeddrive.explore.app import Explorer
from feeddrive.explore.state import snapshot

EXAMPLE = Path(__file__).resolve().parents[1] / "src/feeddrive/examples/xy_table_lower_axis.toml"
TARGET_S = 0.150


def main() -> None:
    design = fd.load_design(EXAMPLE)
    later = []
    app._after_this_change = later.append  # as served: the map waits for the next tick
    page = Explorer(design)
    stops = page.widgets["controller.kp"].values[20:60:2]
    sources = [*page.bode.curves.values(), page.nyquist.curve, page.nyquist.ring]
    totals, evals, sends, maps, sent = [], [], [], [], 0
    for kp in stops:
        start = time.perf_counter()
        page.move("controller.kp", kp)
        moved = time.perf_counter()
        sent = sum(len(json.dumps(Serializer(deferred=False).serialize(dict(s.data)).content))
                   for s in sources)  # the new data the page sends
        sends.append(time.perf_counter() - moved)
        totals.append(time.perf_counter() - start)
        start = time.perf_counter()
        later.pop()()
        maps.append(time.perf_counter() - start)
        start = time.perf_counter()
        snapshot(page.session.design())
        evals.append(time.perf_counter() - start)
    total, evaluation = statistics.median(totals), statistics.median(evals)
    send = statistics.median(sends)
    print(f"one slider change (median of {len(stops)}): {1e3 * total:.0f} ms = evaluation "
          f"{1e3 * evaluation:.0f} ms + views and panes {1e3 * (total - evaluation - send):.0f}"
          f" ms + plot data to JSON {1e3 * send:.0f} ms ({sent / 1e3:.0f} kB); target "
          f"{1e3 * TARGET_S:.0f} ms, ratio {total / TARGET_S:.2f}")
    print(f"then the design map (21 x 21 designs, next tick): {1e3 * statistics.median(maps):.0f}"
          " ms")


if __name__ == "__main__":
    main()
