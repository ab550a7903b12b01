#!/usr/bin/env python3
"""Regenerates VALIDATION.md's database part from a `freepitch validate` run of the full UIUC database.

  cargo run --release -- validate data/uiuc --out results/validate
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


def lofo_line(cal):
    """The shipped leave-one-family-out figures: the first line of figures after the one that
    introduces them in assets/calibration.toml."""
    marker = "Leave-one-family-out (candidate, feature and law chosen without the family"
    i = next(k for k, l in enumerate(cal) if l.startswith(marker))
    return next(l.strip() for l in cal[i:] if l.strip().startswith("median CT RMS"))


def lofo_goals(cal):
    """A paragraph saying which figures decide the goals (the report's goal table is the fit on
    all families)."""
    return (
        "The goals of issue 17 are stated leave-one-family-out; the goal table's column below is the "
        "default fitted on all families. Leave-one-family-out (the last section, what decides the "
        "goals): " + lofo_line(cal)
    )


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
        "Every J sweep and static test of the UIUC Propeller Database in `data/uiuc/` (104 blades,",
        "19 families; Brandt, Deters, Ananda, Dantsker & Selig, Vols 1–3) predicted by `freepitch validate`",
        "with the fixed blade at the measured rpm and J and the **default section model** (what a blade",
        "without airfoil data gets). The sections below up to \"Two blades by hand\" are generated",
        "(`scripts/validation_md.py`); `tests/validate_cli.rs` fails when the code no longer gives them.",
        "",
        lofo_goals(cal),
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
        "The default's section and its five global corrections were chosen on this database, then its drag",
        "factor's law in the blade's largest chord ratio (scripts/calibrate_chord_drag.py). To say how the",
        "model does on a propeller family it has never seen, each family is predicted by the candidate the",
        "same selection picks without that family. The first block is the selection without the law; the",
        "second is what ships: the corrections (the best five of the first block's selection, each with its",
        "own law), the feature and the law all chosen without the family, each held-out blade run with",
        "its predicted factor. Its last line quotes the same with the corrections held at the choice on",
        "all families, as 6996a87 did, which let the held-out family into its own prediction:",
        "",
        "```",
        *cal,
        "```",
        "",
        "Before, on the same database:",
        "- the default of 6996a87 (the same constants, the leave-one-family-out with the five",
        "  corrections held at the all-family choice): leave-one-family-out median CT RMS 8.83 %,",
        "  median abs(Δη_max) 0.0284, worst family mit 26.5 %, median abs(ΔJ(CT = 0)) 0.0314.",
        "- the default of d803c0b (the five corrections, one drag factor 2.25 for every blade): fitted on",
        "  all, median CT RMS 8.8 % of CT_max, median abs(Δη_max) 0.034, worst family mit 26.5 %, median",
        "  abs(ΔJ(CT = 0)) 0.031; leave-one-family-out 9.3 %, 0.0375, apcff 27.8 %, 0.032.",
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
        "The chord law (d803c0b's validation.csv): the signed error of η_max per sweep correlates −0.52",
        "with the blade's largest c/R (−0.46 with c/R at 0.75 R, +0.21 with ln Re): wide blades measured",
        "more efficient than one drag factor predicts, narrow ones less. Each blade's best factor (a grid",
        "1–5) falls with its largest c/R (correlation −0.58 in the logarithm); picked without each family,",
        "the largest c/R was the strongest of eight geometry features in every fold. It is an empirical",
        "law: a reading is that the spanwise (rotational) flow of wide inboard sections keeps their",
        "laminar separation smaller than a 2-D polar says, but nothing here tests that.",
        "",
        "Tried and not kept: the zero-lift offset of a family from its geometry. Each blade's best",
        "zero-lift shift (a grid −6…+3.5°) against the features a geometry file carries (P/D and β at",
        "0.75 R, the pitch distribution p(0.3, 0.5, 0.9 R)/p(0.75 R), c/R at 0.3, 0.75 R and its maximum",
        "and position, taper, chord integral, diameter, Re): the largest correlation is +0.34 (p(0.5 R)/",
        "p(0.75 R)); the best of 1,668 leave-one-family-out linear laws of up to three of them scores 4.13",
        "against 4.19 for one shift for all (the score of calibrate_default.py), within what picking the",
        "best of 1,668 gains by chance. A design angle fitted to β(r) = atan(P/(2πr)) + δ correlates",
        "−0.24 with the best shift (the wrong sign for camber). The nominal pitch of the name (not in a",
        "geometry file) correlates +0.50 but does no better left out. With each blade at its own best",
        "shift (an oracle) the median CT RMS would be 4.0 % and the worst family mit 17.5 %: the camber",
        "nobody published is the remaining error, and the geometry does not carry it.",
        "",
        "The worst families (scripts/diagnose_families.py, the default above; the model unchanged, the",
        "family's data altered to see what it would take). Five of them err by a zero-lift offset at",
        "every J, of either sign, which one section for all cannot follow: the family's median CT RMS",
        "with every β of its geometry shifted falls from 24.3 to 8.2 % for apcff (−3°; apcff_9x4's",
        "geometry has P/D 0.658 at 0.75 R against 0.444 in its name, and its measured J₀ is 0.575),",
        "23.0 to 7.5 % for apcsf (+3°), 18.8 to 6.6 % for da4022 (−2°), 15.9 to 9.3 % for mae (+2°)",
        "and 14.4 to 10.7 % for pl (+2°). mit is different: its thrust is short by a factor at every J",
        "(predicted/measured CT at J < 0.4 J₀ 0.59 and 0.64, the two lowest of 102 blades, whose median",
        "is 1.02 and 5th–95th percentile 0.84–1.29), its zero-thrust J off by 0.046 in the median; no",
        "β shift brings it below 18.5 %, while its chords times 1.75 bring it to 7.4 % (4 blades:",
        "9.2 %). The other families' blades at Re(0.75 R) < 25,000 are predicted at 0.93–1.39 of their",
        "low-J thrust, so this is not a low-Reynolds loss the model misses; mit's geometry file (or blade",
        "count) and its measured thrust do not agree under any section this model can represent.",
        "",
    ]
    with open(os.path.join(ROOT, "VALIDATION.md"), "w") as f:
        f.write("\n".join(out) + "\n" + kept)


if __name__ == "__main__":
    main()
