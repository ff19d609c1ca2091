"""The design space of an optimisation: which keys vary, over what, and how they are scaled.

A continuous variable ``KEY=LO:HI`` (``:log`` for a log scale, as gains and stiffnesses want)
is searched as a nondimensional x in [0, 1]: ``LO + x (HI - LO)``, or ``LO (HI/LO)^x``. A choice
``KEY=A,B,C`` (catalogue models, the integrator, the feedback points) is an integer code column:
the operators (:mod:`.operators`) cross and mutate it as a category, never as a number. A model
choice stands for every value its catalogue entry sets, so one code column fills the section
(docs/optimize.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..design.files import with_values
from ..design.schema import Design, key_info, split_key
from ..design.units import number_or_text, refuse_dash_range, to_si
from ..errors import DesignError

__all__ = ["Space", "Variable", "make_space", "parse_vary"]


@dataclass(frozen=True)
class Variable:
    """One varied key: a continuous range (``lo``, ``hi`` in SI, ``log``) or ``options``."""

    key: str
    lo: float = np.nan
    hi: float = np.nan
    log: bool = False
    options: tuple[Any, ...] = ()

    @property
    def is_choice(self) -> bool:
        return bool(self.options)

    def spec(self) -> str:
        """The variable as ``--vary`` writes it."""
        if self.is_choice:
            return f"{self.key}={','.join(str(o) for o in self.options)}"
        return f"{self.key}={self.lo:g}:{self.hi:g}" + (":log" if self.log else "")


def parse_vary(text: str) -> tuple[str, Any]:
    """One ``--vary`` of ``feeddrive optimize``.

    Parameters
    ----------
    text : str
        ``KEY=LO:HI[:log]`` or ``KEY=A,B,C``.

    Returns
    -------
    tuple
        ``(key, range or options)``: a range is ``(lo, hi)`` or ``(lo, hi, "log")``, options
        a list.

    Raises
    ------
    DesignError
        For text that is not ``KEY=...``.
    """
    if "=" not in text:
        raise DesignError(text, "expected KEY=LO:HI[:log] or KEY=A,B,C")
    key, raw = (s.strip() for s in text.split("=", 1))
    split_key(key)
    for item in raw.replace(":", ",").split(","):
        refuse_dash_range(item, key)
    if "," in raw:
        options = [number_or_text(s.strip()) for s in raw.split(",")]
        if any(o == "" for o in options):
            raise DesignError(key, f"an empty option in {raw!r}")
        return key, options
    parts = [s.strip() for s in raw.split(":")]
    if len(parts) == 3 and parts[2] == "log":
        return key, (number_or_text(parts[0]), number_or_text(parts[1]), "log")
    if len(parts) != 2 or not all(parts):
        raise DesignError(key, f"expected LO:HI, LO:HI:log or a comma list A,B,C, got {raw!r}")
    return key, (number_or_text(parts[0]), number_or_text(parts[1]))


def _variable(key: str, spec: Any) -> Variable:
    unit, _ = key_info(key)
    if isinstance(spec, str):
        spec = parse_vary(f"{key}={spec}")[1]
    if isinstance(spec, list):
        options = tuple(dict.fromkeys(spec))
        if len(options) < 2:
            raise DesignError(key, "a choice needs two or more different options")
        return Variable(key, options=options)
    if not isinstance(spec, tuple) or len(spec) not in (2, 3) or (len(spec) == 3
                                                                   and spec[2] != "log"):
        raise DesignError(key, f"expected (lo, hi), (lo, hi, 'log') or a list of options, "
                          f"got {spec!r}")
    if unit is None:
        raise DesignError(key, "not a number: vary it as a choice (A,B,C)")
    lo, hi = (to_si(v, unit, key) for v in spec[:2])
    log = len(spec) == 3
    if not lo < hi:
        raise DesignError(key, f"the range needs LO < HI, got {lo:g} to {hi:g} {unit}")
    if log and lo <= 0:
        raise DesignError(key, f"a log range needs LO > 0, got {lo:g} {unit}")
    return Variable(key, lo=lo, hi=hi, log=log)


@dataclass(frozen=True)
class Space:
    """The encoded search space over ``design``: x columns in the order of ``variables``.

    ``choices[i]`` maps each key that choice variable i sets to an array over its options
    (SI floats, NaN for an absent optional value, or strings), so decoding a code column is one
    fancy index per key.
    """

    design: Design
    variables: tuple[Variable, ...]
    choices: dict[int, dict[str, np.ndarray]] = field(default_factory=dict)

    @property
    def n_var(self) -> int:
        return len(self.variables)

    @property
    def upper(self) -> np.ndarray:
        """The upper bound of each column: 1 for a continuous one, the last code for a choice."""
        return np.array([len(v.options) - 1 if v.is_choice else 1.0 for v in self.variables])

    @property
    def choice_columns(self) -> np.ndarray:
        return np.array([v.is_choice for v in self.variables], dtype=bool)

    def decode(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Encoded rows ``x`` (n, n_var) -> the ``vary`` arrays of :func:`feeddrive.evaluate`."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        out: dict[str, np.ndarray] = {}
        for i, v in enumerate(self.variables):
            if v.is_choice:
                codes = np.clip(np.rint(x[:, i]), 0, len(v.options) - 1).astype(int)
                out.update({k: column[codes] for k, column in self.choices[i].items()})
            elif v.log:
                out[v.key] = v.lo * (v.hi / v.lo) ** np.clip(x[:, i], 0.0, 1.0)
            else:
                out[v.key] = v.lo + np.clip(x[:, i], 0.0, 1.0) * (v.hi - v.lo)
        return out

    def values(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Encoded rows -> the varied keys' own values (a model name, not its entry's values)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        decoded = self.decode(x)
        out = {}
        for i, v in enumerate(self.variables):
            if v.is_choice:
                codes = np.clip(np.rint(x[:, i]), 0, len(v.options) - 1).astype(int)
                out[v.key] = np.array(v.options, dtype=object)[codes]
            else:
                out[v.key] = decoded[v.key]
        return out

    def encode(self, design: Design) -> np.ndarray:
        """``design``'s own values as one encoded row (clipped into the ranges; a choice the
        design does not hold takes the first option)."""
        row = np.zeros(self.n_var)
        for i, v in enumerate(self.variables):
            value = design.get(v.key)
            if v.is_choice:
                row[i] = v.options.index(value) if value in v.options else 0
            elif value is not None:
                x = (np.log(value / v.lo) / np.log(v.hi / v.lo) if v.log
                     else (value - v.lo) / (v.hi - v.lo))
                row[i] = float(np.clip(x, 0.0, 1.0))
        return row

    def row_values(self, x: np.ndarray) -> dict[str, Any]:
        """One encoded row -> the varied keys' own values as plain Python scalars."""
        return {k: _plain(a[0]) for k, a in self.values(np.atleast_2d(x)).items()}

    def design_at(self, x: np.ndarray) -> Design:
        """One encoded row as a complete, validated design (for ``best.toml`` and checks)."""
        return with_values(self.design, self.row_values(x))


