#!/usr/bin/env python3
"""Where the default section's error comes from on the families it predicts worst (issue 17).

Runs `freepitch validate` with the default section on the UIUC database and on altered copies of
some families' data, and prints:
1. the signed CT error over the sweep's CT_max by J/J0 (measured zero-thrust J), per family: an
   offset at all J (pitch or zero-lift angle), a slope (lift slope), or low J only (stall);
2. each blade's predicted/measured CT at J < 0.4 J0, the outliers of 102 blades, and the same at
   Re(0.75 R) < 25,000 per family (is a family's low-J deficit a low-Reynolds effect others share?);
3. the geometry's pitch at 0.75 R against the pitch in the blade's name and the measured J0;
4. what-ifs on the bad families' data (not on the model): chord times 1.25..2, blade count 3 and 4,
   the measured beta shifted by -4..+4 deg; the family's median CT RMS for each. A family that only
   an altered geometry fits is one the section model cannot fix.

Run from the repository root after `cargo build --release`:
  python3 scripts/diagnose_families.py data/uiuc
Its runs are kept in results/diagnose/.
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

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(ROOT, "target", "release", "freepitch")
WORK = os.path.join(ROOT, "results", "diagnose")
BAD = ["mit", "apcff", "apcsf", "da4022", "mae", "pl"]
J_BINS = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0, math.inf]
LOW_J = 0.4
LOW_RE = 25_000.0


def num(r, k):
    return float(r[k]) if r[k] not in ("nan", "") else math.nan


def validate(data, out):
    subprocess.run([BIN, "validate", data, "--out", out, "--quiet"], check=True,
                   stderr=subprocess.DEVNULL)
    with open(os.path.join(out, "validation.csv")) as f:
        sweeps = {r["file"]: r for r in csv.DictReader(f)}
    with open(os.path.join(out, "predictions.csv")) as f:
        points = [r for r in csv.DictReader(f) if r["status"] == "ok"]
    return sweeps, points


def family_ct(sweeps, fam):
    return float(np.nanmedian([num(r, "CT_rms_over_max") for r in sweeps.values() if r["family"] == fam]))


def altered_geometry(src, dst, chord=1.0, dbeta=0.0):
    """The UIUC geometry file `src` written to `dst` with chord times `chord`, beta plus `dbeta` deg."""
    with open(src) as f:
        text = f.read().splitlines()
    out = [text[0]]
    for l in text[1:]:
        if l.strip():
            x, c, b = (float(v) for v in l.split())
            out.append(f"{x:.4f} {c * chord:.4f} {b + dbeta:.3f}")
    with open(dst, "w") as f:
        f.write("\n".join(out) + "\n")


def altered(data, fam, tag, chord=1.0, dbeta=0.0, blades=None):
    """A copy of `fam`'s data: chord times `chord`, beta plus `dbeta` deg, perf files as `blades`."""
    d = os.path.join(WORK, f"{fam}_{tag}")
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(os.path.join(d, "geom"))
    os.makedirs(os.path.join(d, "perf"))
    with open(os.path.join(data, "PROPS.tsv")) as f:
        lines = f.readlines()
    rows = [l for l in lines[1:] if l.split("\t")[2] == fam]
    with open(os.path.join(d, "PROPS.tsv"), "w") as f:
        f.write(lines[0] + "".join(rows))
    for p in (l.split("\t")[0] for l in rows):
        name = f"{p}_geom.txt"
        altered_geometry(os.path.join(data, "geom", name), os.path.join(d, "geom", name), chord, dbeta)
        for n in os.listdir(os.path.join(data, "perf")):
            if re.match(re.escape(p) + r"_\d+b_", n):
                m = n if blades is None else re.sub(r"_\d+b_", f"_{blades}b_", n, count=1)
                os.symlink(os.path.abspath(os.path.join(data, "perf", n)), os.path.join(d, "perf", m))
    return d


