"""The demo report: Bode plots of G_m, L and G_c, and a table of the design requirements."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import xarray as xr

from .batch import make_batch
from .design import Design
from .evaluate import METRICS, build_controller, build_plant, evaluate
from .loop import loop_responses
from .plant import C_VELOCITY, continuous_state_space

__all__ = ["bode_data", "format_value", "json_value", "metrics_json", "write_report"]


def json_value(v):
    """SI value for JSON: NaN -> None, +-inf -> "inf"/"-inf" (DESIGN.md)."""
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    v = float(v)
    if np.isnan(v):
        return None
    if np.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


def format_value(v) -> str:
    """A JSON value for a table: 'n/a' for null, 6 significant digits for a number."""
    return "n/a" if v is None else (f"{v:.6g}" if isinstance(v, float) else str(v))


def metrics_json(ds: xr.Dataset) -> dict:
    """The JSON object of ``feeddrive evaluate --json`` for a single-design Dataset."""
    return {k: json_value(ds[k].item()) for k in METRICS}


def bode_data(design: Design, n: int = 2000) -> dict[str, np.ndarray]:
    """Frequency responses of one design for the Bode plots, omega up to the Nyquist frequency.

    G_m(j omega) is the continuous V_s -> v_t plant of Eq. 7 (dense solve of the state space);
    L and G_c are the discrete loop and closed loop at z = exp(j omega T_s).
    """
    b = make_batch(design)
    mech, plant = build_plant(b.values, b.reference_diameter)
    ctrl = build_controller(b.values)
    t = design.controller.sampling_period
    theta = np.geomspace(1e-4, np.pi, n)
    omega = theta / t
    a, bb = continuous_state_space(
        mech["motor_side_inertia"], mech["table_mass"], mech["lead_ratio"], mech["efficiency"],
        mech["equivalent_stiffness"], mech["motor_damping"], mech["table_damping"],
        mech["structural_damping"], mech["torque_per_volt"])
    m = 1j * omega[:, None, None] * np.eye(4) - a
    x = np.linalg.solve(m, np.broadcast_to(bb[:, None], (n, 4, 1)))[..., 0]
    r = loop_responses(plant.broadcast_to((1,)), ctrl.broadcast_to((1,)), theta[None])
    return {"omega": omega, "Gm": x @ C_VELOCITY, "L": r["L"][0], "Gc": r["Gc"][0]}


def _bode_figure(data: dict[str, np.ndarray], title: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), sharex="col")
    labels = {"Gm": "G_m(s): V_s -> v_t [m/(V s)]", "L": "L(z): loop at the plant input",
              "Gc": "G_c(z): table position / command"}
    w = data["omega"]
    for col, key in enumerate(("Gm", "L", "Gc")):
        h = data[key]
        axes[0, col].semilogx(w, 20 * np.log10(np.abs(h)))
        axes[0, col].set_title(labels[key], fontsize=10)
        axes[0, col].set_ylabel("magnitude [dB]")
        axes[1, col].semilogx(w, np.degrees(np.unwrap(np.angle(h))))
        axes[1, col].set_ylabel("phase [deg]")
        axes[1, col].set_xlabel("omega [rad/s]")
        for ax in axes[:, col]:
            ax.grid(True, which="both", alpha=0.3)
    axes[0, 1].axhline(0.0, color="k", lw=0.8)
    axes[0, 2].axhline(-3.01, color="k", lw=0.8, ls="--")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(design: Design, out_dir: Path, source: str = "") -> dict[str, Path]:
    """Evaluate ``design`` and write bode.png, results.json and report.md into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    ds = evaluate(design)
    values = metrics_json(ds)
    paths = {"bode": out_dir / "bode.png", "json": out_dir / "results.json",
             "report": out_dir / "report.md"}
    _bode_figure(bode_data(design), design.name or "design", paths["bode"])
    paths["json"].write_text(json.dumps(values, indent=2) + "\n")
    lines = [f"# feeddrive report: {design.name or 'design'}", ""]
    if source:
        lines += [f"Design file: `{source}`", ""]
    lines += ["![Bode plots of G_m, L and G_c](bode.png)", "",
              "| requirement | value | unit |", "|---|---|---|"]
    for key, (units, long_name) in METRICS.items():
        lines.append(f"| {long_name} (`{key}`) | {format_value(values[key])} | {units} |")
    paths["report"].write_text("\n".join(lines) + "\n")
    return paths
