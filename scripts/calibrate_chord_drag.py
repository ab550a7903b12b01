#!/usr/bin/env python3
"""Fits the default section's drag factor to the blade's geometry, with leave-one-family-out errors.

With one drag factor for every blade (assets/calibration.toml's cd_scale) the predicted peak
efficiency is too low on wide blades and too high on narrow ones: the per-sweep error of eta_max
correlates -0.52 with the blade's largest chord ratio c/R. This script
1. runs `freepitch validate --design-template` with the calibrated default at a grid of drag
   factors (the other corrections as in assets/calibration.toml);
2. takes each blade's best factor (median |d eta_max|/0.03 + median CT RMS/0.08 over its sweeps);
3. leave-one-family-out: for each family F, picks among the geometry features below the one whose
   correlation with ln(best factor) is largest on the other families, fits ln(factor) = a + b x on
   them, and predicts F's blades with it: each held-out blade is run on its own (a one-blade copy of
   the data folder) with its predicted factor, so the held-out errors are what freepitch gives;
4. fits the law on every family; the feature chosen there must be the largest chord ratio (what
   design::sections::Calibration implements), and writes the law into assets/calibration.toml
   (cd_chord_slope, chord_ratio_ref, chord_ratio_range) with the held-out errors as comments.

Run from the repository root after `cargo build --release`, after scripts/calibrate_default.py:
  python3 scripts/calibrate_chord_drag.py ../shared/data/uiuc
Its runs are kept in results/calibration/chord/.
"""

import csv
import math
import os
import re
import shutil
import subprocess
import sys
import tomllib
from concurrent.futures import ThreadPoolExecutor

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import calibrate_default as cd  # noqa: E402

ROOT = cd.ROOT
WORK = os.path.join(cd.WORK, "chord")
FACTORS = [1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 2.75, 3.0, 3.5, 4.0, 5.0]
# The largest c/R at which the factor is calibration.toml's cd_scale.
CHORD_RATIO_REF = 0.2
CAL_PATH = os.path.join(ROOT, "assets", "calibration.toml")
MARK = "# Drag factor against the blade's largest chord ratio"


def geometry(data, prop):
    with open(os.path.join(data, "geom", f"{prop}_geom.txt")) as f:
        rows = [l.split() for l in f.read().splitlines()[1:] if l.strip()]
    a = np.array([[float(x) for x in r] for r in rows])
    return a[:, 0], a[:, 1], a[:, 2]


def features(data, prop, diameter_m):
    """Candidates a geometry file carries (no family, no name)."""
    x, c, b = geometry(data, prop)
    pitch = lambda xx: math.pi * xx * math.tan(math.radians(float(np.interp(xx, x, b))))
    return {
        "c_over_R_max": float(c.max()),
        "c_over_R_075": float(np.interp(0.75, x, c)),
        "c_over_R_030": float(np.interp(0.30, x, c)),
        "mean_c_over_R": float(np.trapezoid(c, x) / (x[-1] - x[0])),
        "r_of_max_chord": float(x[c.argmax()]),
        "P_over_D_075": pitch(0.75),
        "pitch_050_over_075": pitch(0.5) / pitch(0.75),
        "ln_diameter": math.log(diameter_m),
    }


