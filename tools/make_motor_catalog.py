"""Write the shipped catalogue's motors of makers other than Yaskawa from a maker-data file.

    python tools/make_motor_catalog.py ../shared/data/servo_motors.toml > part.toml

Every entry of the data file marked ``usable`` (it carries inertia and torque constant) is
written as a ``[[motor]]`` entry with its maker, citing the document, table, page and column it
was read from. The values are converted to feeddrive's meaning (docs/design-file.md, "Motor
catalogue"), each conversion stated in the value's comment:

- ``inertia`` (without brake), ``rated_torque``, ``peak_torque``, ``max_speed``: as printed;
- ``torque_constant``: per A rms. The data file already gives it so (Mitsubishi's kgf·cm/Arms
  times 0.0980665, Rexroth MHD's crest-value K_m times sqrt 2); TECO's page does not say rms or
  peak, and it is taken per A rms, as the page's own rated torque over rated current agrees with
  (per A peak they would differ by sqrt 2);
- ``resistance``: per phase. A phase value is kept, a line-line (terminal) value is halved (star
  winding); TECO's page does not say which, and it is left out;
- ``back_emf_constant``: feeddrive's DC-equivalent K_emf in V s/rad (K_emf = K_t for a lossless
  winding), which for a three-phase motor with K_t per A rms is sqrt 3 times the line-line rms
  voltage constant; TECO's page does not say line or phase, rms or peak, and it is left out.
"""

from __future__ import annotations

import math
import sys
import tomllib

#: each source's document (the data file's header, [Sn]) and how it prints its winding
SOURCES = {
    "[S1]": ("Mitsubishi Electric, MELDAS AC servo HC series servomotor specifications, "
             "Chapter 2 Specifications", "phase", "line-line rms"),
    "[S3]": ("TECO, JSDEP Series User Manual", None, None),
    "[S4]": ("Bosch Rexroth, MHD Synchronous Motors Project Planning Manual", "line-line",
             "line-line rms"),
    "[S5]": ("Rexroth (Indramat), MHP Synchronous Motors (POWERDRIVE) project planning manual",
             "line-line", "line-line rms"),
    "[S6]": ("Siemens, SINAMICS S120 1FT7 Synchronous Motors Configuration Manual",
             "phase", "line-line rms"),
}
#: where each source's per-A-rms torque constant comes from
TORQUE_CONSTANT = {
    "[S1]": "per A rms: printed kgf*cm/Arms x 0.0980665",
    "[S3]": "printed KT; the page does not say rms or peak: taken per A rms",
    "[S4]": "per A rms: printed crest-value Km 0.42 N*m/A x sqrt 2 (the page's footnote 1)",
    "[S5]": "per A rms: printed KmE (the page's currents are rms)",
    "[S6]": "per A rms: printed kT (100 K)",
}
#: the keys written as printed
AS_PRINTED = ("inertia", "torque_constant", "rated_torque", "peak_torque", "max_speed")
#: a line-line resistance of a star winding is two phases in series
LINE_TO_PHASE = 0.5
#: V/(1000 rpm) in V s/rad
PER_KRPM = 60.0 / (2.0 * math.pi * 1000.0)


def _number(text: str) -> float:
    return float(text.split()[0])


def _winding(row: dict, tag: str) -> list[str]:
    _, resistance, emf = SOURCES[tag]
    lines = []
    if resistance == "phase":
        lines.append(f'resistance = "{row["resistance"]}"  # per phase, as printed')
    elif resistance == "line-line":
        r = _number(row["resistance"]) * LINE_TO_PHASE
        lines.append(f'resistance = "{r:.6g} ohm"  # per phase: printed {row["resistance"]} '
                     "line-line x 0.5 (star)")
    else:
        lines.append("# resistance left out: the page does not say phase or line-line")
    if emf == "line-line rms":
        k = _number(row["back_emf_constant"]) * math.sqrt(3.0) * PER_KRPM
        lines.append(f'back_emf_constant = "{k:.7g} V*s/rad"  # sqrt 3 x printed '
                     f'{row["back_emf_constant"]} line-line rms')
    else:
        lines.append("# back_emf_constant left out: the page does not say line or phase, "
                     "rms or peak")
    return lines


def entry(row: dict) -> str:
    """One ``[[motor]]`` entry of the shipped catalogue from a usable row of the data file."""
    tag = row["source"].split()[0]
    document = SOURCES[tag][0]
    lines = [f"[[motor]]  # {document}; {row['source'][len(tag):].strip()}",
             f'model = "{row["model"]}"',
             f'maker = "{row["maker"]}"']
    for key in AS_PRINTED:
        note = f"  # {TORQUE_CONSTANT[tag]}" if key == "torque_constant" else ""
        lines.append(f'{key} = "{row[key]}"{note}')
    return "\n".join(lines + _winding(row, tag))


if __name__ == "__main__":
    with open(sys.argv[1], "rb") as f:
        rows = [r for r in tomllib.load(f)["motor"] if r.get("usable")]
    print("\n\n".join(entry(r) for r in rows))
