#!/usr/bin/env python3
"""Fits the default section's drag factor to the blade's geometry, jointly with the other corrections,
with leave-one-family-out errors.

With one drag factor for every blade (assets/calibration.toml's cd_scale) the predicted peak
efficiency is too low on wide blades and too high on narrow ones: the per-sweep error of eta_max
correlates -0.52 with the blade's largest chord ratio c/R. For a set of training families, this script
1. takes the best JOINT_CANDIDATES corrections of scripts/calibrate_default.py on those families
   (section, alpha_shift_deg, re_factor, cd2_factor, cl0_re_slope; the law sets the drag factor);
2. for each, runs `freepitch validate --design-template` at a grid of drag factors and takes each
   training blade's best factor (median |d eta_max|/0.03 + median CT RMS/0.08 over its sweeps);
3. picks among the geometry features below the one whose correlation with ln(best factor) is
   largest on the training blades and fits ln(factor) = a + b x on them;
4. runs every training blade on its own (a one-blade copy of the data folder) with the factor its
   law gives, scores the candidate with calibrate_default.py's score, and keeps the best candidate.
Leave-one-family-out: for each family F, steps 1-4 on the other families, then F's blades run with
the candidate and law chosen without F (so no number fitted on F reaches F's prediction). On every
family: the feature chosen must be the largest chord ratio (what design::sections::Calibration
implements); the candidate and law are written into assets/calibration.toml with the held-out
errors as comments.

Run from the repository root after `cargo build --release`, after scripts/calibrate_default.py:
  python3 scripts/calibrate_chord_drag.py data/uiuc
Its runs are kept in results/calibration/chord/.
"""

import csv
import math
import os
import re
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
# Candidates of calibrate_default.py (the best on the training families) re-chosen with the law.
JOINT_CANDIDATES = 5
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


class Fitter:
    """The runs a joint choice needs, kept and shared between folds."""

    def __init__(self, data, sections):
        self.data, self.sections, self.grids = data, sections, {}
        os.makedirs(os.path.join(WORK, "held"), exist_ok=True)
        with open(os.path.join(data, "PROPS.tsv")) as f:
            lines = f.readlines()
        self.header = lines[0]
        self.rows = {l.split("\t")[0]: l for l in lines[1:] if l.strip()}

    def entry(self, corr, k):
        name, a, r, c2, b = corr
        return cd.corrected(self.sections[name], a, k, r, c2, b)

    def grid(self, corr):
        """Every sweep at each drag factor of FACTORS, the other corrections `corr`."""
        if corr not in self.grids:
            tag = cd.tag(corr)
            with ThreadPoolExecutor(cd.WORKERS) as pool:
                self.grids[corr] = dict(zip(FACTORS, pool.map(
                    lambda k: validate(self.data, self.entry(corr, k),
                                       os.path.join(WORK, f"{tag}_factor_{k}")), FACTORS)))
        return self.grids[corr]

    def with_law(self, corr, factors):
        """The sweeps of the blades of `factors` (blade -> drag factor), each blade run on its own."""
        def one(job):
            p, k = job
            folder = one_blade_folder(self.data, p, self.header, self.rows[p])
            return validate(folder, self.entry(corr, k),
                            os.path.join(WORK, "held", f"{cd.tag(corr)}_{p}_{k:.4f}"))
        with ThreadPoolExecutor(cd.WORKERS) as pool:
            return [s for sw in pool.map(one, sorted(factors.items())) for s in sw]


def best_factors(grid, blades):
    """Each blade's ln(best factor of FACTORS)."""
    def blade_score(p, k):
        mine = [s for s in grid[k] if s["prop"] == p]
        return cd.median([s["eta"] for s in mine]) / 0.03 + cd.median([s["ct"] for s in mine]) / 0.08
    return {p: math.log(min(FACTORS, key=lambda k: blade_score(p, k))) for p in blades}


def fit_law(blades, feats, best):
    """(feature, a, b, lo, hi): ln(factor) = a + b x, x held to the training range [lo, hi]."""
    k = best_feature(blades, feats, best)
    xs = [feats[p][k] for p in blades]
    a, b = (float(v) for v in fit(xs, [best[p] for p in blades]))
    return k, a, b, min(xs), max(xs)


def law_factor(law, feats, p):
    k, a, b, lo, hi = law
    # Rounded as the shipped constants are (and so that a blade's run is named by its factor).
    return round(math.exp(a + b * min(max(feats[p][k], lo), hi)), 4)


def candidates(results, fams):
    """The best JOINT_CANDIDATES distinct corrections (cd_scale dropped) on families `fams`."""
    out = []
    for key in sorted(results, key=lambda k: cd.score([s for s in results[k] if s["family"] in fams])):
        corr = (key[0], key[1], *key[3:])
        if corr not in out:
            out.append(corr)
        if len(out) == JOINT_CANDIDATES:
            return out
    return out


def joint(fitter, results, fams, blades, family, feats):
    """The candidate and law best on families `fams`: (score, corrections, law)."""
    train = [p for p in blades if family[p] in fams]
    best = None
    for corr in candidates(results, fams):
        law = fit_law(train, feats, best_factors(fitter.grid(corr), train))
        sc = cd.score(fitter.with_law(corr, {p: law_factor(law, feats, p) for p in train}))
        if best is None or sc < best[0]:
            best = (sc, corr, law)
    return best


