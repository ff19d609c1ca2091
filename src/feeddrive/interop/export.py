"""The design's systems as files for MATLAB (``.mat``), NumPy (``.npz``) and any tool (``.json``):
for each system of :data:`~.control.SYSTEMS`, its ``A, B, C, D`` and ``Ts`` (0 for the
continuous G_m), under the system's name."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..design.schema import Design
from ..errors import DesignError
from .control import OPTIONAL_SYSTEMS, SYSTEMS, to_control

__all__ = ["FORMATS", "export_systems", "system_arrays"]

FORMATS = ("mat", "json", "npz")


def system_arrays(design: Design) -> dict[str, dict[str, np.ndarray | float]]:
    """name -> {"A", "B", "C", "D", "Ts"} of every system of ``to_control(design)``."""
    out = {}
    for name, system in to_control(design).items():
        dt = system.dt if isinstance(system.dt, (int, float)) and system.dt else 0.0
        out[name] = {"A": np.asarray(system.A), "B": np.asarray(system.B),
                     "C": np.asarray(system.C), "D": np.asarray(system.D), "Ts": float(dt)}
    return out


def export_systems(design: Design, path: Path, fmt: str | None = None) -> Path:
    """Write the design's systems (:func:`feeddrive.to_control`'s, as state-space matrices) to a
    file for MATLAB or other tools.

    Parameters
    ----------
    design : Design
        The design.
    path : Path
        The file written.
    fmt : {"mat", "json", "npz"}, optional
        The format; default: the file's suffix.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    DesignError
        For an unknown format.
    """
    import scipy.io

    path = Path(path)
    fmt = fmt or path.suffix.lstrip(".")
    if fmt not in FORMATS:
        raise DesignError("format", f"expected one of {', '.join(FORMATS)}, got {fmt!r}")
    arrays = system_arrays(design)
    path.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "mat":
        scipy.io.savemat(path, {**arrays, "description": np.array(
            [f"{k}: {v}" for k, v in {**SYSTEMS, **OPTIONAL_SYSTEMS}.items() if k in arrays],
            dtype=object)}, oned_as="column")
    elif fmt == "npz":
        np.savez(path, **{f"{name}_{key}": value for name, mats in arrays.items()
                          for key, value in mats.items()})
    else:
        text = {name: {k: (np.asarray(v).tolist() if k != "Ts" else v) for k, v in mats.items()}
                | {"description": {**SYSTEMS, **OPTIONAL_SYSTEMS}[name]}
                for name, mats in arrays.items()}
        path.write_text(json.dumps({"design": design.name, "systems": text}, indent=1),
                        encoding="utf-8")
    return path