def _plain(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value


def make_space(design: Design, vary: dict[str, Any]) -> Space:
    """The optimisation's variables: ``vary`` parsed and checked against ``design``.

    Parameters
    ----------
    design : Design
        The starting design.
    vary : dict
        Dotted key -> ``(lo, hi)`` or ``(lo, hi, "log")``, a list of options, or the CLI's text.

    Returns
    -------
    Space
        The scaled continuous variables and the catalogue or categorical choices, with the
        decoding of a population into design values.

    Raises
    ------
    DesignError
        Naming the key: an unknown key, a malformed range, a key that cannot vary, an unknown
        catalogue model (with the nearest ones), or two variables that set the same key.
    """
    if not vary:
        raise DesignError("vary", "give at least one variable (--vary KEY=LO:HI or KEY=A,B,C)")
    variables = tuple(_variable(k, s) for k, s in vary.items())
    choices: dict[int, dict[str, np.ndarray]] = {}
    owner = {v.key: v.key for v in variables if not v.is_choice}
    for i, v in enumerate(variables):
        if not v.is_choice:
            continue
        table = _choice_table(design, v)
        for key in table:
            if key in owner and owner[key] != v.key:
                raise DesignError(v.key, f"its options set {key}, which {owner[key]} varies "
                                  "too: vary one of them")
            owner[key] = v.key
        choices[i] = table
    return Space(design=design, variables=variables, choices=choices)


def _choice_table(design: Design, v: Variable) -> dict[str, np.ndarray]:
    """Each key the options of ``v`` set -> its value per option."""
    flats = []
    for option in v.options:
        try:
            flats.append(with_values(design, {v.key: option}).flat())
        except DesignError as exc:
            raise DesignError(f"vary {v.key}", f"option {option!r}: {exc.where}: {exc.problem}") \
                from None
    base = design.flat()
    table: dict[str, np.ndarray] = {}
    for key in base:
        column = [f[key] for f in flats]
        if all(c == column[0] for c in column) and column[0] == base[key] and key != v.key:
            continue
        unit, _ = key_info(key)
        if unit is not None:
            table[key] = np.array([np.nan if c is None else float(c) for c in column])
        elif not key.endswith(".model"):
            table[key] = np.array(column)
    return table
