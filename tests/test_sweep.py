"""Sweeps: grid specs, block streaming, kill and resume, a dask.distributed cluster, and errors."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr
from _cli import run_cli

import feeddrive as fd
from feeddrive.design import with_values
from feeddrive.sweeps import block_shape, parse_spec, run_sweep

from conftest import EXAMPLES

LOWER = EXAMPLES / "xy_table_lower_axis.toml"


def cli(*args, **kw):
    """A sweep in a process of its own (it forks its workers, and a test kills it)."""
    return subprocess.run([sys.executable, "-m", "feeddrive", *map(str, args)],
                          capture_output=True, text=True, timeout=300, **kw)


def same(a: xr.Dataset, b: xr.Dataset) -> None:
    """Every metric of two stores alike: floats within 1e-9 (blocks of one sweep may run by
    two code paths, a worker's kernel or numpy while it compiles), the rest equal."""
    for k in fd.METRICS:
        x, y = a[k].values, b[k].values
        assert x.shape == y.shape and x.dtype == y.dtype, k
        if x.dtype.kind == "f":
            np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-300, equal_nan=True, err_msg=k)
        else:
            assert np.array_equal(x, y), k


def test_specs():
    assert parse_spec("screw.diameter", "16mm:40mm:25") == pytest.approx(np.linspace(.016, .04, 25))
    assert parse_spec("controller.kp", "10:1000:3:log") == pytest.approx([10, 100, 1000])
    assert parse_spec("screw.lead", "5 mm, 10mm,0.016").tolist() == pytest.approx([.005, .01, .016])
    assert parse_spec("controller.integrator", "lag,pi").tolist() == ["lag", "pi"]
    assert block_shape((25, 30, 3), 1000) == (11, 30, 3)
    assert block_shape((4, 5), 100) == (4, 5)
    assert block_shape((7, 9), 1) == (1, 1)


def test_random_grid_points_equal_single_designs(tmp_path, lower_axis):
    grid = {"screw.diameter": np.linspace(0.016, 0.04, 6), "screw.lead": [0.005, 0.01, 0.02],
            "controller.kp": np.linspace(20, 300, 5), "controller.kv": [40.0, 150.0]}
    out = tmp_path / "g.zarr"
    run_sweep(lower_axis, grid, out, chunk=17)
    ds = xr.open_zarr(out)
    assert list(ds.sizes) == list(grid)
    rng = np.random.default_rng(3)
    for _ in range(5):
        idx = {k: int(rng.integers(0, len(v))) for k, v in grid.items()}
        one = fd.evaluate(with_values(lower_axis, {k: grid[k][i] for k, i in idx.items()}))
        point = ds.isel(idx)
        for k in fd.METRICS:
            a, b = point[k].values.item(), one[k].item()
            assert a == b or (np.isnan(a) and np.isnan(b)) or a == pytest.approx(b, rel=1e-12), k
    # the netCDF store holds the same numbers
    run_sweep(lower_axis, grid, tmp_path / "g.nc", chunk=17)
    same(xr.open_dataset(tmp_path / "g.nc"), ds.load())


SPEC = ["--vary", "screw.diameter=16mm:40mm:40", "--vary", "controller.kp=20:300:50",
        "--vary", "controller.kv=30,60,90,120,150,180,210,240,270,300"]


