"""Bode plots of one design (G_m, L and G_c side by side, the demo's figure) and the Nyquist
plot of L, with the margins marked as MATLAB's ``margin`` does (docs/cli.md, ``demo``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from ..errors import DesignError

__all__ = ["FREQUENCY_UNITS", "MarginMarks", "bode", "bode_lines", "frequency_factor", "margin_marks",
           "nyquist", "odd_180"]

_LABELS = {"Gm": "G_m(s): V_s -> v_t [m/(V s)]", "L": "L(z): loop at the plant input",
           "Gc": "G_c(z): table position / command"}
#: frequency unit of every Bode-type figure -> its factor from rad/s; the first is the default
FREQUENCY_UNITS = {"Hz": 1 / (2 * np.pi), "rad/s": 1.0}
_MARK = dict(color="tab:red", lw=1.2)


def _scalar(metrics: xr.Dataset | None, name: str) -> float:
    """One design's metric as a float, NaN when absent."""
    if metrics is None or name not in metrics:
        return float("nan")
    return float(np.asarray(metrics[name]).reshape(-1)[0])


def frequency_factor(unit: str) -> float:
    """The factor from rad/s to ``unit`` (a key of :data:`FREQUENCY_UNITS`)."""
    if unit not in FREQUENCY_UNITS:
        raise DesignError("frequency_unit", f"expected one of {', '.join(FREQUENCY_UNITS)}, "
                          f"got {unit!r}")
    return FREQUENCY_UNITS[unit]


def bode_lines(responses: xr.Dataset) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Magnitude [dB] and unwrapped phase [deg] of ``Gm``, ``L`` and ``Gc`` over
    ``responses.omega`` -- what :func:`bode` draws, for any drawing library."""
    out = {}
    for key in ("Gm", "L", "Gc"):
        h = responses[key].values
        out[key] = (20 * np.log10(np.abs(h)), np.degrees(np.unwrap(np.angle(h))))
    return out


def odd_180(phase: np.ndarray) -> list[float]:
    """-180 deg and its odd multiples within the unwrapped phase's range."""
    lo, hi = np.nanmin(phase), np.nanmax(phase)
    first, last = int(np.ceil((lo + 180) / 360)), int(np.floor((hi + 180) / 360))
    return [-180.0 + 360 * n for n in range(first, last + 1)]


@dataclass(frozen=True)
class MarginMarks:
    """MATLAB ``margin``-style marks of one design, from its computed metrics (never from the
    plotted grid). Frequencies in rad/s, NaN where a mark does not exist.

    ``gain`` is (margin dB, phase crossover, |L| there in dB), ``phase`` (margin deg, gain
    crossover, phase of L there in deg), either None; ``stable`` is None without metrics."""

    gain: tuple[float, float, float] | None
    phase: tuple[float, float, float] | None
    main_crossover: float
    bandwidth: float
    stable: bool | None


def margin_marks(responses: xr.Dataset, metrics: xr.Dataset | None) -> MarginMarks:
    """The marks :func:`bode` draws from ``metrics`` (one design's evaluation)."""
    w = responses.omega.values
    mag_l, phase_l = bode_lines(responses)["L"]
    gm, wp = _scalar(metrics, "loop_gain_margin_db"), _scalar(metrics, "loop_phase_crossover_rad_s")
    pm, wg = _scalar(metrics, "loop_phase_margin_deg"), _scalar(metrics, "loop_gain_crossover_rad_s")
    gain = (gm, wp, _at(w, mag_l, wp)) if np.isfinite(gm) and np.isfinite(wp) else None
    phase = (pm, wg, _at(w, phase_l, wg)) if np.isfinite(pm) and np.isfinite(wg) else None
    stable = _scalar(metrics, "stable")
    return MarginMarks(gain, phase, _scalar(metrics, "loop_main_crossover_rad_s"),
                       _scalar(metrics, "bandwidth_rad_s"),
                       None if np.isnan(stable) else bool(stable))


def bode(responses: xr.Dataset, *, axes=None, title: str = "", metrics: xr.Dataset | None = None,
         frequency_unit: str = "Hz") -> list:
    """Magnitude and phase of ``Gm``, ``L`` and ``Gc`` (docs/model.md, "Loop").

    Drawn: the 0 dB and -180 deg lines of L, the -3 dB line of G_c and the Nyquist frequency on
    every panel; with ``metrics`` also the worst gain margin at its phase crossover, the worst
    phase margin at its gain crossover, the main crossover, the bandwidth, and an unstable loop
    in red (:func:`margin_marks`).

    Parameters
    ----------
    responses : xarray.Dataset
        :func:`feeddrive.analysis.frequency_responses`'s Dataset.
    axes : array of matplotlib Axes, optional
        2 x 3 axes, magnitudes on top; made on a new figure when None.
    title : str
        The figure's title.
    metrics : xarray.Dataset, optional
        One design's :func:`feeddrive.evaluate` Dataset, whose margins are marked.
    frequency_unit : {"Hz", "rad/s"}
        The frequency axis's unit.

    Returns
    -------
    list
        The artists drawn.
    """
    k = frequency_factor(frequency_unit)
    if axes is None:
        import matplotlib.pyplot as plt

        _, axes = plt.subplots(2, 3, figsize=(13, 6.5), sharex="col")
    w = responses.omega.values
    drawn = []
    lines = bode_lines(responses)
    for col, (key, (mag, phase)) in enumerate(lines.items()):
        drawn += axes[0, col].semilogx(w * k, mag)
        axes[0, col].set_title(_LABELS[key], fontsize=10)
        axes[0, col].set_ylabel("magnitude [dB]")
        drawn += axes[1, col].semilogx(w * k, phase)
        axes[1, col].set_ylabel("phase [deg]")
        axes[1, col].set_xlabel(f"frequency [{frequency_unit}]")
        for ax in axes[:, col]:
            ax.grid(True, which="both", alpha=0.3)
            drawn.append(ax.axvline(w[-1] * k, color="0.5", lw=0.8, ls="-."))
    drawn.append(axes[0, 0].text(w[-1] * k, 0.03, "Nyquist ", transform=axes[0, 0]
                                 .get_xaxis_transform(), fontsize=7, color="0.4", ha="right",
                                 va="bottom", rotation=90))
    drawn.append(axes[0, 1].axhline(0.0, color="k", lw=0.8))
    drawn += [axes[1, 1].axhline(p, color="k", lw=0.8) for p in odd_180(lines["L"][1])]
    drawn.append(axes[0, 2].axhline(-3.01, color="k", lw=0.8, ls="--"))
    if metrics is not None:
        drawn += _margin_marks(axes, margin_marks(responses, metrics), k, frequency_unit)
    if title:
        drawn.append(axes[0, 0].figure.suptitle(title))
    return drawn


