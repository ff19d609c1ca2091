"""How fast the explorer answers a slider: one change of K_p, evaluated and redrawn.

Measured in this run on the bundled lower axis, the median of 20 changes (K_p stepped along
its slider), each split into its stages: the evaluation shared by every view (metrics, check
table, responses: ``snapshot``), and the Bode and Nyquist figures and the text panes
(``Explorer.refresh`` less the snapshot), and the PNG encoding of the two figures as the
Matplotlib panes do it. The issue's target is 150 ms for the Bode, margins and check table;
printed as a ratio. The browser's own display of the PNGs is not included.

Run: python benchmarks/bench_explore.py
"""

from __future__ import annotations

import io
import statistics
import time
from pathlib import Path

import feeddrive as fd
from feeddrive.explore.app import Explorer
from feeddrive.explore.state import snapshot

EXAMPLE = Path(__file__).resolve().parents[1] / "src/feeddrive/examples/xy_table_lower_axis.toml"
TARGET_S = 0.150


def main() -> None:
    design = fd.load_design(EXAMPLE)
    page = Explorer(design)
    stops = page.widgets["controller.kp"].values[20:60:2]
    totals, evals, pngs = [], [], []
    for kp in stops:
        start = time.perf_counter()
        page.move("controller.kp", kp)
        moved = time.perf_counter()
        for pane in (page.bode, page.nyquist):  # the PNGs the panes send, as Panel makes them
            pane.object.savefig(io.BytesIO(), format="png", dpi=pane.dpi,
                                bbox_inches="tight" if pane.tight else None)
        pngs.append(time.perf_counter() - moved)
        totals.append(time.perf_counter() - start)
        start = time.perf_counter()
        snapshot(page.session.design())
        evals.append(time.perf_counter() - start)
    total, evaluation = statistics.median(totals), statistics.median(evals)
    png = statistics.median(pngs)
    print(f"one slider change (median of {len(stops)}): {1e3 * total:.0f} ms = evaluation "
          f"{1e3 * evaluation:.0f} ms + figures and panes {1e3 * (total - evaluation - png):.0f}"
          f" ms + PNG encoding {1e3 * png:.0f} ms; target {1e3 * TARGET_S:.0f} ms, ratio "
          f"{total / TARGET_S:.2f}")


if __name__ == "__main__":
    main()
