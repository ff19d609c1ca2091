"""The demo report: Bode plots of G_m, L and G_c, a table of the design requirements, and the
HTML page of ``feeddrive check --report``."""

from __future__ import annotations

import json
from pathlib import Path

from ..analysis.evaluation import evaluate
from ..analysis.metric_table import METRICS
from ..analysis.requirements import hold
from ..analysis.responses import frequency_responses
from ..design.schema import Design
from ..plot.bode import bode, nyquist
from .html_report import write_html_report
from .jsonout import check_json, format_value, metrics_json, requirement_note
from .sized import requirement_words, sized_rows, stamp

__all__ = ["write_report"]


def write_report(design: Design, out_dir: Path, source: str = "",
                 frequency_unit: str = "Hz") -> dict[str, Path]:
    """Evaluate ``design`` and write the demo's report into ``out_dir``.

    Written: bode.png (G_m, L and G_c with the margins marked), nyquist.png (L with the
    modulus-margin circle), results.json, report.md and report.html (the page of
    ``feeddrive check --report``). The figures are drawn on matplotlib Figures of their own,
    so no pyplot state or backend is touched.

    Parameters
    ----------
    design : Design
        The design.
    out_dir : Path
        The folder, made if needed.
    source : str
        The design file's name, shown in the reports.
    frequency_unit : {"Hz", "rad/s"}
        The Bode plot's frequency unit.

    Returns
    -------
    dict of str to Path
        The paths written, by kind.
    """
    from matplotlib.figure import Figure

    out_dir.mkdir(parents=True, exist_ok=True)
    ds = evaluate(design)
    values = metrics_json(ds)
    paths = {"bode": out_dir / "bode.png", "nyquist": out_dir / "nyquist.png",
             "json": out_dir / "results.json", "report": out_dir / "report.md"}
    responses = frequency_responses(design)
    fig = Figure(figsize=(13, 6.5))
    axes = fig.subplots(2, 3, sharex="col")
    bode(responses, axes=axes, title=design.name or "design", metrics=ds,
         frequency_unit=frequency_unit)
    fig.tight_layout()
    fig.savefig(paths["bode"], dpi=110)
    fig = Figure(figsize=(6, 6))
    nyquist(responses, ax=fig.add_subplot(), metrics=ds)
    fig.tight_layout()
    fig.savefig(paths["nyquist"], dpi=110)
    paths["json"].write_text(json.dumps(values, indent=2) + "\n")
    lines = [f"# feeddrive report: {design.name or 'design'}", ""]
    if source:
        lines += [f"Design file: `{source}`", ""]
    lines += [f"Evaluated on {stamp()}.", "", "## What was sized", "", "| what | value | key |",
              "|---|---|---|"]
    lines += [f"| {_cell(label)} | {_cell(text)} | `{key}` |"
              for label, key, text in sized_rows(design)]
    lines += [""]
    lines += ["![Bode plots of G_m, L and G_c](bode.png)", "",
              "![Nyquist plot of L with the modulus-margin circle](nyquist.png)", ""]
    lines += _check_lines(check_json(hold(design, ds), ds))
    lines += ["## Every metric", "", "| metric | value | unit |", "|---|---|---|"]
    for key, (units, long_name) in METRICS.items():
        lines.append(f"| {_cell(long_name)} (`{key}`) | {format_value(values[key])} | "
                     f"{_cell(units)} |")
    paths["report"].write_text("\n".join(lines) + "\n")
    paths["html"] = write_html_report(design, ds, check_json(hold(design, ds), ds),
                                      out_dir / "report.html", source=source)
    return paths


def _check_lines(out: dict) -> list[str]:
    """The check table of the report: each requirement with its bound, value, slack and verdict."""
    lines = [f"## Requirements: {'all pass' if out['pass'] else 'FAIL'}", "",
             "| requirement | bound | value | slack | unit | verdict |",
             "|---|---|---|---|---|---|"]
    for row in out["requirements"]:
        verdict = ("pass" if row["pass"] else "**fail**") + requirement_note(row)
        words = ("closed loop stable" if row["metric"] == "stable"
                 else requirement_words(row["metric"]))
        lines.append(f"| {_cell(words)} (`{row['metric']}`) | {_cell(row['bound'])} | "
                     f"{format_value(row['value'])} | {format_value(row['slack'])} | "
                     f"{_cell(row['units'])} | {verdict} |")
    return lines + [""]


def _cell(text) -> str:
    """Text for a Markdown table cell: its pipes escaped (``|1 + L|`` would end the cell)."""
    return str(text).replace("|", "\\|")
