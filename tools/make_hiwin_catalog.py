"""Write the HIWIN ball screws of the shipped catalogue from a maker-data file.

    python tools/make_hiwin_catalog.py ../shared/data/hiwin_ballscrews.toml > part.toml

Every ground nut of the data file that has a rigidity is written as a ``[[screw]]`` entry
(the rolled nuts of HIWIN's Table 4.4 give no rigidity, so they are left out): its nominal
diameter, lead, ball, root and (where given) pitch-circle diameter, C_a, C_0a and nut
rigidity, each entry citing the table, page and row it was read from. Double nuts (FDC, FDI),
whose rigidity the tables state at a preload of 10 % of C_dyn, carry that preload and the
rule ``hiwin-preloaded``; single nuts (FSC, FSI, FSV, FST), stated at a load of 30 % of C_dyn
without preload, the rule ``hiwin-single`` (docs/design-file.md, "Screw catalogue"). A
designation listed with several ball sizes is named with its ball diameter.
"""

from __future__ import annotations

import collections
import sys
import tomllib


def entries(rows: list[dict]) -> list[str]:
    names = collections.Counter(r["designation"] for r in rows)
    out = []
    for r in rows:
        if "nut_stiffness_n_per_um" not in r or "ball_diameter_mm" not in r:
            continue
        name = r["designation"]
        if names[name] > 1:
            name = f"{name} ball {r['ball_diameter_mm']:g}"
        double = r["series"].startswith(("HIWIN FDC", "HIWIN FDI"))
        lines = [f"[[screw]]  # {r['source_document']}; {r['source_where']}; row: "
                 f"{r['quote']}",
                 f'model = "{name}"',
                 'maker = "HIWIN"',
                 f'diameter = "{r["diameter_mm"]:g} mm"',
                 f'lead = "{r["lead_mm"]:g} mm"',
                 f'ball_diameter = "{r["ball_diameter_mm"]:g} mm"']
        if "root_diameter_mm" in r:
            lines.append(f'root_diameter = "{r["root_diameter_mm"]:g} mm"')
        if "pcd_mm" in r:
            lines.append(f'pitch_circle_diameter = "{r["pcd_mm"]:g} mm"')
        lines.append(f'dynamic_load_rating = "{r["dynamic_load_rating_n"]:g} N"')
        if "static_load_rating_n" in r:
            lines.append(f'static_load_rating = "{r["static_load_rating_n"]:g} N"')
        else:
            lines.append(f"# static_load_rating left out: {r.get('note', 'not given')}")
        lines.append(f'nut_stiffness = "{r["nut_stiffness_n_per_um"]:g} N/um"'
                     f"  # {r['nut_stiffness_condition']}")
        if double:
            lines += [f'preload = "{0.1 * r["dynamic_load_rating_n"]:g} N"'
                      "  # the preload the rigidity is stated at",
                      'nut_stiffness_rule = "hiwin-preloaded"']
        else:
            lines.append('nut_stiffness_rule = "hiwin-single"')
        lines.append("scale_stiffness_with_diameter = false")
        out.append("\n".join(lines))
    return out


if __name__ == "__main__":
    with open(sys.argv[1], "rb") as f:
        rows = tomllib.load(f)["screw"]
    print("\n\n".join(entries(rows)))
