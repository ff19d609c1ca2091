"""How fast a sweep stops at Ctrl-C: seconds from the first Ctrl-C to the process's exit, with
one Ctrl-C (the blocks in flight get their grace, ``feeddrive.sweeps.executors.GRACE_S``) and
with a second Ctrl-C 0.3 s after the first (the workers are ended mid-block), against the
targets of 5 s and 2 s.

Each run is ``feeddrive sweep`` on the lower-axis example over 200 000 designs in blocks of
``--chunk`` designs (large blocks: one takes seconds on a worker, so a stop cannot wait for
them); the interrupt is sent once two blocks are marked done. Afterwards no worker may be
left, and ``--resume`` must finish the store. The anchor, measured in the same run, is the
time from the sweep's start to its first block marked done (start-up and one block on a
worker: about what a stop that waited for the blocks in flight would take).

Run: python benchmarks/bench_interrupt.py [--chunk 20000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "src/feeddrive/examples/xy_table_lower_axis.toml"
SPEC = ["--vary", "screw.diameter=16mm:40mm:40", "--vary", "controller.kp=20:300:50",
        "--vary", "controller.kv=30:300:100"]


def stop(out: Path, chunk: int, presses: int) -> tuple[float, float, int]:
    """(seconds from the first Ctrl-C to exit, seconds to the first block, workers left)."""
    shutil.rmtree(out, ignore_errors=True)
    command = [sys.executable, "-m", "feeddrive", "sweep", str(EXAMPLE), *SPEC, "--out",
               str(out), "--chunk", str(chunk)]
    began = time.monotonic()
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    marks = out / ".feeddrive-done"
    stamps: list[float] = []
    while len(stamps) < 2:
        count = len(list(marks.iterdir())) if marks.exists() else 0
        if count > len(stamps):
            stamps += [time.monotonic()] * (count - len(stamps))
        time.sleep(0.02)
    start = time.monotonic()
    proc.send_signal(signal.SIGINT)
    if presses == 2:
        time.sleep(0.3)
        proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=300)
    took = time.monotonic() - start
    time.sleep(1.0)
    left = sum(1 for p in Path("/proc").glob("[0-9]*/cmdline")
               if str(out) in p.read_bytes().replace(b"\0", b" ").decode(errors="replace"))
    if proc.returncode != 130:
        raise SystemExit(f"the sweep exited {proc.returncode}, not 130")
    r = subprocess.run([*command, "--resume"], capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"--resume failed: {r.stderr}")
    return took, stamps[0] - began, left


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--chunk", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "cut.zarr"
        for presses, target in ((1, 5.0), (2, 2.0)):
            runs = [stop(out, args.chunk, presses) for _ in range(args.repeat)]
            took = [r[0] for r in runs]
            block = statistics.median(r[1] for r in runs)
            print(f"{presses} Ctrl-C: exit after {statistics.median(took):.2f} s median, "
                  f"{max(took):.2f} s worst (target {target:g} s); first block of "
                  f"{args.chunk} designs marked after {block:.2f} s (stop / first block "
                  f"{statistics.median(took) / block:.2f}x); workers left: "
                  f"{sum(r[2] for r in runs)}; --resume finished every store")


if __name__ == "__main__":
    main()