def shape_table(sweeps, points):
    err = collections.defaultdict(lambda: collections.defaultdict(list))
    for r in points:
        v = sweeps[r["file"]]
        j0 = num(v, "J_zero_thrust_measured")
        if not math.isfinite(j0):
            continue
        b = int(np.searchsorted(J_BINS, float(r["J"]) / j0, side="right")) - 1
        e = (float(r["CT_predicted"]) - float(r["CT_measured"])) / float(v["CT_max_measured"])
        for f in (v["family"], "all"):
            err[f][b].append(e)
    print("1. Mean signed CT error / CT_max by J/J0 (measured J0; points of sweeps that reach it):")
    print("   family   " + " ".join(f"{J_BINS[i]:.1f}-{J_BINS[i + 1]:.1f}".rjust(8) for i in range(len(J_BINS) - 1)))
    for f in ["all"] + sorted(k for k in err if k != "all"):
        cells = [f"{np.mean(err[f][b]):+8.3f}" if err[f][b] else "       -" for b in range(len(J_BINS) - 1)]
        print(f"   {f:8s} " + " ".join(cells) + ("   <- bad" if f in BAD else ""))


def low_j_ratios(sweeps, points):
    ratio = collections.defaultdict(list)
    low_re = collections.defaultdict(list)
    for r in points:
        v = sweeps[r["file"]]
        j0 = num(v, "J_zero_thrust_measured")
        if math.isfinite(j0) and float(r["J"]) < LOW_J * j0 and float(r["CT_measured"]) > 0:
            q = float(r["CT_predicted"]) / float(r["CT_measured"])
            ratio[r["prop"]].append(q)
            if float(v["re_75"]) < LOW_RE:
                low_re[v["family"]].append(q)
    per = sorted((float(np.median(v)), p) for p, v in ratio.items())
    q = [a for a, _ in per]
    print(f"\n2. Predicted / measured CT at J < {LOW_J} J0, median per blade over {len(per)} blades: "
          f"median {np.median(q):.3f}, 5th-95th percentile {np.percentile(q, 5):.3f}-{np.percentile(q, 95):.3f}")
    print("   lowest:  " + ", ".join(f"{p} {a:.3f}" for a, p in per[:6]))
    print("   highest: " + ", ".join(f"{p} {a:.3f}" for a, p in per[-6:]))
    print(f"   at Re(0.75 R) < {LOW_RE:.0f}, per family: "
          + ", ".join(f"{f} {np.median(v):.3f}" for f, v in sorted(low_re.items())))


def pitches(data, sweeps):
    print("\n3. Pitch/D at 0.75 R: geometry (pi x tan beta), name, and measured/predicted J0 (median):")
    with open(os.path.join(data, "PROPS.tsv")) as f:
        rows = [l.rstrip("\n").split("\t") for l in f.readlines()[1:] if l.strip()]
    for name, _, fam, d, pitch in rows:
        if fam not in BAD:
            continue
        a = np.loadtxt(os.path.join(data, "geom", f"{name}_geom.txt"), skiprows=1)
        geo = math.pi * 0.75 * math.tan(math.radians(float(np.interp(0.75, a[:, 0], a[:, 2]))))
        mine = [v for v in sweeps.values() if v["prop"] == name]
        jm = np.nanmedian([num(v, "J_zero_thrust_measured") for v in mine])
        jp = np.nanmedian([num(v, "J_zero_thrust_predicted") for v in mine])
        print(f"   {name:15s} geometry {geo:.3f}  name {float(pitch) / float(d):.3f}  J0 measured {jm:.3f} predicted {jp:.3f}")


def what_ifs(data, base):
    print("\n4. Family median CT RMS / CT_max with the family's data altered (the model unchanged):")
    tests = [("chord x%.2f" % k, dict(chord=k)) for k in (1.25, 1.5, 1.75, 2.0)]
    tests += [(f"{b} blades", dict(blades=b)) for b in (3, 4)]
    tests += [("beta %+.0f deg" % db, dict(dbeta=db)) for db in (-4, -3, -2, -1, 1, 2, 3, 4)]
    for fam in BAD:
        cells = [f"as measured {family_ct(base, fam):.3f}"]
        # A family measured with several blade counts has a known one.
        known = len({v["blades"] for v in base.values() if v["family"] == fam}) > 1
        for label, kw in tests:
            if known and "blades" in kw:
                continue
            d = altered(data, fam, re.sub(r"[^a-z0-9]+", "_", label), **kw)
            sweeps, _ = validate(d, d + "_out")
            cells.append(f"{label} {family_ct(sweeps, fam):.3f}")
        print(f"   {fam}: " + ", ".join(cells))


def main():
    data = sys.argv[1]
    os.makedirs(WORK, exist_ok=True)
    sweeps, points = validate(data, os.path.join(WORK, "default"))
    shape_table(sweeps, points)
    low_j_ratios(sweeps, points)
    pitches(data, sweeps)
    what_ifs(data, sweeps)


if __name__ == "__main__":
    main()
