#!/usr/bin/env python3
"""Can anything a user has say a blade's zero-lift offset? (issue 17's largest error)

scripts/diagnose_families.py finds that the families the default section predicts worst each carry a
zero-lift offset of 2-3 deg, of either sign. This screen asks whether a law could supply it:

1. `freepitch validate` on copies of the whole database with every blade's beta shifted by
   SHIFTS deg (a beta shift moves the section's zero-lift angle by the same amount for the fixed
   blade); each sweep's CT RMS over CT_max as a function of the shift.
2. Each blade's best shift (the median over its sweeps, on the grid); its correlation with nine
   geometry features a UIUC user has (the name's pitch over diameter, the geometry's pitch at
   0.75 R, largest c/R, c/R at 0.75 R, diameter, beta at 0.75 R, where the chord is largest, tip
   taper, twist).
3. Leave-one-family-out: for each feature, a straight-line law fitted to the other families'
   blades predicts the held-out family's shifts; each sweep's CT RMS is read off its shift curve
   (linear interpolation). Medians over all sweeps and the worst family's median, against no shift
   and against the oracles (each family's own median shift; each blade's own best shift).
4. The same with the shift taken from the blade's own static test (the one measurement a user
   with a thrust stand has), in full and halved.
5. The shift fitted to one measured J sweep of the blade (its lowest rpm), scored on its other
   sweeps (a user who has measured the propeller once).

The corrections of assets/calibration.toml stay as shipped (chosen on all families), so "no shift"
is the all-families figure (8.8 %), not the honest leave-one-family-out one (9.4 %): a law would
have to beat the former to be worth an honest refit.

Run from the repository root after `cargo build --release`:
  python3 scripts/offset_features.py data/uiuc
Its runs are kept in results/offset-features/ (nine validates, about a second on 2 cores).
"""

import collections
import csv
import math
import os
import re
import shutil
import subprocess
import sys

import numpy as np

from diagnose_families import altered_geometry

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(ROOT, "target", "release", "freepitch")
WORK = os.path.join(ROOT, "results", "offset-features")
SHIFTS = [-4.0, -3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0, 4.0]


def num(x):
    return float(x) if x not in ("", "nan") else math.nan


def shifted_copy(data, s):
    """The database with every blade's beta plus `s` deg (perf files linked, not copied)."""
    d = os.path.join(WORK, f"data{s:+.0f}")
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(os.path.join(d, "geom"))
    shutil.copy(os.path.join(data, "PROPS.tsv"), d)
    os.symlink(os.path.abspath(os.path.join(data, "perf")), os.path.join(d, "perf"))
    for n in os.listdir(os.path.join(data, "geom")):
        altered_geometry(os.path.join(data, "geom", n), os.path.join(d, "geom", n), dbeta=s)
    return d


def validate(data, s):
    """validation.csv by file, and static_validation.csv rows, of the copy shifted by `s`."""
    out = os.path.join(WORK, f"out{s:+.0f}")
    subprocess.run([BIN, "validate", shifted_copy(data, s), "--out", out, "--quiet"], check=True,
                   stderr=subprocess.DEVNULL)
    with open(os.path.join(out, "validation.csv")) as f:
        sweeps = {r["file"]: r for r in csv.DictReader(f)}
    with open(os.path.join(out, "static_validation.csv")) as f:
        static = list(csv.DictReader(f))
    return sweeps, static


def features(data, name, props):
    x, c, beta = np.loadtxt(os.path.join(data, "geom", f"{name}_geom.txt"), skiprows=1).T
    b75 = float(np.interp(0.75, x, beta))
    return {
        "P/D (name)": float(props["pitch_in"]) / float(props["diameter_in"]),
        "P/D (beta at 0.75R)": math.pi * 0.75 * math.tan(math.radians(b75)),
        "largest c/R": float(c.max()),
        "c/R at 0.75R": float(np.interp(0.75, x, c)),
        "diameter": float(props["diameter_in"]),
        "beta at 0.75R": b75,
        "r/R of largest chord": float(x[np.argmax(c)]),
        "tip taper": float(np.interp(0.95, x, c) / c.max()),
        "twist 0.3R-0.9R": float(np.interp(0.3, x, beta) - np.interp(0.9, x, beta)),
    }


