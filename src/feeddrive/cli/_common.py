"""What every command shares: loading a design with ``--set``, quantity and list options,
one-line errors with exit code 2, and the progress bar."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from ..errors import DesignError, FeeddriveError

__all__ = ["BUNDLED", "FLAGS", "Direction", "Invocation", "FrequencyOption", "FrequencyUnit", "SurfaceKind",
           "Output", "bad_input", "band", "console", "fail", "flag", "literal", "load", "message",
           "number_column", "os_message", "out_file", "out_folder", "pairs", "print_table",
           "progress", "quantity", "strict", "warnings_to_stderr"]

BUNDLED = Path(__file__).resolve().parents[1] / "examples" / "xy_table_lower_axis.toml"

#: Python parameter of the core -> the CLI's flag, for messages
FLAGS = {"revolutions": "--revolutions", "step": "--step", "duration": "--duration",
         "clock": "--clock", "chunk": "--chunk", "grid": "--vary", "band_hz": "--band",
         "direction": "--direction", "output": "--output", "kind": "--kind", "at": "--at",
         "columns": "--columns", "substeps": "--substeps", "commands": "--signal",
         "sampling_period": "--sampling-period", "resume": "--resume", "overwrite": "--overwrite",
         "force_per_volt": "--force-per-volt", "cutoff_hz": "--cutoff",
         "decimation": "--decimation", "min_speed": "--min-speed",
         "command_delay": "--command-delay", "frequency_unit": "--frequency-unit"}


class SurfaceKind(StrEnum):
    surface = "surface"
    heatmap = "heatmap"


class Direction(StrEnum):
    ccw = "ccw"
    cw = "cw"
    both = "both"


class Output(StrEnum):
    table = "table"
    motor = "motor"


class FrequencyUnit(StrEnum):
    """The frequency axis of every Bode-type figure (plot.FREQUENCY_UNITS; Hz by default)."""

    hz = "Hz"
    rad_s = "rad/s"


FrequencyOption = Annotated[FrequencyUnit, typer.Option(
    "--frequency-unit", help="frequency axis of the Bode figures: Hz or rad/s")]


def flag(*decls: str, **kwargs):
    """``typer.Option`` of an on/off flag, shown in --help without a ``<bool>`` type."""
    return typer.Option(*decls, metavar="", **kwargs)


def message(exc: FeeddriveError) -> str:
    """The one-line message of a core error, with Python parameters named as flags."""
    where = FLAGS.get(exc.where, exc.where)
    text = f"{where}: {exc.problem}" if where else exc.problem
    named = exc.parameter if isinstance(exc.parameter, tuple) else (exc.parameter,)
    flags = [FLAGS[p] for p in named if p in FLAGS and p != exc.where]
    if flags:
        text += f" ({' or '.join(flags)})"
    return text


def fail(text: str) -> None:
    typer.echo(f"feeddrive: error: {text}", err=True)
    raise typer.Exit(code=2)


@contextmanager
def bad_input() -> Iterator[None]:
    """Bad input inside the block ends the command with one line and exit code 2."""
    try:
        yield
    except FeeddriveError as exc:
        fail(message(exc))
    except OSError as exc:
        fail(os_message(exc))


def os_message(exc: OSError) -> str:
    """An operating-system fault in one line: its file and the reason (no errno)."""
    reason = exc.strerror or exc.__class__.__name__
    return f"{exc.filename}: {reason.lower()}" if exc.filename else reason


def out_folder(path: Path, option: str = "--out") -> Path:
    """``path`` as an output folder, created now (before any long computation): a file
    there, or a folder that cannot be created or written, is one line naming ``option``
    and the path, exit 2."""
    if path.exists() and not path.is_dir():
        fail(f"{option}: {path} is a file; expected a folder to write into")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        fail(f"{option}: cannot create the folder {path} ({(exc.strerror or '').lower()})")
    if not os.access(path, os.W_OK):
        fail(f"{option}: cannot write into {path} (permission denied)")
    return path


def out_file(path: Path, option: str = "--out") -> Path:
    """``path`` as an output file: its folder created now, a folder at the path itself, or
    a folder that cannot be created or written, one line naming ``option`` and the path."""
    if path.is_dir():
        fail(f"{option}: {path} is a folder; expected a file name")
    out_folder(path.parent if str(path.parent) else Path("."), option)
    return path


@contextmanager
def warnings_to_stderr() -> Iterator[None]:
    """The core's warnings inside the block, each as one line on stderr."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UserWarning)
        yield
    for w in caught:
        typer.echo(f"feeddrive: warning: {w.message}", err=True)


@dataclass(frozen=True)
class Invocation:
    """The root options of one ``feeddrive`` invocation, which every command reads from its
    click context (:func:`strict`)."""

    #: ``feeddrive --strict``: an implausible value (a 25 m screw) is an error, not a warning
    strict: bool = False