def test_killed_sweep_resumes_to_the_same_store(tmp_path):
    full, killed = tmp_path / "full.zarr", tmp_path / "killed.zarr"
    r = cli("sweep", LOWER, *SPEC, "--out", full, "--chunk", "500")
    assert r.returncode == 0, r.stderr
    proc = subprocess.Popen([sys.executable, "-m", "feeddrive", "sweep", str(LOWER), *SPEC,
                             "--out", str(killed), "--chunk", "500"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    marks = killed / ".feeddrive-done"
    n_blocks = 40  # blocks of (1, 50, 10) designs
    deadline = time.time() + 120
    while time.time() < deadline and not (marks.exists() and len(list(marks.iterdir())) >= 3):
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    time.sleep(1.5)  # its block workers notice and leave
    from pathlib import Path

    left = [p for p in Path("/proc").glob("[0-9]*/cmdline")
            if _reads(p) and str(killed) in _reads(p)]
    assert not left, "worker processes outlived the killed sweep"
    finished = len(list(marks.iterdir()))
    assert 0 < finished < n_blocks  # it really was interrupted
    r = cli("sweep", LOWER, *SPEC, "--out", killed, "--chunk", "500", "--resume")
    assert r.returncode == 0, r.stderr
    same(xr.open_zarr(killed).load(), xr.open_zarr(full).load())
    # a resume with another grid is refused
    r = cli("sweep", LOWER, *SPEC[:-1], "controller.kv=30,60", "--out", killed, "--resume")
    assert r.returncode == 2 and "refused" in r.stderr


def _reads(path) -> str:
    try:
        return path.read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def test_distributed_cluster_equals_local(tmp_path, lower_axis):
    distributed = pytest.importorskip("distributed")
    grid = {"screw.lead": np.linspace(0.005, 0.02, 7), "controller.kp": np.linspace(30, 250, 9)}
    run_sweep(lower_axis, grid, tmp_path / "local.zarr", chunk=10)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                                  dashboard_address=None, processes=True) as cluster:
        run_sweep(lower_axis, grid, tmp_path / "dask.zarr", chunk=10,
                  scheduler=cluster.scheduler_address)
    same(xr.open_zarr(tmp_path / "dask.zarr").load(), xr.open_zarr(tmp_path / "local.zarr").load())


@pytest.mark.parametrize(
    ("vary", "words"),
    [
        ("screw.diameter=40mm:16mm:0", "screw.diameter"),
        ("screw.diamter=1,2", "did you mean 'screw.diameter'"),
        ("screw.lead=10kg:20kg:3", "screw.lead"),
        ("screw.lead=", "screw.lead"),
        ("screw.lead=1mm,,2mm", "screw.lead"),
        ("controller.kp=-1:10:3", "controller.kp"),
    ],
)
def test_bad_specs_exit_2(tmp_path, vary, words):
    r = run_cli("sweep", LOWER, "--vary", vary, "--out", tmp_path / "x.zarr")
    assert r.returncode == 2 and words in r.stderr and "Traceback" not in r.stderr


def test_bad_output_path(tmp_path):
    r = run_cli("sweep", LOWER, "--vary", "controller.kp=1,2", "--out", tmp_path / "x.csv")
    assert r.returncode == 2 and ".zarr or .nc" in r.stderr


def test_plot_surface_and_heatmap(tmp_path, lower_axis):
    grid = {"screw.diameter": np.linspace(0.016, 0.04, 5), "controller.kp": [50.0, 150.0, 300.0],
            "screw.lead": [0.005, 0.01]}
    store = tmp_path / "p.zarr"
    run_sweep(lower_axis, grid, store, chunk=100)
    for kind, z, extra in (("surface", "gain_margin_db", []),
                           ("heatmap", "gain_margin_db", ["--bound", "20 dB", "--linear"]),
                           ("surface", "stable", [])):  # the stability map, drawn in 2-D
        out = tmp_path / f"{kind}_{z}.png"
        r = run_cli("plot", "surface", store, "--x", "screw.diameter", "--y", "controller.kp",
                "--z", z, "--at", "screw.lead=9mm", "--kind", kind, "--out", out, *extra)
        assert r.returncode == 0, r.stderr
        assert out.stat().st_size > 5000
    r = run_cli("plot", "surface", store, "--x", "screw.diameter", "--y", "controller.kp",
            "--z", "gain_margin_db")
    assert r.returncode == 2 and "screw.lead" in r.stderr and "--at" in r.stderr
    r = run_cli("plot", "surface", store, "--x", "screw.diameter", "--y", "controller.kp",
            "--z", "nonsense", "--at", "screw.lead=5mm")
    assert r.returncode == 2 and "nonsense" in r.stderr


def test_unstable_designs_are_masked(lower_axis):
    from feeddrive.plot import select

    ds = fd.sweep(with_values(lower_axis, {"controller.position_feedback": "table",
                                           "controller.velocity_feedback": "table"}),
                  {"controller.kv": [0.1, 0.5, 50.0, 100.0], "controller.kp": [50.0, 100.0]})
    data, _ = select(ds, "controller.kp", "controller.kv", "pole_radius", {})
    stable = ds.stable.transpose("controller.kv", "controller.kp").values
    assert stable.any() and not stable.all()
    assert np.isnan(data.values[~stable]).all() and np.isfinite(data.values[stable]).all()


def test_paper_figures(tmp_path, lower_axis):
    r = run_cli("figures", "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    names = sorted(p.stem for p in tmp_path.glob("*.png"))
    assert names == ["fig07", "fig08", "fig09", "fig10", "fig11a", "fig11b", "fig12", "fig13a",
                     "fig13b", "fig17", "fig18"]
    circles = json.loads((tmp_path / "circular_tests.json").read_text())
    for runs in circles.values():  # the radius error falls as K_p rises (Figs. 17-18)
        errors = [abs(runs[k]["mean_radius_error_m"]) for k in ("100.0", "170.0", "250.0")]
        assert errors[0] > errors[1] > errors[2]
    fig8 = xr.open_dataset(tmp_path / "fig08.nc")
    e_r = fig8.contour_error_ratio.sel({"controller.kv": 120}, method="nearest")
    assert e_r.isel({"controller.kp": 0}) > e_r.isel({"controller.kp": -1})  # falls with K_p


def test_plot_a_choice_axis(tmp_path, lower_axis):
    store = tmp_path / "c.zarr"
    run_sweep(lower_axis, {"controller.integrator": ["lag", "pi"], "controller.kp": [50.0, 100.0]},
              store)
    for kind in ("heatmap", "surface"):
        r = run_cli("plot", "surface", store, "--x", "controller.kp", "--y", "controller.integrator",
                "--z", "pole_radius", "--kind", kind, "--out", tmp_path / f"{kind}.png")
        assert r.returncode == 0, r.stderr


def test_flag_axis(lower_axis):
    values = parse_spec("screw.scale_stiffness_with_diameter", "true, false")
    assert values.tolist() == [True, False]
    ds = fd.sweep(lower_axis, {"screw.scale_stiffness_with_diameter": values,
                               "screw.diameter": [0.02, 0.03]})
    k = ds.axial_stiffness_n_per_m
    scaled, fixed = k.sel({"screw.scale_stiffness_with_diameter": True}), k.sel(
        {"screw.scale_stiffness_with_diameter": False})
    assert float(scaled[1]) > float(fixed[1])  # at 30 mm the scaled nut and bearings are stiffer


class _Stop(Exception):
    """Stands for a kill: raised from the progress callback after two blocks."""


def _interrupted(lower_axis, path, grid):
    calls = []

    def progress(n):
        calls.append(n)
        if len(calls) == 2:
            raise _Stop

    with pytest.raises(_Stop):  # 12 blocks: the at most 4 in flight do not finish it
        run_sweep(lower_axis, grid, path, chunk=3, progress=progress)


@pytest.mark.parametrize("suffix", [".zarr", ".nc"])
def test_an_unfinished_store_reads_as_missing(tmp_path, lower_axis, suffix):
    grid = {"controller.kp": np.linspace(20, 300, 12), "controller.kv": [40.0, 80.0, 120.0]}
    path = tmp_path / f"u{suffix}"
    _interrupted(lower_axis, path, grid)
    with pytest.warns(UserWarning, match="not finished"):
        ds = fd.open_sweep(path)
    n = ds.attrs["designs_computed"]
    assert ds.attrs["complete"] == 0 and 0 < n < 36 and ds.attrs["designs_total"] == 36
    stable = ds.stable.values
    computed = ~np.isnan(stable)
    assert computed.sum() == n  # never computed reads as missing, not as unstable
    for key in ("gain_margin_db", "contour_error_ratio", "critical_speed_m_s"):
        assert np.isnan(ds[key].values[~computed]).all(), key
    full = fd.sweep(lower_axis, grid)
    assert np.array_equal(stable[computed].astype(bool), full.stable.values[computed])
    assert np.allclose(ds.pole_radius.values[computed], full.pole_radius.values[computed],
                       rtol=1e-12)
    raw = xr.open_zarr(path) if suffix == ".zarr" else xr.open_dataset(path)
    assert raw.attrs["complete"] == 0  # the store's own attribute
    r = run_cli("plot", "surface", path, "--x", "controller.kp", "--y", "controller.kv",
            "--z", "pole_radius", "--kind", "heatmap", "--out", tmp_path / "u.png")
    assert r.returncode == 0 and "not finished" in r.stderr, r.stderr


def test_a_resumed_store_is_complete(tmp_path, lower_axis):
    grid = {"controller.kp": np.linspace(20, 300, 12), "controller.kv": [40.0, 80.0, 120.0]}
    path = tmp_path / "r.zarr"
    _interrupted(lower_axis, path, grid)
    run_sweep(lower_axis, grid, path, chunk=3, resume=True)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning for a finished store
        ds = fd.open_sweep(path)
    assert ds.attrs["complete"] == 1 and ds.stable.dtype == bool
    assert xr.open_zarr(path).attrs["complete"] == 1
    full = fd.sweep(lower_axis, grid)
    assert np.array_equal(ds.stable.values, full.stable.values)


@pytest.mark.parametrize("presses", [1, 2])
def test_ctrl_c_ends_a_sweep_cleanly_and_it_resumes(tmp_path, presses):
    """One Ctrl-C lets the blocks in flight finish (a grace of seconds), a second ends the
    workers mid-block; either way no worker outlives the sweep and --resume completes it
    (benchmarks/bench_interrupt.py times both)."""
    cut = tmp_path / "cut.zarr"
    proc = subprocess.Popen([sys.executable, "-m", "feeddrive", "sweep", str(LOWER), *SPEC,
                             "--out", str(cut), "--chunk", "500"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    marks = cut / ".feeddrive-done"
    deadline = time.time() + 120
    while time.time() < deadline and not (marks.exists() and len(list(marks.iterdir())) >= 3):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    if presses == 2:
        time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the sweep finished before the interrupt arrived")
    assert proc.returncode == 130, err
    assert "--resume" in err and "Traceback" not in err and "KeyboardInterrupt" not in err
    time.sleep(1.0)  # a worker left behind would notice its parent gone only after 0.5 s
    from pathlib import Path

    left = [p for p in Path("/proc").glob("[0-9]*/cmdline")
            if _reads(p) and str(cut) in _reads(p)]
    assert not left, "worker processes outlived the interrupted sweep"
    r = cli("sweep", LOWER, *SPEC, "--out", cut, "--chunk", "500", "--resume")
    assert r.returncode == 0, r.stderr
    ds = xr.open_zarr(cut).load()
    assert ds.attrs["complete"] and bool((ds.stable >= 0).all())


def test_a_certified_sweep_streams_the_certified_search_s_values(tmp_path, lower_axis):
    """--search certified through the CLI's blocks and worker processes gives what the
    certified search gives in memory, its flags too; a store is resumed only with its own
    search."""
    grid = {"controller.kp": np.linspace(20, 400, 6), "controller.kv": np.geomspace(5, 500, 5),
            "controller.kf": [0.0, 1.0]}
    store = tmp_path / "c.zarr"
    r = cli("sweep", LOWER, "--vary", "controller.kp=20:400:6", "--vary",
            "controller.kv=5:500:5:log", "--vary", "controller.kf=0,1", "--out", store,
            "--chunk", "16", "--search", "certified")
    assert r.returncode == 0, r.stderr
    got = fd.open_sweep(store)
    assert got.attrs["search"] == "certified"
    expected = fd.sweep(lower_axis, grid, search="certified", engine="numpy")
    for name in ("gain_margin_db", "phase_margin_deg", "modulus_margin", "bandwidth_rad_s"):
        # the workers' kernel and the in-memory engine: two code paths, within 1e-9
        np.testing.assert_allclose(got[name].values, expected[name].values, rtol=1e-9,
                                   err_msg=name)
    assert got.certified.dtype == bool
    np.testing.assert_array_equal(got.certified.values, expected.certified.values)
    with pytest.raises(fd.StoreError, match="search"):
        run_sweep(lower_axis, grid, store, chunk=16, resume=True, search="grid")


class _Stopped(dict):
    """A block's metrics that stop the write at one of them, as a kill would."""

    def __getitem__(self, key):
        if key == "resonance_ratio":
            raise _Stop
        return super().__getitem__(key)


@pytest.mark.parametrize("suffix", [".zarr", ".nc"])
def test_a_block_stopped_while_written_reads_as_not_computed(tmp_path, lower_axis, suffix):
    """A block's ``stable`` is written last: one whose write stops part way reads as not
    computed (NaN), not as a computed design with some metrics missing."""
    from feeddrive.sweeps.axes import block_shape, blocks
    from feeddrive.sweeps.run import _attrs
    from feeddrive.sweeps.stores import open_store

    grid = {"controller.kp": np.linspace(20, 300, 4), "controller.kv": [40.0, 80.0]}
    bshape = block_shape((4, 2), 4)
    regions = blocks((4, 2), bshape)
    store = open_store(tmp_path / f"s{suffix}", grid, bshape, _attrs(lower_axis, grid, bshape, {}),
                       resume=False, overwrite=False)
    full = fd.sweep(lower_axis, grid)
    values = [{k: full[k].values[r] for k in fd.METRICS} for r in regions]
    store.write(0, regions[0], values[0])
    with pytest.raises(_Stop):
        store.write(1, regions[1], _Stopped(values[1]))
    store.close(False)
    with pytest.warns(UserWarning, match="not finished"):
        ds = fd.open_sweep(tmp_path / f"s{suffix}")
    assert ds.attrs["designs_computed"] == 4
    assert np.array_equal(ds.stable.values[regions[0]], full.stable.values[regions[0]])
    assert np.isnan(ds.stable.values[regions[1]]).all()
    assert np.isfinite(ds.natural_frequency_rad_s.values[regions[0]]).all()


def test_a_corrupted_chunk_is_one_line(tmp_path):
    """plot surface on a store with a chunk that is not its data: one line naming the
    store, exit 2 (not the codec's traceback)."""
    from _cli import run_cli

    store = tmp_path / "s.zarr"
    done = run_cli("sweep", EXAMPLES / "xy_table_lower_axis.toml", "--vary",
                   "controller.kp=50:200:8", "--vary", "controller.kv=50:300:8", "--chunk",
                   "16", "--out", store)
    assert done.returncode == 0, done.stderr
    chunk = next(p for p in (store / "loop_phase_margin_deg" / "c").rglob("*") if p.is_file())
    chunk.write_bytes(b"garbage")
    done = run_cli("plot", "surface", store, "--x", "controller.kp", "--y", "controller.kv",
                   "--z", "loop_phase_margin_deg", "--out", tmp_path / "p.png")
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and str(store) in lines[0], done.stderr


def test_an_unreachable_scheduler_leaves_no_store(tmp_path, lower_axis):
    """--scheduler at an address no scheduler listens on: one error naming it, before any
    store is written, so the retry needs no --overwrite."""
    pytest.importorskip("distributed")
    out = tmp_path / "s.zarr"
    with pytest.raises(fd.DesignError, match="--scheduler"):
        run_sweep(lower_axis, {"controller.kp": [100.0, 150.0]}, out,
                  scheduler="tcp://127.0.0.1:1")
    assert not out.exists()


def test_a_metric_with_no_value_on_the_slice_is_said_not_drawn_empty(tmp_path, lower_axis):
    """plot surface of a metric whose chunks are gone from the store (or that has no value
    on the slice): one line naming the metric, exit 2, not an empty figure and exit 0."""
    import shutil

    from _cli import run_cli

    store = tmp_path / "s.zarr"
    run_sweep(lower_axis, {"controller.kp": np.linspace(50, 200, 6),
                           "controller.kv": np.linspace(50, 300, 6)}, store, chunk=9)
    shutil.rmtree(store / "loop_phase_margin_deg" / "c")
    done = run_cli("plot", "surface", store, "--x", "controller.kp", "--y", "controller.kv",
                   "--z", "loop_phase_margin_deg", "--out", tmp_path / "p.png")
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert "loop_phase_margin_deg" in lines[0] and not (tmp_path / "p.png").exists()


def test_a_slice_with_some_chunks_gone_is_a_stated_partial_figure(tmp_path, lower_axis):
    """plot surface of a metric with its first chunk deleted: the figure is drawn, and one
    warning counts the stable designs drawn blank (that chunk's), exit 0; a complete slice
    draws with no warning."""
    from _cli import run_cli

    store = tmp_path / "s.zarr"
    run_sweep(lower_axis, {"controller.kp": np.linspace(50, 200, 6),
                           "controller.kv": np.linspace(50, 300, 6)}, store, chunk=9)
    ds = fd.open_sweep(store)
    args = ("plot", "surface", store, "--x", "controller.kp", "--y", "controller.kv", "--z",
            "loop_phase_margin_deg")
    whole = run_cli(*args, "--out", tmp_path / "whole.png")
    assert whole.returncode == 0 and "warning" not in whole.stderr, whole.stderr
    first = store / "loop_phase_margin_deg" / "c" / "0" / "0"
    rows, cols = xr.open_zarr(store)["loop_phase_margin_deg"].encoding["chunks"]
    held = int(ds.stable.values.sum())
    first.unlink()
    done = run_cli(*args, "--out", tmp_path / "p.png")
    assert done.returncode == 0 and (tmp_path / "p.png").exists(), done.stderr
    lost = int(ds.stable.values[:rows, :cols].sum())  # the first block's
    assert lost > 0
    assert f"no value at {lost} of the slice's {held} stable designs" in done.stderr