def main():
    data = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "..", "shared", "data", "uiuc")
    os.makedirs(WORK, exist_ok=True)
    runs = {s: validate(data, s) for s in SHIFTS}
    base = runs[0.0][0]
    files = [k for k in base if math.isfinite(num(base[k]["CT_rms_over_max"]))]
    curve = {k: np.array([num(runs[s][0][k]["CT_rms_over_max"]) for s in SHIFTS]) for k in files}
    blade = {k: base[k]["prop"] for k in files}
    family = {k: base[k]["family"] for k in files}
    with open(os.path.join(data, "PROPS.tsv")) as f:
        props = {r["name"]: r for r in csv.DictReader(f, delimiter="\t")}
    sweeps_of = collections.defaultdict(list)
    for k in files:
        sweeps_of[blade[k]].append(k)
    best, feats, fam_of = {}, {}, {}
    for b, ks in sweeps_of.items():
        med = np.nanmedian(np.array([curve[k] for k in ks]), axis=0)
        best[b] = SHIFTS[int(np.nanargmin(med))]
        feats[b] = features(data, b, props[b])
        fam_of[b] = props[b]["family"]
    families = sorted(set(fam_of.values()))

    def score(shift_of):
        """Median CT RMS over all sweeps and the worst family's median, each sweep at its shift."""
        at = {k: float(np.interp(np.clip(shift_of[blade[k]], SHIFTS[0], SHIFTS[-1]), SHIFTS, curve[k]))
              for k in files}
        fam = {F: float(np.median([v for k, v in at.items() if family[k] == F])) for F in families}
        worst = max(fam, key=fam.get)
        return f"median CT RMS {np.median(list(at.values())):.4f}, worst family {worst} {fam[worst]:.4f}"

    print(f"{len(files)} sweeps, {len(best)} blades, beta shifts {SHIFTS[0]:+.0f}..{SHIFTS[-1]:+.0f} deg")
    print("1. Each family's median best shift [deg]:")
    print("   " + ", ".join(f"{F} {np.median([best[b] for b in best if fam_of[b] == F]):+.1f}" for F in families))
    names = list(next(iter(feats.values())))
    ys = np.array([best[b] for b in best])
    print("2. Correlation of a blade's best shift with its geometry:")
    for n in names:
        xs = np.array([feats[b][n] for b in best])
        print(f"   {n:22s} r = {np.corrcoef(xs, ys)[0, 1]:+.3f}")
    print("3. Leave-one-family-out, each sweep at its predicted shift:")
    print(f"   no shift:                       {score({b: 0.0 for b in best})}")
    for n in names:
        pred = {}
        for F in families:
            train = [b for b in best if fam_of[b] != F]
            X = np.array([[1.0, feats[b][n]] for b in train])
            a, k = np.linalg.lstsq(X, np.array([best[b] for b in train]), rcond=None)[0]
            pred.update({b: a + k * feats[b][n] for b in best if fam_of[b] == F})
        print(f"   law in {n:22s}  {score(pred)}")
    fam_best = {F: float(np.median([best[b] for b in best if fam_of[b] == F])) for F in families}
    print(f"   oracle, each family's median:   {score({b: fam_best[fam_of[b]] for b in best})}")
    print(f"   oracle, each blade's own best:  {score(best)}")
    # Leave-one-blade-out within a family: the family's other blades' median best shift (a section
    # per product line, fitted on the line's other blades); a family of one blade gets no shift.
    lobo = {}
    for b in best:
        others = [best[o] for o in best if fam_of[o] == fam_of[b] and o != b]
        lobo[b] = float(np.median(others)) if others else 0.0
    print(f"   each family's median, fitted without the blade: {score(lobo)}")
    static = collections.defaultdict(lambda: collections.defaultdict(list))
    for s in SHIFTS:
        for r in runs[s][1]:
            static[re.sub(r"_\d+b_static.*", "", r["file"])][s].append(num(r["CT_rms_over_max"]))
    fine = np.linspace(SHIFTS[0], SHIFTS[-1], 81)
    anchor = {}
    for b, by_shift in static.items():
        med = np.array([np.nanmedian(by_shift[s]) for s in SHIFTS])
        if np.all(np.isfinite(med)):
            anchor[b] = float(fine[np.argmin(np.interp(fine, SHIFTS, med))])
    print(f"4. The shift that fits the blade's own static test ({len(anchor)} blades have one):")
    for f in (1.0, 0.5):
        print(f"   {f:.1f} x that shift:                {score({b: f * anchor.get(b, 0.0) for b in best})}")
    # 5. One measured J sweep per blade (its lowest rpm) gives the shift; its other sweeps are scored.
    first = {b: min(ks, key=lambda k: int(base[k]["rpm"])) for b, ks in sweeps_of.items() if len(ks) > 1}
    fit = {b: float(fine[np.argmin(np.interp(fine, SHIFTS, curve[k]))]) for b, k in first.items()}
    rest = [k for k in files if blade[k] in first and k != first[blade[k]]]
    for label, shift_of in (("no shift", {b: 0.0 for b in fit}), ("fitted", fit)):
        at = {k: float(np.interp(shift_of[blade[k]], SHIFTS, curve[k])) for k in rest}
        fam = {F: float(np.median([v for k, v in at.items() if family[k] == F]))
               for F in families if any(family[k] == F for k in at)}
        worst = max(fam, key=fam.get)
        print(f"5. {label:8s} on the {len(rest)} other sweeps of the {len(fit)} blades with two or more, the shift "
              f"fitted to the lowest-rpm one: median CT RMS {np.median(list(at.values())):.4f}, worst family "
              f"{worst} {fam[worst]:.4f}")


if __name__ == "__main__":
    main()
