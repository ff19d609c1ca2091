"""What ``feeddrive optimize`` writes: ``front.nc``, ``history.nc``, ``best.toml``, ``front.png``,
and the table of the compromise against the starting design, requirement by requirement."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import xarray as xr

from ..analysis.evaluation import evaluate
from ..analysis.requirements import hold
from ..optimization.front import compare_fronts
from ..optimization.goals import objective_matrix, parse_objective
from ..optimization.run import Optimization
from ..plot.front import front as draw_front
from .designfile import design_toml
from .jsonout import check_json, json_clean, json_value

__all__ = ["comparison_rows", "objective_label", "optimization_json", "sequential_json",
           "write_optimization"]


def _objectives(front: xr.Dataset) -> list:
    """The run's objectives, from the front's ``objectives`` attribute."""
    return [parse_objective(t) for t in json.loads(front.attrs["objectives"])]


def _own_sense(front: xr.Dataset, f: np.ndarray) -> np.ndarray:
    """Minimisation-form objectives back in their own sense (a maximised one positive)."""
    return f * np.array([-1.0 if o.maximize else 1.0 for o in _objectives(front)])


def write_optimization(result: Optimization, out: Path, *, source: str = "",
                       sequential: Optimization | None = None) -> dict[str, Path]:
    """Write the run's files into ``out`` (created); returns them by name."""
    out.mkdir(parents=True, exist_ok=True)
    paths = {"front": out / "front.nc", "history": out / "history.nc"}
    result.front.to_netcdf(paths["front"])
    result.history.to_netcdf(paths["history"])
    if result.best is not None:
        paths["best"] = out / "best.toml"
        header = (f"The compromise of `feeddrive optimize {source}`.\n"
                  f"Chosen by {result.front.attrs['compromise_rule']}.\n"
                  f"Varied: {', '.join(json.loads(result.front.attrs['vary']))}\n"
                  f"Objectives: {', '.join(json.loads(result.front.attrs['objectives']))}")
        paths["best"].write_text(design_toml(result.best, header), encoding="utf-8")
        paths["plot"] = out / "front.png"
        _figure(result, sequential).savefig(paths["plot"], dpi=110)
    return paths


def objective_label(objective, attrs: dict) -> str:
    """An axis label a reader understands: the metric's long name, |.| when taken as an
    absolute value, its unit, and which way is better ("bandwidth omega_B (Eq. 16) [rad/s],
    maximised")."""
    name = attrs.get("long_name", objective.metric)
    name = f"|{name}|" if objective.absolute else name
    return f"{name} [{attrs.get('units', '1')}], {'maximised' if objective.maximize else 'minimised'}"


def _figure(result: Optimization, sequential: Optimization | None):
    from matplotlib.figure import Figure

    front = result.front
    objectives = _objectives(front)
    labels = [objective_label(o, front[o.metric].attrs) for o in objectives]
    m = len(labels)
    n_pairs = max(1, m * (m - 1) // 2)
    fig = Figure(figsize=(5.5 * min(n_pairs, 3), 4.5 * ((n_pairs + 2) // 3)))
    axes = fig.subplots((n_pairs + 2) // 3, min(n_pairs, 3), squeeze=False)
    values = _own_sense(front, objective_matrix(front))
    history = result.history
    feasible = history.feasible.values.astype(bool)
    evaluated = np.stack([history[f"objective_{o.name}"].values[feasible] for o in objectives],
                         axis=1)
    start = np.array([result.start[o.metric].item() for o in objectives], dtype=float)
    start = np.where([o.absolute for o in objectives], np.abs(start), start)
    seq = (_own_sense(sequential.front, objective_matrix(sequential.front))
           if sequential is not None and sequential.front.sizes["design"] else None)
    pick = int(np.flatnonzero(front.compromise.values)[0])
    draw_front(axes, labels, values, evaluated=evaluated, start=start, compromise=pick,
               sequential=seq)
    size = front.sizes["design"]
    fig.suptitle(f"{front.attrs['design_name']}\n{size} design{'s' * (size != 1)} on the front, "
                 f"{front.attrs['evaluations']} evaluated", fontsize="medium")
    fig.tight_layout()
    return fig


def comparison_rows(result: Optimization) -> list[dict]:
    """Requirement by requirement: the starting design's value and verdict beside the
    compromise's (stability first; None for the compromise when nothing is feasible)."""
    start = check_json(hold(result.design, result.start), result.start)["requirements"]
    best: list = [None] * len(start)
    if result.best is not None:
        metrics = evaluate(result.best)
        best = check_json(hold(result.best, metrics), metrics)["requirements"]
    return [{"metric": s["metric"], "bound": s["bound"], "units": s["units"],
             "start_value": s["value"], "start_pass": s["pass"],
             "best_value": b["value"] if b else None, "best_pass": b["pass"] if b else None}
            for s, b in zip(start, best, strict=True)]


def optimization_json(result: Optimization) -> dict:
    """The object of ``feeddrive optimize --json``."""
    front = result.front
    best: dict = {}
    if result.best is not None:
        row = front.isel(design=int(np.flatnonzero(front.compromise.values)[0]))
        for spec in json.loads(front.attrs["vary"]):
            key = spec.split("=", 1)[0]
            value = row[key].item()
            best[key] = value if isinstance(value, str) else json_value(value)
        for o in _objectives(front):
            best[o.metric] = json_value(row[o.metric].item())
    out = {"evaluations": int(front.attrs["evaluations"]), "front_size": front.sizes["design"],
           "hypervolume": json_value(front.attrs["hypervolume"]), "best": best,
           "compromise_rule": front.attrs["compromise_rule"],
           "feasible": result.best is not None}
    if result.hardest is not None:
        out["hardest_requirement"] = result.hardest
    out["uncertified_evaluations"] = int(front.attrs.get("uncertified_evaluations", 0))
    return out


def sequential_json(integrated: Optimization, sequential, mechanism: dict) -> dict:
    """The sequential design beside the integrated one: its mechanism, its front and how the
    integrated front stands against it (:func:`feeddrive.optimize.compare_fronts`)."""
    out = {"mechanism": mechanism, "front_size": 0, "best": {}, "comparison": None}
    if sequential is not None:
        out["front_size"] = sequential.front.sizes["design"]
        out["best"] = optimization_json(sequential)["best"]
    if out["front_size"] and integrated.front.sizes["design"]:
        out["comparison"] = json_clean(compare_fronts(objective_matrix(integrated.front),
                                                      objective_matrix(sequential.front)))
    return out
