"""Requirements: bounds on metrics, held against an evaluation (``feeddrive check``).

A design file's ``[requirements]`` maps a metric name (a JSON key of the catalogue) to a bound
string, a unit allowed: ``loop_phase_margin_deg = ">= 40"``, ``max_command_v = "<= 9 V"``, or a
list of two, ``radius_error_m = ["> -5 um", "< 5 um"]``. Stability is always required: the
check's first row is ``stable``, with the slack 1 - pole radius. The slack of a bound is how
far inside it the value is, in the metric's unit (negative outside). A metric that is NaN
(unstable, or an input not given) fails, and the check names the missing keys. A metric of the
frequency search (:data:`~feeddrive.analysis.metric_table.SEARCHED`: margins, crossovers,
bandwidth, peak command gain) whose design is not ``certified`` fails too, whatever its value:
its row's ``certified`` is False (docs/cli.md, ``feeddrive check``).
"""

from __future__ import annotations

import operator
import re
from typing import Any, NamedTuple

import numpy as np
import xarray as xr

from ..design.schema import Design
from ..design.units import number_or_text, to_si
from ..errors import DesignError
from .evaluation import evaluate, evaluate_envelope
from .metric_table import INPUTS, METRICS, proved

__all__ = ["RequirementBound", "check", "hold", "missing_inputs", "parse_requirements",
           "stored_requirement_bounds"]

_OPS = {">=": operator.ge, ">": operator.gt, "<=": operator.le, "<": operator.lt}
_BOUND = re.compile(r"^\s*(>=|<=|>|<)\s*(\S.*?)\s*$")


class RequirementBound(NamedTuple):
    """One bound of a requirement: ``metric op value``, value in the metric's SI unit."""

    metric: str
    op: str
    value: float
    text: str

    def holds(self, x):
        return _OPS[self.op](x, self.value)

    def slack(self, x):
        """How far inside the bound ``x`` is (negative outside), in the metric's unit."""
        return x - self.value if self.op in (">", ">=") else self.value - x


def _number(text: str, units: str, key: str) -> float:
    """A bound's value in the metric's unit; a bare number is in that unit already."""
    if units == "dB" and text.endswith("dB"):
        text = text[:-2].strip()  # pint's dB is logarithmic: read the number
    return to_si(number_or_text(text), "" if units == "1" else units, key)


def parse_requirements(design: Design) -> list[list[RequirementBound]]:
    """The design's ``[requirements]`` as bounds, one list (of one or two) per metric.

    Parameters
    ----------
    design : Design
        A design with a ``requirements`` table.

    Returns
    -------
    list of list of RequirementBound
        Per metric its bounds (metric, operator, SI value, the text as written).

    Raises
    ------
    DesignError
        Naming ``requirements.METRIC``: an unknown metric (with the nearest names), a bound that
        is not ``OP VALUE``, a value of the wrong unit, or a list that is not one or two bounds.
    """
    import difflib

    out = []
    for metric, spec in design.requirements.items():
        key = f"requirements.{metric}"
        if metric not in METRICS or metric == "stable":
            close = difflib.get_close_matches(metric, list(METRICS), n=3, cutoff=0.5)
            hint = f"; did you mean {', '.join(repr(c) for c in close)}?" if close else ""
            raise DesignError(key, "not a metric" + hint)
        texts = [spec] if isinstance(spec, str) else list(spec)
        if not 1 <= len(texts) <= 2:
            raise DesignError(key, f"give one bound or a list of two, got {len(texts)}")
        bounds = []
        for text in texts:
            m = _BOUND.match(text)
            if m is None:
                raise DesignError(key, f"expected a bound such as '>= 40' or '<= 9 V', got {text!r}")
            value = _number(m.group(2), METRICS[metric][0], key)
            bounds.append(RequirementBound(metric, m.group(1), value, text.strip()))
        out.append(bounds)
    return out


def missing_inputs(design: Design, metric: str) -> list[str]:
    """The optional keys ``metric`` needs that the design does not give."""
    out = []
    for need in INPUTS.get(metric, ()):
        options = need.split("|")
        if all(design.get(k) is None for k in options):
            out.append(" or ".join(options))
    return out