def strict() -> bool:
    """Whether this invocation runs with ``--strict`` (False outside a command): its root
    context's :class:`Invocation`. The context is that of whichever copy of click typer runs
    on (its own or click itself), found through typer's Context's base class."""
    import importlib

    core = typer.Context.__mro__[1].__module__  # "click.core", or typer's copy of it
    current = importlib.import_module(core.rsplit(".", 1)[0] + ".globals").get_current_context
    ctx = current(silent=True)
    obj = ctx.find_root().obj if ctx is not None else None
    return isinstance(obj, Invocation) and obj.strict


def load(file: Path, sets: list[str] | None, catalog: Path | None = None):
    """The design of ``file`` with ``--set`` applied (and ``--catalog``, when given); bad input
    ends the command (exit 2), and implausible values are warned about on stderr."""
    from ..design.files import load_design, parse_assignment

    with bad_input(), warnings_to_stderr():
        overrides = dict(parse_assignment(s) for s in sets or [])
        return load_design(file, overrides, catalog=catalog, strict=strict())


def quantity(text: str, unit: str, flag: str, *, positive: bool = True,
             like: str | None = None) -> float:
    """A quantity option ("0.5ms", "25 mm", or a bare SI number) in ``unit``; ``like`` names
    the design key whose plausible range it is held to (a warning, or an error with
    ``--strict``)."""

    from ..design.plausible import PLAUSIBLE, suggest_unit
    from ..design.units import number_or_text, to_si

    value = to_si(number_or_text(text), unit, flag)
    if positive and not value > 0:
        raise DesignError(flag, f"must be > 0, got {text!r}")
    if like is not None and not PLAUSIBLE[like][0] <= value <= PLAUSIBLE[like][1]:
        low, high = PLAUSIBLE[like]
        hint = suggest_unit(value, unit, low, high)
        text = (f"{value:g} {unit} is far outside what it is in a feed drive ({low:g} to "
                f"{high:g} {unit})" + (f": did you mean {hint}?" if hint else ""))
        if strict():
            raise DesignError(flag, text + " (--strict)")
        typer.echo(f"feeddrive: warning: {flag}: {text}", err=True)
    return value


def pairs(items: list[str] | None, flag: str) -> dict[str, str]:
    """``KEY=VALUE`` items of a repeated option, as a mapping of stripped strings."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise DesignError(flag, f"expected KEY=VALUE, got {item!r}")
        key, value = (s.strip() for s in item.split("=", 1))
        out[key] = value
    return out


def band(text: str | None) -> tuple[float, float] | None:
    """``LO:HI`` in Hz, 0 <= LO < HI."""
    if text is None:
        return None
    parts = text.split(":")
    try:
        lo, hi = (float(p) for p in parts)
    except ValueError:
        raise DesignError("--band", f"expected LO:HI in Hz, got {text!r}") from None
    if not 0 <= lo < hi:
        raise DesignError("--band", f"expected 0 <= LO < HI, got {text!r}")
    return lo, hi


class progress:
    """A rich progress bar on stderr (designs, rate, time left); silent when not a terminal."""

    def __init__(self, total: int):
        self.total = total
        self.bar = None

    def __enter__(self):
        if not sys.stderr.isatty():
            return lambda n: None
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeRemainingColumn,
        )

        self.bar = Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(),
                            TextColumn("{task.fields[rate]}"), TimeRemainingColumn(),
                            console=Console(stderr=True))
        self.bar.start()
        task = self.bar.add_task("sweep", total=self.total, rate="")

        def advance(n: int) -> None:
            self.bar.advance(task, n)
            speed = self.bar.tasks[0].speed
            self.bar.update(task, rate=f"{speed:,.0f} designs/s" if speed else "")

        return advance

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.stop()
        return False


def console(stderr: bool = False):
    """The console every table prints to: as wide as the terminal, and 200 columns when the
    output is not a terminal (a pipe, a file), so that no number is cut or wrapped."""
    import sys

    from rich.console import Console

    stream = sys.stderr if stderr else sys.stdout
    return Console(stderr=stderr, width=None if stream.isatty() else 200)


def literal(text) -> str:
    """``text`` as rich prints it, brackets and all (no markup read into it)."""
    from rich.markup import escape

    return escape(str(text))


def print_table(table) -> None:
    """Print ``table`` so that no column of :func:`number_column` is ever narrower than its
    widest value: on a narrow terminal the table grows past it rather than cut a number."""
    from rich.text import Text

    for column in table.columns:
        if column.no_wrap:
            cells = [column.header, *column.cells]
            column.min_width = max(Text.from_markup(str(c)).cell_len for c in cells)
    console().print(table)


def number_column(table, name: str, justify: str = "right") -> None:
    """A column of numbers, or of names a reader copies: not wrapped, and never cut (a value
    wider than the terminal folds onto the next line whole digits and all)."""
    table.add_column(literal(name), justify=justify, no_wrap=True, overflow="fold")
