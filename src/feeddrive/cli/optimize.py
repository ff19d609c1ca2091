"""``feeddrive optimize``: the integrated design (and, with --sequential, the baseline)."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from ..errors import DesignError
from ._common import bad_input, flag, load, out_folder, warnings_to_stderr
from .evaluate import CatalogOption, Search, SearchOption, SetOption

__all__ = ["optimize"]


def _progress(label: str):
    """One line on stderr per generation, at most one a second (and the last)."""
    last = [0.0]

    def show(row: dict) -> None:
        now = time.monotonic()
        done = row["evaluations"] >= row["total"]
        if now - last[0] < 1.0 and not done:
            return
        last[0] = now
        rate = row["evaluations"] / max(row["elapsed_s"], 1e-9)
        left = max(row["total"] - row["evaluations"], 0) / rate
        typer.echo(f"{label}generation {row['generation']}: {row['evaluations']}/{row['total']} "
                   f"evaluations, {row['feasible_share']:.0%} feasible, front "
                   f"{row['front_size']}, hypervolume {row['hypervolume']:.4f}, "
                   f"{left:.0f} s left", err=True)

    return show


def _vary(items: list[str]) -> dict:
    from ..optimization.space import parse_vary

    out: dict = {}
    for item in items:
        key, spec = parse_vary(item)
        if key in out:
            raise DesignError(key, "varied twice")
        out[key] = spec
    return out


def _checkpoint_free(out: Path, resume: bool, overwrite: bool) -> None:
    from ..optimization.run import CHECKPOINT

    if (out / CHECKPOINT).exists() and not (resume or overwrite):
        raise DesignError(str(out), "holds a run already: --resume continues it, --overwrite "
                          "starts again")
    if overwrite and (out / CHECKPOINT).exists():
        (out / CHECKPOINT).unlink()


def _run(design, file: Path, vary: list[str], objective: list[str], out: Path, quiet: bool,
         sequential: bool, kwargs: dict, overwrite: bool):
    """The integrated run (and the sequential one) with their files written; bad input ends
    the command (exit 2)."""
    from ..io.optimization import write_optimization
    from ..optimization.run import run_optimization
    from ..optimization.sequential import run_sequential

    out_folder(out)  # a file there, or a folder that cannot be written, is said now
    with bad_input(), warnings_to_stderr():
        spec = _vary(vary)
        _checkpoint_free(out, kwargs["resume"], overwrite)
        result = run_optimization(design, spec, objective, checkpoint=out,
                                  progress=None if quiet else _progress(""), **kwargs)
        seq = None
        if sequential:
            (out / "sequential").mkdir(exist_ok=True)
            _checkpoint_free(out / "sequential", kwargs["resume"], overwrite)
            seq = run_sequential(design, spec, objective, checkpoint=out / "sequential",
                                 progress=None if quiet else _progress("sequential: "), **kwargs)
            if seq.optimization is not None:
                write_optimization(seq.optimization, out / "sequential", source=str(file))
        paths = write_optimization(result, out, source=str(file),
                                   sequential=seq.optimization if seq else None)
    return result, seq, paths


def _count(n: int, word: str) -> str:
    """``1 design``, ``3 designs``."""
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def optimize(
    file: Annotated[Path, typer.Argument(help="design file (TOML); its [requirements] are the "
                                         "constraints")],
    vary: Annotated[list[str], typer.Option("--vary", help="KEY=LO:HI[:log] (continuous) or "
                                            "KEY=A,B,C (a choice, e.g. motor.model)")],
    objective: Annotated[list[str], typer.Option("--objective", help="METRIC, abs(METRIC), "
                                                 "either with :max (default: minimise)")],
    out: Annotated[Path, typer.Option("--out", help="output folder")],
    set_: SetOption = None,
    catalog: CatalogOption = None,
    pop: Annotated[int, typer.Option(help="designs per generation (one batch)")] = 100,
    evaluations: Annotated[int, typer.Option(help="designs to evaluate in all")] = 5000,
    seed: Annotated[int, typer.Option(help="random seed: the same seed, the same front")] = 1,
    resume: Annotated[bool, flag(help="continue the killed run in --out")] = False,
    overwrite: Annotated[bool, flag(help="start again over a run in --out")] = False,
    sequential: Annotated[bool, flag(
        "--sequential", help="also run the sequential design (mechanics first, then the "
        "gains) into OUT/sequential and compare")] = False,
    as_json: Annotated[bool, flag("--json", help="print one JSON object (SI units)")] = False,
    search: SearchOption = Search.certified,
) -> None:
    """Search the varied keys together for the Pareto front of the objectives under the
    requirements; write front.nc, history.nc, best.toml and front.png into OUT."""
    from ..io.optimization import optimization_json, sequential_json

    design = load(file, set_, catalog)
    quiet = as_json and not sys.stderr.isatty()
    try:
        result, seq, paths = _run(design, file, vary, objective, out, quiet, sequential,
                                  dict(pop=pop, evaluations=evaluations, seed=seed,
                                       resume=resume, search=search.value), overwrite)
    except KeyboardInterrupt:
        typer.echo(f"feeddrive: interrupted; every finished generation is in {out}: run again "
                   "with --resume to continue", err=True)
        raise typer.Exit(code=130) from None
    summary = optimization_json(result)
    if seq is not None:
        summary["sequential"] = sequential_json(result, seq.optimization, seq.mechanism)
        if seq.hardest is not None:
            summary["sequential"]["hardest_requirement"] = seq.hardest
    if as_json:
        typer.echo(json.dumps(summary))
    else:
        _print(result, summary, paths)
    raise typer.Exit(code=0 if result.best is not None else 1)


def _print(result, summary: dict, paths: dict) -> None:
    from rich.table import Table

    from ..io.jsonout import format_value
    from ..io.optimization import comparison_rows
    from ..optimization.goals import parse_objective
    from ._common import console as make_console
    from ._common import literal, number_column, print_table

    console = make_console()
    if summary.get("uncertified_evaluations"):
        console.print(f"{summary['uncertified_evaluations']} of {summary['evaluations']} "
                      "evaluated designs could not be certified: their requirements on margins, "
                      "crossovers, bandwidth and peak gain counted as failed")
    if result.best is None:
        console.print(f"[red]no feasible design[/red] in {summary['evaluations']} evaluations; "
                      f"the hardest requirement: {summary['hardest_requirement']}")
    else:
        console.print(f"{_count(summary['front_size'], 'design')} on the front after "
                      f"{summary['evaluations']} evaluations (hypervolume "
                      f"{summary['hypervolume']:.4f}). The compromise in best.toml is "
                      f"chosen by {summary['compromise_rule']}.")
        console.print("compromise: " + ", ".join(f"{k} = {format_value(v)}"
                                                 for k, v in summary["best"].items()))
    table = Table(title="the compromise against the starting design")
    for name, justify in (("requirement", "left"), ("bound", "left"), ("start", "right"),
                          ("", "left"), ("compromise", "right"), (" ", "left"), ("unit", "left")):
        number_column(table, name, justify=justify)

    def verdict(ok):
        return "" if ok is None else ("[green]pass[/green]" if ok else "[red]fail[/red]")

    for row in comparison_rows(result):
        table.add_row(row["metric"], literal(row["bound"]), format_value(row["start_value"]),
                      verdict(row["start_pass"]), format_value(row["best_value"]),
                      verdict(row["best_pass"]), literal(row["units"]))
    print_table(table)
    seq = summary.get("sequential")
    if seq is not None:
        console.print(f"sequential design: mechanism {seq['mechanism'] or 'none qualified'}, "
                      f"{_count(seq['front_size'], 'design')} on its front")
        cmp = seq.get("comparison")
        if cmp:
            names = json.loads(result.front.attrs["objectives"])
            units = [result.front[parse_objective(n).metric].attrs.get("units", "")
                     for n in names]
            gains = ", ".join(f"{n} by up to {format_value(g)} {u}".rstrip() for n, g, u in
                              zip(names, cmp["improvement"], units, strict=True) if g > 0)
            console.print(f"the integrated front dominates {cmp['dominated_share']:.0%} of it; "
                          f"hypervolume {cmp['hypervolume_integrated']:.4f} against "
                          f"{cmp['hypervolume_sequential']:.4f} (normalised together); "
                          + (f"at no loss elsewhere it improves {gains}" if gains else
                             "it improves no objective at no loss elsewhere"))
    for p in paths.values():
        console.print(f"wrote {p}")