def check(design: Design, vary: dict[str, Any] | None = None, *,
          search: str = "certified") -> xr.Dataset:
    """Hold every requirement of ``design`` (and stability) against its evaluation.

    Parameters
    ----------
    design : Design
        A design whose ``requirements`` table states the bounds.
    vary : dict, optional
        Paired variations, as for :func:`feeddrive.evaluate`: every design of the batch is
        checked.
    search : {"certified", "grid"}
        The frequency search, as for :func:`feeddrive.evaluate`: under the opt-in grid search
        no searched metric is ``certified``, so none of them passes.

    Returns
    -------
    xarray.Dataset
        Along ``requirement`` (the metric names, ``stable`` first): ``bound`` (text),
        ``value`` and ``slack`` (in the metric's unit, see ``units``), ``certified`` and
        ``passed``, with the batch's dimensions after it; ``missing`` names the absent inputs
        of a NaN metric. The scalar (or per-design) ``all_passed`` is the verdict. A metric
        of the frequency search passes only where its design is ``certified``.

    Examples
    --------
    >>> import feeddrive as fd
    >>> result = fd.check(fd.load_design(fd.example_path("xy_table_lower_axis")))
    >>> bool(result.all_passed), result.requirement.values[:2].tolist()
    (True, ['stable', 'loop_phase_margin_deg'])
    """
    if vary is None and design.envelope is not None:
        return hold(design, *evaluate_envelope(design, search=search))
    return hold(design, evaluate(design, vary=vary, search=search))


def hold(design: Design, ds: xr.Dataset, where: dict[str, dict] | None = None) -> xr.Dataset:
    """:func:`check` on an evaluation ``ds`` of ``design`` (or of its variations); ``where``
    (:func:`~feeddrive.analysis.evaluation.evaluate_envelope`'s) adds each row's worst
    point over the envelope, ``worst_nut_position_m`` and ``worst_payload_kg`` (NaN for a
    metric the envelope does not reduce)."""
    rules = parse_requirements(design)
    rows = [_stable_row(ds)] + [_row(ds, bounds, design) for bounds in rules]
    out = xr.concat(rows, dim="requirement", coords="minimal", compat="override")
    out = out.assign(all_passed=out.passed.all("requirement"))
    if where:
        names = [str(n) for n in out.requirement.values]
        for var, key in (("worst_nut_position_m", "nut_position_m"),
                         ("worst_payload_kg", "payload_kg")):
            column = [np.nan if n not in where or where[n][key] is None else where[n][key]
                      for n in names]
            out[var] = ("requirement", np.array(column, dtype=float))
    for name, (units, long_name) in _VARIABLES.items():
        if name in out:
            out[name].attrs.update(units=units, long_name=long_name)
    out.attrs.update(design_name=design.name)
    return out


#: the variables of a check: name -> (units, long_name); value and slack are in each row's
#: ``units``
_VARIABLES = {
    "bound": ("1", "the requirement's bound, as written"),
    "value": ("see units", "the metric's value"),
    "slack": ("see units", "how far inside the bound the value is (negative: outside)"),
    "passed": ("1", "the requirement holds"),
    "units": ("1", "the metric's SI unit"),
    "missing": ("1", "design keys the metric needs that the file does not give"),
    "certified": ("1", "the metric's value is proved (a metric of the frequency search on a "
                  "design whose search could not be certified fails)"),
    "all_passed": ("1", "every requirement holds, stability included"),
    "worst_nut_position_m": ("m", "the envelope's nut position where the value is worst"),
    "worst_payload_kg": ("kg", "the envelope's payload where the value is worst"),
}


def _stable_row(ds: xr.Dataset) -> xr.Dataset:
    value = ds.stable
    return xr.Dataset({"bound": ((), "true"), "value": value.astype(float),
                       "slack": 1.0 - ds.pole_radius, "passed": value.astype(bool),
                       "units": ((), "1"), "missing": ((), ""),
                       "certified": xr.ones_like(value, dtype=bool)},
                      coords={"requirement": "stable"})


def _row(ds: xr.Dataset, bounds: list[RequirementBound], design: Design) -> xr.Dataset:
    metric = bounds[0].metric
    value = ds[metric].astype(float)
    slack = bounds[0].slack(value)
    passed = bounds[0].holds(value)
    for b in bounds[1:]:
        slack = np.minimum(slack, b.slack(value))
        passed = passed & b.holds(value)
    passed = passed & value.notnull()
    certified = xr.ones_like(value, dtype=bool) & proved(
        metric, ds["certified"].astype(bool) if "certified" in ds else None)
    passed = passed & certified
    return xr.Dataset({"bound": ((), ", ".join(b.text for b in bounds)), "value": value,
                       "slack": slack, "passed": passed, "units": ((), METRICS[metric][0]),
                       "missing": ((), ", ".join(missing_inputs(design, metric))),
                       "certified": certified},
                      coords={"requirement": metric})


def stored_requirement_bounds(ds: xr.Dataset, metric: str) -> list[float]:
    """The bounds [SI] that the design stored with a sweep (its ``design_json`` attribute)
    puts on ``metric``; none when the result holds no design (the surface plot draws them)."""
    import json

    from ..design.files import parse_design

    text = ds.attrs.get("design_json")
    if not text:
        return []
    try:
        rows = parse_requirements(parse_design(json.loads(text)))
    except (ValueError, TypeError):
        return []
    return [b.value for row in rows for b in row if b.metric == metric]