def corrections_text(corr):
    name, a, r, c2, b = corr
    return f"{name} alpha_shift_deg {a}, re_factor {r}, cd2_factor {c2}, cl0_re_slope {b}"


def held_out_lines(label, held, families):
    m = cd.stats(held)
    fam_ct = {f: cd.median([s["ct"] for s in held if s["family"] == f]) for f in families}
    worst = max(fam_ct, key=fam_ct.get)
    return [f"# {label}:", f"#   median CT RMS {m['ct']:.4f}, median |d eta_max| {m['eta']:.4f}, "
            f"median |dJ0| {m['j0']:.4f}, worst family {worst} {fam_ct[worst]:.4f}."], fam_ct


def main():
    data = sys.argv[1]
    os.makedirs(WORK, exist_ok=True)
    results, sections = cd.all_results(data)
    with open(CAL_PATH, "rb") as f:
        cal = tomllib.load(f)
    fitter = Fitter(data, sections)
    shipped = (cal["section"], cal["alpha_shift_deg"], cal["re_factor"], cal["cd2_factor"],
               cal["cl0_re_slope"])
    first = fitter.grid(shipped)[FACTORS[0]]
    blades = sorted({s["prop"] for s in first})
    family = {s["prop"]: s["family"] for s in first}
    diameter = {p: float(fitter.rows[p].split("\t")[3]) * 0.0254 for p in blades}
    feats = {p: features(data, p, diameter[p]) for p in blades}
    families = sorted(set(family.values()))
    held, held_fixed, chosen = [], [], {}
    for fam in families:
        others = set(families) - {fam}
        _, corr, law = joint(fitter, results, others, blades, family, feats)
        chosen[fam] = (corr, law[0])
        mine = [p for p in blades if family[p] == fam]
        held += fitter.with_law(corr, {p: law_factor(law, feats, p) for p in mine})
        # The earlier procedure, for comparison: corrections held at the all-family choice.
        train = [p for p in blades if family[p] != fam]
        law0 = fit_law(train, feats, best_factors(fitter.grid(shipped), train))
        held_fixed += fitter.with_law(shipped, {p: law_factor(law0, feats, p) for p in mine})
        print(f"{fam}: {corr} {law[0]}", file=sys.stderr)
    _, corr, law = joint(fitter, results, set(families), blades, family, feats)
    key, a, b, lo, hi = law
    if key != "c_over_R_max":
        sys.exit(f"calibrate_chord_drag: on all families the best feature is {key}, "
                 "not c_over_R_max (what design::sections implements)")
    best = best_factors(fitter.grid(corr), blades)
    r = float(np.corrcoef([feats[p][key] for p in blades], [best[p] for p in blades])[0, 1])
    ref_factor = math.exp(a + b * CHORD_RATIO_REF)
    with open(CAL_PATH) as f:
        text = f.read().split("\n" + MARK)[0].rstrip("\n")
    name, al, rf, c2, sl = corr
    for k, v in [("section", f'"{name}"'), ("alpha_shift_deg", repr(al)), ("cd_scale", repr(round(ref_factor, 4))),
                 ("re_factor", repr(rf)), ("cd2_factor", repr(c2)), ("cl0_re_slope", repr(sl))]:
        text = re.sub(rf"^{k} = .*$", f"{k} = {v}", text, flags=re.M)
    picked = sorted({c[1] for c in chosen.values()})
    lines, fam_ct = held_out_lines(
        "Leave-one-family-out (candidate, feature and law chosen without the family: picked "
        f"{', '.join(picked)};\n# each held-out blade run with its predicted factor)", held, families)
    fixed, _ = held_out_lines("The same with the other corrections held at the all-family choice "
                              "(the procedure before,\n# which let each family into its own prediction)",
                              held_fixed, families)
    out = [
        text,
        f"{MARK} (scripts/calibrate_chord_drag.py), chosen jointly",
        f"# with the other corrections (the best {JOINT_CANDIDATES} of calibrate_default.py, each with its own law,",
        "# by the same score):",
        f"# each blade's best drag factor (median |d eta_max|/0.03 + median CT RMS/0.08 over its sweeps)",
        f"# against its largest c/R: correlation {r:+.2f} over {len(blades)} blades; "
        f"ln(factor) = {a:.4f} {b:+.4f} c/R_max,",
        f"# held for c/R_max outside {lo:.3f}..{hi:.3f}; cd_scale above is the factor at c/R_max {CHORD_RATIO_REF}.",
        *lines, *fixed,
    ]
    out += [f"#   {f}: held-out median CT RMS {fam_ct[f]:.4f}, median |d eta_max| "
            f"{cd.median([s['eta'] for s in held if s['family'] == f]):.4f}; chosen without it: "
            + corrections_text(chosen[f][0]) for f in families]
    out += [f"cd_chord_slope = {round(b, 4)!r}", f"chord_ratio_ref = {CHORD_RATIO_REF!r}",
            f"chord_ratio_range = [{round(lo, 4)!r}, {round(hi, 4)!r}]"]
    tmp = CAL_PATH + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(out) + "\n")
    os.replace(tmp, CAL_PATH)
    print("\n".join(out[1:]), file=sys.stderr)


if __name__ == "__main__":
    main()
