#!/usr/bin/env python3
"""Chooses the default section model on the UIUC database, with leave-one-family-out errors.

Candidates: every shipped section of assets/sections.toml (the NeuralFoil fits), each with three global
corrections that stand for what a 2-D polar of a guessed section misses on a real blade (the same for
every blade): a zero-lift angle shift `alpha_shift_deg` (camber/twist not in the guess), a drag factor
`cd_scale` (wind-tunnel turbulence, surface finish, 3-D losses) and a Reynolds factor `re_factor`
(an earlier or later laminar-separation transition). Each candidate is run through
`freepitch validate --design-template`, and the per-sweep errors of validation.csv are kept.

Score of a candidate on a set of sweeps: median CT RMS / 0.08 + median |d eta_max| / 0.03
+ median |dJ(CT=0)| / 0.05 (each quantity over its goal of issue 17).

Leave-one-family-out: for each family F, the candidate with the best score on the other families is
chosen and F's sweeps are predicted with it; the errors quoted are those held-out predictions.
The candidate best on all families becomes the default (assets/calibration.toml).

Run (from the repository root, after cargo build --release):
  python3 scripts/calibrate_default.py ../shared/data/uiuc > assets/calibration.toml
Progress and the leave-one-family-out table go to stderr; results/calibration/ keeps the runs.
"""

import csv
import itertools
import math
import os
import subprocess
import sys
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(ROOT, "target", "release", "freepitch")
WORK = os.path.join(ROOT, "results", "calibration")
NAMES = ["cl0", "cla", "clmin", "clmax", "cd0", "cd2u", "cd2l", "clcd0"]
SECTIONS_STAGE2 = 3
GRID = {
    "alpha_shift_deg": [-0.75, 0.0, 0.75, 1.5],
    "cd_scale": [1.0, 1.25, 1.5, 1.75, 2.0, 2.5],
    "re_factor": [0.5, 1.0, 2.0],
}


def corrected(entry, alpha_shift_deg, cd_scale, re_factor):
    """The section entry with the corrections applied (mirrors design::sections::Calibration)."""
    e = {k: (list(v) if isinstance(v, list) else v) for k, v in entry.items()}
    da = math.radians(alpha_shift_deg)
    for i in range(3):
        e["cl0"][i] = entry["cl0"][i] + da * entry["cla"][i]
        e["clcd0"][i] = entry["clcd0"][i] + da * entry["cla"][i]
        for n in ["cd0", "cd2u", "cd2l"]:
            e[n][i] = entry[n][i] * cd_scale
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


def score(sweeps):
    m = stats(sweeps)
    return m["ct"] / 0.08 + m["eta"] / 0.03 + m["j0"] / 0.05


def main():
    data = sys.argv[1]
    os.makedirs(WORK, exist_ok=True)
    with open(os.path.join(ROOT, "assets", "sections.toml"), "rb") as f:
        sections = tomllib.load(f)
    results = {}
    # Stage 1: every section as fitted; stage 2: the best few with the corrections' grid.
    for name, e in sections.items():
        results[(name, 0.0, 1.0, 1.0)] = run(data, f"{name}_0_1_1", e)
        print(f"{name}: score {score(results[(name, 0.0, 1.0, 1.0)]):.3f}", file=sys.stderr)
    best = sorted(sections, key=lambda n: score(results[(n, 0.0, 1.0, 1.0)]))[:SECTIONS_STAGE2]
    for name in best:
        for a, c, r in itertools.product(*GRID.values()):
            key = (name, a, c, r)
            if key not in results:
                results[key] = run(data, f"{name}_{a}_{c}_{r}", corrected(sections[name], a, c, r))
        print(f"stage 2 {name} done", file=sys.stderr)
    families = sorted({s["family"] for s in next(iter(results.values()))})
    held = []
    print("family  sweeps  chosen without it                      CT RMS  |d eta|  |dJ0|", file=sys.stderr)
    for fam in families:
        key = min(results, key=lambda k: score([s for s in results[k] if s["family"] != fam]))
        mine = [s for s in results[key] if s["family"] == fam]
        held += mine
        m = stats(mine)
        print(f"{fam:8s} {len(mine):4d}  {str(key):38s} {m['ct']:.3f}  {m['eta']:.3f}  {m['j0']:.3f}",
              file=sys.stderr)
    m = stats(held)
    fam_ct = {f: median([s["ct"] for s in held if s["family"] == f]) for f in families}
    worst = max(fam_ct, key=fam_ct.get)
    overall = min(results, key=lambda k: score(results[k]))
    mo = stats(results[overall])
    print("# Generated by scripts/calibrate_default.py on the UIUC database (102 blades). Do not edit.")
    print("# The default section: a shipped section with three global corrections, chosen by the score")
    print("# median CT RMS/0.08 + median |d eta_max|/0.03 + median |dJ(CT=0)|/0.05 over every sweep.")
    print(f"# All families (fitted on all): CT RMS {mo['ct']:.4f}, |d eta_max| {mo['eta']:.4f}, "
          f"|dJ0| {mo['j0']:.4f}.")
    print(f"# Leave-one-family-out (each family predicted by the candidate best without it): median CT RMS "
          f"{m['ct']:.4f}, median |d eta_max| {m['eta']:.4f}, median |dJ0| {m['j0']:.4f}, worst family "
          f"{worst} {fam_ct[worst]:.4f}.")
    for f in families:
        print(f"#   {f}: held-out median CT RMS {fam_ct[f]:.4f}")
    name, a, c, r = overall
    print(f'section = "{name}"')
    print(f"alpha_shift_deg = {a!r}")
    print(f"cd_scale = {c!r}")
    print(f"re_factor = {r!r}")


if __name__ == "__main__":
    main()