def sweeps_of(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    out = []
    for r in rows:
        num = lambda k: float(r[k]) if r[k] not in ("nan", "") else math.nan
        out.append({
            "file": r["file"], "prop": r["prop"], "family": r["family"],
            "ct": num("CT_rms_over_max"),
            "eta": abs(num("eta_max_predicted") - num("eta_max_measured")),
            "j0": abs(num("J_zero_thrust_predicted") - num("J_zero_thrust_measured")),
        })
    return out


def validate(data, tmpl_entry, out):
    if not os.path.exists(os.path.join(out, "validation.csv")):
        with open(out + ".toml", "w") as f:
            f.write(cd.template(tmpl_entry))
        subprocess.run([cd.BIN, "validate", data, "--design-template", out + ".toml", "--out", out,
                        "--quiet"], check=True, stderr=subprocess.DEVNULL)
    return sweeps_of(os.path.join(out, "validation.csv"))


def one_blade_folder(data, prop, props_header, props_row):
    """A copy of the data folder holding one blade (links to its files)."""
    d = os.path.join(WORK, "blades", prop)
    if os.path.isdir(d):
        return d
    os.makedirs(os.path.join(d, "geom"))
    os.makedirs(os.path.join(d, "perf"))
    with open(os.path.join(d, "PROPS.tsv"), "w") as f:
        f.write(props_header + props_row)
    g = f"{prop}_geom.txt"
    os.symlink(os.path.abspath(os.path.join(data, "geom", g)), os.path.join(d, "geom", g))
    pat = re.compile(re.escape(prop) + r"_\d+b_")
    for n in os.listdir(os.path.join(data, "perf")):
        if pat.match(n):
            os.symlink(os.path.abspath(os.path.join(data, "perf", n)), os.path.join(d, "perf", n))
    return d


def fit(xs, ys):
    A = np.array([[1.0, x] for x in xs])
    return np.linalg.lstsq(A, np.array(ys), rcond=None)[0]


def best_feature(blades, feats, best):
    def corr(k):
        return abs(np.corrcoef([feats[p][k] for p in blades], [best[p] for p in blades])[0, 1])
    return max(feats[blades[0]], key=corr)


def main():
    data = sys.argv[1]
    os.makedirs(WORK, exist_ok=True)
    with open(os.path.join(ROOT, "assets", "sections.toml"), "rb") as f:
        sections = tomllib.load(f)
    with open(CAL_PATH, "rb") as f:
        cal = tomllib.load(f)
    base = sections[cal["section"]]
    entry = lambda k: cd.corrected(base, cal["alpha_shift_deg"], k, cal["re_factor"],
                                   cal["cd2_factor"], cal["cl0_re_slope"])
    with ThreadPoolExecutor(cd.WORKERS) as pool:
        grid = dict(zip(FACTORS, pool.map(
            lambda k: validate(data, entry(k), os.path.join(WORK, f"factor_{k}")), FACTORS)))
    with open(os.path.join(data, "PROPS.tsv")) as f:
        lines = f.readlines()
    header, rows = lines[0], {l.split("\t")[0]: l for l in lines[1:] if l.strip()}
    blades = sorted({s["prop"] for s in grid[FACTORS[0]]})
    family = {s["prop"]: s["family"] for s in grid[FACTORS[0]]}
    diameter = {p: float(rows[p].split("\t")[3]) * 0.0254 for p in blades}
    feats = {p: features(data, p, diameter[p]) for p in blades}

    def blade_score(p, k):
        mine = [s for s in grid[k] if s["prop"] == p]
        return cd.median([s["eta"] for s in mine]) / 0.03 + cd.median([s["ct"] for s in mine]) / 0.08

    best = {p: math.log(min(FACTORS, key=lambda k: blade_score(p, k))) for p in blades}
    families = sorted(set(family.values()))
    held, picked, predicted = [], {}, {}
    for fam in families:
        train = [p for p in blades if family[p] != fam]
        k = best_feature(train, feats, best)
        a, b = fit([feats[p][k] for p in train], [best[p] for p in train])
        lo, hi = min(feats[p][k] for p in train), max(feats[p][k] for p in train)
        picked[fam] = k
        for p in blades:
            if family[p] == fam:
                x = min(max(feats[p][k], lo), hi)
                predicted[p] = math.exp(a + b * x)
    jobs = [(p, predicted[p]) for p in blades]

    def run_blade(job):
        p, k = job
        folder = one_blade_folder(data, p, header, rows[p])
        return validate(folder, entry(k), os.path.join(WORK, "held", f"{p}_{k:.4f}"))

    os.makedirs(os.path.join(WORK, "held"), exist_ok=True)
    with ThreadPoolExecutor(cd.WORKERS) as pool:
        for sw in pool.map(run_blade, jobs):
            held += sw
    m = cd.stats(held)
    fam_ct = {f: cd.median([s["ct"] for s in held if s["family"] == f]) for f in families}
    worst = max(fam_ct, key=fam_ct.get)
    key = best_feature(blades, feats, best)
    if key != "c_over_R_max":
        sys.exit(f"calibrate_chord_drag: on all families the best feature is {key}, "
                 "not c_over_R_max (what design::sections implements)")
    xs = [feats[p][key] for p in blades]
    a, b = (float(v) for v in fit(xs, [best[p] for p in blades]))
    ref_factor = math.exp(a + b * CHORD_RATIO_REF)
    r = float(np.corrcoef(xs, [best[p] for p in blades])[0, 1])
    with open(CAL_PATH) as f:
        text = f.read().split("\n" + MARK)[0].rstrip("\n")
    text = re.sub(r"cd_scale = .*", f"cd_scale = {round(ref_factor, 4)!r}", text)
    chosen = sorted(set(picked.values()))
    out = [
        text,
        f"{MARK} (scripts/calibrate_chord_drag.py): each blade's best drag factor",
        f"# (median |d eta_max|/0.03 + median CT RMS/0.08 over its sweeps) against its largest c/R:",
        f"# correlation {r:+.2f} over {len(blades)} blades; ln(factor) = {a:.4f} {b:+.4f} c/R_max,",
        f"# held for c/R_max outside {min(xs):.3f}..{max(xs):.3f}; cd_scale above is the factor at c/R_max {CHORD_RATIO_REF}.",
        f"# Leave-one-family-out (feature picked and law fitted without the family: picked {', '.join(chosen)}),",
        f"# each held-out blade run with its predicted factor: median CT RMS {m['ct']:.4f}, "
        f"median |d eta_max| {m['eta']:.4f},",
        f"# median |dJ0| {m['j0']:.4f}, worst family {worst} {fam_ct[worst]:.4f}.",
    ]
    out += [f"#   {f}: held-out median CT RMS {fam_ct[f]:.4f}, median |d eta_max| "
            f"{cd.median([s['eta'] for s in held if s['family'] == f]):.4f}" for f in families]
    out += [f"cd_chord_slope = {round(b, 4)!r}", f"chord_ratio_ref = {CHORD_RATIO_REF!r}",
            f"chord_ratio_range = [{round(float(min(xs)), 4)!r}, {round(float(max(xs)), 4)!r}]"]
    tmp = CAL_PATH + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(out) + "\n")
    os.replace(tmp, CAL_PATH)
    print("\n".join(out[1:]), file=sys.stderr)


if __name__ == "__main__":
    main()