def _at(w: np.ndarray, values: np.ndarray, omega: float) -> float:
    if not np.isfinite(omega):
        return float("nan")
    return float(np.interp(np.log(omega), np.log(w), values))


#: a label's box: the grid and curves behind it dimmed, so the text reads
_LABEL_BOX = {"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.85}


def _margin_marks(axes, marks: MarginMarks, k: float, unit: str) -> list:
    drawn = []
    if marks.gain is not None:
        gm, wp, mag = marks.gain
        drawn += axes[0, 1].plot([wp * k] * 2, [mag, 0.0], **_MARK)
        # the label in the axes' empty corner (a loop's magnitude falls to the right), not
        # on the curve; the red mark stays where the margin is
        drawn.append(axes[0, 1].text(0.98, 0.97, f"GM {gm:.3g} dB at {wp * k:.4g} {unit}",
                                     transform=axes[0, 1].transAxes, ha="right", va="top",
                                     fontsize=8, color="tab:red", bbox=_LABEL_BOX))
    if marks.phase is not None:
        pm, wg, phi = marks.phase
        drawn += axes[1, 1].plot([wg * k] * 2, [phi, phi - pm], **_MARK)
        drawn.append(axes[1, 1].text(0.02, 0.04, f"PM {pm:.3g} deg at {wg * k:.4g} {unit}",
                                     transform=axes[1, 1].transAxes, ha="left", va="bottom",
                                     fontsize=8, color="tab:red", bbox=_LABEL_BOX))
    for col, (w, name) in ((1, (marks.main_crossover, "main crossover")),
                           (2, (marks.bandwidth, "bandwidth"))):
        if np.isfinite(w):
            drawn.append(axes[0, col].axvline(w * k, color="tab:green", lw=0.8, ls=":",
                                              label=f"{name} {w * k:.4g} {unit}"))
            axes[0, col].legend(fontsize=7, loc="lower left")
    if marks.stable is False:
        for ax in axes[:, 1]:
            ax.set_facecolor("#fff0f0")
        axes[0, 1].set_title("L(z): UNSTABLE closed loop", color="red", fontsize=10)
    return drawn


def nyquist(responses: xr.Dataset, *, ax=None, metrics: xr.Dataset | None = None,
            span: float = 2.5) -> list:
    """Nyquist plot of L(e^{j omega T}) for 0 < omega <= pi/T (solid) and its mirror (dashed).

    Drawn: the unit circle, the critical point -1 and, with ``metrics``, the modulus-margin
    circle (centre -1, radius ``min |1 + L|`` as computed) and an unstable loop in red.

    Parameters
    ----------
    responses : xarray.Dataset
        :func:`feeddrive.analysis.frequency_responses`'s Dataset.
    ax : matplotlib Axes, optional
        Made on a new figure when None.
    metrics : xarray.Dataset, optional
        One design's :func:`feeddrive.evaluate` Dataset.
    span : float
        The view is the square of this half-width around -1/2, where margins are read.

    Returns
    -------
    list
        The artists drawn.
    """
    if ax is None:
        import matplotlib.pyplot as plt

        ax = plt.figure(figsize=(6, 6)).add_subplot()
    h = responses["L"].values
    circle = np.exp(1j * np.linspace(0, 2 * np.pi, 361))
    drawn = ax.plot(h.real, h.imag, color="tab:blue", label="L, 0 < omega <= pi/T")
    drawn += ax.plot(h.real, -h.imag, color="tab:blue", ls="--", lw=0.8)
    drawn += ax.plot(circle.real, circle.imag, color="0.5", lw=0.8, label="unit circle")
    drawn += ax.plot([-1.0], [0.0], "x", color="k", ms=8, mew=2)
    mm = _scalar(metrics, "modulus_margin")
    if np.isfinite(mm):
        ring = -1.0 + mm * circle
        drawn += ax.plot(ring.real, ring.imag, **_MARK, label=f"modulus margin {mm:.3g}")
    stable = _scalar(metrics, "stable")
    ax.set_title("Nyquist plot of L" + (": UNSTABLE closed loop" if stable == 0 else ""),
                 color="red" if stable == 0 else "black")
    ax.set_xlim(-0.5 - span, -0.5 + span)
    ax.set_ylim(-span, span)
    ax.set_aspect("equal")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.axvline(0.0, color="k", lw=0.5)
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    ax.grid(True, alpha=0.3)
    # beside the axes: a loop's curve may pass through any corner of the view
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return drawn
