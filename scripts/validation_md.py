#!/usr/bin/env python3
"""Regenerates VALIDATION.md's database part from a `freepitch validate` run of the full UIUC database.

  cargo run --release -- validate ../shared/data/uiuc --out results/validate
  cargo run --release -- report results/validate --png
  python3 scripts/validation_md.py results/validate

Replaces everything above the line `## Two blades by hand` with the run's report.md (figures section
pointing at docs/validation/, where the run's PNGs are copied) and the leave-one-family-out table of
assets/calibration.toml; the hand-checked sections below that line are kept.
"""

import os
import shutil
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
KEEP = "## Two blades by hand"
FIGURES = ["ct_predicted_vs_measured", "cp_predicted_vs_measured", "error_vs_re"]


def main():
    run = sys.argv[1]
    with open(os.path.join(run, "report.md")) as f:
        report = f.read().split("\n## Figures")[0]
    with open(os.path.join(ROOT, "VALIDATION.md")) as f:
        old = f.read()
    kept = old[old.index(KEEP):]
    with open(os.path.join(ROOT, "assets", "calibration.toml")) as f:
        cal = [l[2:].rstrip() for l in f if l.startswith("# ")]
    figdir = os.path.join(ROOT, "docs", "validation")
    os.makedirs(figdir, exist_ok=True)
    for n in FIGURES:
        shutil.copy(os.path.join(run, n + ".png"), os.path.join(figdir, n + ".png"))
    out = [
        "# Validation against the UIUC wind-tunnel data",
        "",
        "Every J sweep and static test of the UIUC Propeller Database in `../shared/data/uiuc/` (102 blades,",
        "19 families; Brandt, Deters, Ananda, Dantsker & Selig, Vols 1–3) predicted by `freepitch validate`",
        "with the fixed blade at the measured rpm and J and the **default section model** (what a blade",
        "without airfoil data gets). The sections below up to \"Two blades by hand\" are generated",
        "(`scripts/validation_md.py`); `tests/validate_cli.rs` fails when the code no longer gives them.",
        "",
        report.rstrip(),
        "",
        "## Figures",
        "",
    ]
    out += [f"![{n}](docs/validation/{n}.png)" for n in FIGURES]
    out += [
        "",
        "## Leave-one-family-out (scripts/calibrate_default.py, assets/calibration.toml)",
        "",
        "The default's section and its five global corrections were chosen on this database. To say how",
        "the model does on a propeller family it has never seen, each family is predicted by the candidate",
        "the same selection picks without that family:",
        "",
        "```",
        *cal,
        "```",
        "",
        "Before, on the same database:",
        "- the default of dae2c52 (NACA 4406 with three corrections: zero-lift angle shift -0.75 deg, drag",
        "  factor 2, Reynolds factor 2): fitted on all, median CT RMS 9.8 % of CT_max, median abs(Δη_max)",
        "  0.033, worst family apcsf 29.5 %, median abs(ΔJ(CT = 0)) 0.035; leave-one-family-out 10.2 %,",
        "  0.035, apcsf 29.1 %, 0.039.",
        "- Drela's Graupner CAM constants for every blade: median CT RMS 17.8 % of CT_max (p90 55.7 %),",
        "  median abs(Δη_max) 0.038, worst family apcff 49.1 %, median abs(ΔJ(CT = 0)) 0.093.",
        "",
        "Where the error comes from (the dae2c52 default's predictions.csv): it is mostly an offset of a whole",
        "family, not a region of J. The zero-lift angle the measured zero-thrust J implies at 0.75 R",
        "(β − atan(J₀/(0.75π))) spans −5.0° (apcsf) to +1.6° (apcff) between families against −2.3° to",
        "−0.1° predicted: sections nobody published, which one section model cannot follow. Two effects",
        "are shared by the families and are what the two added corrections address: the power at low J",
        "(J < 0.45 J₀, high section lift) sat 10 % of CP_max further above the measurement than at",
        "mid J on average, in 17 of 18 families (hence `cd2_factor`, less lift-dependent drag; 3.4 % with",
        "the default above), and across families",
        "the implied zero-lift angle falls 1.9° per ln(Re) against 1.3° predicted (hence `cl0_re_slope`;",
        "within one blade over its rpm range it falls 0.6° per ln(Re) against 1.0° predicted, so the",
        "slope stands for a difference between families that follows Reynolds number, not for a",
        "Reynolds effect on one blade). The low-J excess grows with the inboard chord ratio c/r",
        "(correlation +0.45 for CP, +0.38 for CT), the opposite of what a rotational stall delay",
        "(Snel; Du & Selig: added lift inboard growing with c/r) would correct, so none is added.",
        "",
    ]
    with open(os.path.join(ROOT, "VALIDATION.md"), "w") as f:
        f.write("\n".join(out) + "\n" + kept)


if __name__ == "__main__":
    main()
