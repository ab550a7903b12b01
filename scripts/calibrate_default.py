#!/usr/bin/env python3
"""Chooses the default section model on the UIUC database, with leave-one-family-out errors.

Candidates: every shipped section of assets/sections.toml (the NeuralFoil fits), each with five global
corrections that stand for what a 2-D polar of a guessed section misses on a real blade (the same for
every blade): a zero-lift angle shift `alpha_shift_deg` (camber/twist not in the guess), a drag factor
`cd_scale` (wind-tunnel turbulence, surface finish, 3-D losses), a Reynolds factor `re_factor`
(an earlier or later laminar-separation transition), a factor `cd2_factor` on the drag bucket's
curvatures alone (the lift-dependent drag: the measured power at low J, where the sections work at
high lift, sits about 10 % of CP_max below the prediction in every family but one) and a slope
`cl0_re_slope` of cl0 per ln(Re) (a Reynolds dependence of the zero-lift angle beyond the 2-D
polars': the zero-thrust J of the database implies it). Each candidate is run through
`freepitch validate --design-template`, and the per-sweep errors of validation.csv are kept.

Score of a candidate on a set of sweeps: median CT RMS / 0.08 + median |d eta_max| / 0.03
+ median |dJ(CT=0)| / 0.05 + the worst family's median CT RMS / 0.20 (each quantity over its goal of
issue 17).

Leave-one-family-out: for each family F, the candidate with the best score on the other families is
chosen and F's sweeps are predicted with it; the errors quoted are those held-out predictions.
The candidate best on all families becomes the default (assets/calibration.toml).

Run (from the repository root, after cargo build --release):
  python3 scripts/calibrate_default.py data/uiuc > /tmp/calibration.toml && mv /tmp/calibration.toml assets/
Progress and the leave-one-family-out table go to stderr; results/calibration/ keeps the runs.
"""

import csv
import itertools
import math
import os
import subprocess
import sys
import tomllib
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(ROOT, "target", "release", "freepitch")
WORK = os.path.join(ROOT, "results", "calibration")
NAMES = ["cl0", "cla", "clmin", "clmax", "cd0", "cd2u", "cd2l", "clcd0"]
SECTIONS_STAGE2 = 3
GRID = {
    "alpha_shift_deg": [-1.0, -0.75, -0.5, 0.0],
    "cd_scale": [1.5, 1.75, 2.0, 2.25, 2.5],
    "re_factor": [1.5, 2.0, 3.0],
    "cd2_factor": [0.25, 0.5, 1.0],
    "cl0_re_slope": [0.0, 0.05, 0.1],
}
# The corrections of a candidate that does nothing (stage 1).
NEUTRAL = (0.0, 1.0, 1.0, 1.0, 0.0)
# Runs of the freepitch binary at once (each is short and mostly waits on files).
WORKERS = 4


def corrected(entry, alpha_shift_deg, cd_scale, re_factor, cd2_factor=1.0, cl0_re_slope=0.0):
    """The section entry with the corrections applied (mirrors design::sections::Calibration)."""
    e = {k: (list(v) if isinstance(v, list) else v) for k, v in entry.items()}
    da = math.radians(alpha_shift_deg)
    for i in range(3):
        e["cl0"][i] = entry["cl0"][i] + da * entry["cla"][i]
        e["clcd0"][i] = entry["clcd0"][i] + da * entry["cla"][i]
        e["cd0"][i] = entry["cd0"][i] * cd_scale
        for n in ["cd2u", "cd2l"]:
            e[n][i] = entry[n][i] * cd_scale * cd2_factor
    # cl0 and clcd0 together: the bucket moves with the lift curve.
    e["cl0"][1] += cl0_re_slope
    e["clcd0"][1] += cl0_re_slope
    e["reref"] = entry["reref"] / re_factor
    return e


def at_reref(e):
    x = min(max(0.0, e["x_min"]), e["x_max"])
    s = 1.0 / (1.0 + math.exp(-(x - e["x_mid"]) / e["x_width"]))
    return {n: e[n][0] + e[n][1] * x + e[n][2] * s for n in NAMES}


def template(e):
    c = at_reref(e)
    lines = ["[airfoil]"]
    for n in NAMES:
        v = max(c[n], 0.0) if n in ("cd2u", "cd2l") else c[n]
        lines.append(f"{n} = {v!r}")
    lines += [f"reref = {e['reref']!r}", "reexp = 0.0", f"cm0 = {e['cm0']!r}", "", "[airfoil.re_variation]"]
    for n in ["x_min", "x_max", "x_mid", "x_width"]:
        lines.append(f"{n} = {e[n]!r}")
    for n in NAMES:
        lines.append(f"{n} = [{', '.join(repr(float(v)) for v in e[n])}]")
    return "\n".join(lines) + "\n"


def run(data, tag, e):
    out = os.path.join(WORK, tag)
    path = os.path.join(WORK, tag + ".toml")
    if not os.path.exists(os.path.join(out, "validation.csv")):
        with open(path, "w") as f:
            f.write(template(e))
        subprocess.run([BIN, "validate", data, "--design-template", path, "--out", out, "--quiet"],
                       check=True, stderr=subprocess.DEVNULL)
    with open(os.path.join(out, "validation.csv")) as f:
        rows = list(csv.DictReader(f))
    sweeps = []
    for r in rows:
        num = lambda k: float(r[k]) if r[k] not in ("nan", "") else math.nan
        sweeps.append({
            "family": r["family"],
            "ct": num("CT_rms_over_max"),
            "eta": abs(num("eta_max_predicted") - num("eta_max_measured")),
            "j0": abs(num("J_zero_thrust_predicted") - num("J_zero_thrust_measured")),
        })
    return sweeps


def median(v):
    v = sorted(x for x in v if math.isfinite(x))
    if not v:
        return math.nan
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


def stats(sweeps):
    return {k: median([s[k] for s in sweeps]) for k in ("ct", "eta", "j0")}


def worst_family_ct(sweeps):
    families = {s["family"] for s in sweeps}
    return max(median([s["ct"] for s in sweeps if s["family"] == f]) for f in families)


def score(sweeps):
    m = stats(sweeps)
    return m["ct"] / 0.08 + m["eta"] / 0.03 + m["j0"] / 0.05 + worst_family_ct(sweeps) / 0.20


def lofo(results, families):
    """Leave-one-family-out over `results`: each family's sweeps from the candidate best without it."""
    held, chosen = [], {}
    for fam in families:
        key = min(results, key=lambda k: score([s for s in results[k] if s["family"] != fam]))
        chosen[fam] = key
        held += [s for s in results[key] if s["family"] == fam]
    fam_ct = {f: median([s["ct"] for s in held if s["family"] == f]) for f in families}
    return held, chosen, fam_ct


def tag(key):
    return "_".join(str(v) for v in key)


def all_results(data):
    """Every candidate's per-sweep errors (runs kept in results/calibration/), and the sections."""
    os.makedirs(WORK, exist_ok=True)
    with open(os.path.join(ROOT, "assets", "sections.toml"), "rb") as f:
        sections = tomllib.load(f)
    results = {}
    # Stage 1: every section as fitted; stage 2: the best few with the corrections' grid.
    for name, e in sections.items():
        results[(name, *NEUTRAL)] = run(data, tag((name, *NEUTRAL)), e)
        print(f"{name}: score {score(results[(name, *NEUTRAL)]):.3f}", file=sys.stderr)
    best = sorted(sections, key=lambda n: score(results[(n, *NEUTRAL)]))[:SECTIONS_STAGE2]
    keys = [(n, *g) for n in best for g in itertools.product(*GRID.values())]
    keys = [k for k in keys if k not in results]
    with ThreadPoolExecutor(WORKERS) as pool:
        runs = pool.map(lambda k: run(data, tag(k), corrected(sections[k[0]], *k[1:])), keys)
        results.update(zip(keys, runs))
    print(f"stage 2: {len(keys)} candidates of {', '.join(best)}", file=sys.stderr)
    return results, sections


def main():
    data = sys.argv[1]
    results, _ = all_results(data)
    families = sorted({s["family"] for s in next(iter(results.values()))})
    held, chosen, fam_ct = lofo(results, families)
    print("family  sweeps  chosen without it                              CT RMS  |d eta|  |dJ0|",
          file=sys.stderr)
    for fam in families:
        mine = [s for s in held if s["family"] == fam]
        m = stats(mine)
        print(f"{fam:8s} {len(mine):4d}  {str(chosen[fam]):46s} {m['ct']:.3f}  {m['eta']:.3f}  {m['j0']:.3f}",
              file=sys.stderr)
    # The same selection with fewer corrections (what each added correction buys on unseen families).
    ablations = [("without cl0_re_slope", lambda k: k[5] == 0.0),
                 ("without cl0_re_slope and cd2_factor", lambda k: k[5] == 0.0 and k[4] == 1.0)]
    lines = []
    for label, keep in ablations:
        sub = {k: v for k, v in results.items() if keep(k)}
        h, _, fc = lofo(sub, families)
        ms, w = stats(h), max(fc, key=fc.get)
        lines.append(f"#   {label}: median CT RMS {ms['ct']:.4f}, median |d eta_max| {ms['eta']:.4f}, "
                     f"median |dJ0| {ms['j0']:.4f}, worst family {w} {fc[w]:.4f}.")
    m = stats(held)
    worst = max(fam_ct, key=fam_ct.get)
    overall = min(results, key=lambda k: score(results[k]))
    mo = stats(results[overall])
    print("# Generated by scripts/calibrate_default.py on the UIUC database (102 blades). Do not edit.")
    print("# The default section: a shipped section with five global corrections, chosen by the score")
    print("# median CT RMS/0.08 + median |d eta_max|/0.03 + median |dJ(CT=0)|/0.05 + worst family's median")
    print("# CT RMS/0.20 over every sweep.")
    print(f"# All families (fitted on all): CT RMS {mo['ct']:.4f}, |d eta_max| {mo['eta']:.4f}, "
          f"|dJ0| {mo['j0']:.4f}.")
    print(f"# Leave-one-family-out (each family predicted by the candidate best without it): median CT RMS "
          f"{m['ct']:.4f}, median |d eta_max| {m['eta']:.4f}, median |dJ0| {m['j0']:.4f}, worst family "
          f"{worst} {fam_ct[worst]:.4f}.")
    print("# The same leave-one-family-out with fewer corrections in the grid:")
    print("\n".join(lines))
    for f in families:
        print(f"#   {f}: held-out median CT RMS {fam_ct[f]:.4f}")
    name, a, c, r, c2, b = overall
    print(f'section = "{name}"')
    print(f"alpha_shift_deg = {a!r}")
    print(f"cd_scale = {c!r}")
    print(f"re_factor = {r!r}")
    print(f"cd2_factor = {c2!r}")
    print(f"cl0_re_slope = {b!r}")


if __name__ == "__main__":
    main()
