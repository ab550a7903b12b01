#!/usr/bin/env python3
"""Counterweight search for Heinzen et al.'s dynamic claim (docs/simulate.md). Usage:

    freepitch sweep designs/heinzen-18in-80c-counterweight.space.toml --backend cpu --out results/cw
    python3 scripts/counterweight_search.py results/cw/points.csv [N]

Reads a sweep's points.csv (free blade at a fixed rpm over a J grid) and,
for each design, the quasi-steady operating line with each motor (docs/physics.md §7): at each flight speed
V from 40 to 200 ft/s the shaft speed where the motor's torque equals the blade's, the blade's torque
at another rpm scaled as Ω² at the same J (the trim at a J does not depend on rpm but for Reynolds and
Mach effects). Ranks the designs by
worst/limit = max(load change / 15 %, rpm change / 5 %) over both motors, each change the largest
|x(V)/x(40 ft/s) − 1|, and prints the best N. A design passes when every point on both lines is
`ok` and worst/limit ≤ 1. Motors: the two of designs/heinzen-dynamic-*.sim.toml (keep in sync)."""
import csv, math, sys, collections
FPS = 0.3048
D = 0.4572
# Lowest rpm searched per motor: the IC engine runs on its stable branch, above its torque peak.
LOW_RPM = {"electric": 3500, "ic": 6000}
MOTORS = {
    "electric": lambda w: 7.39 * (1 - w / (7750 * math.pi / 30)),
    "ic": lambda w: max(0.0, 2.33 * (1 - ((w - 6000 * math.pi / 30) / (2000 * math.pi / 30)) ** 2)),
}
def load(path):
    rows = collections.defaultdict(list)
    for r in csv.DictReader(open(path)):
        rows[int(r["design_id"])].append(r)
    return rows
def curve(rs):
    js = [float(r["J"]) for r in rs]
    w0 = float(rs[0]["rpm"]) * math.pi / 30
    q = [float(r["torque_Nm"]) / w0**2 for r in rs]  # Q/Ω² at each J
    ok = [r["status"] == "ok" for r in rs]
    return js, q, ok
def interp(js, ys, j):
    if j < js[0] or j > js[-1]:
        return None
    k = max(1, min(len(js) - 1, next((i for i, x in enumerate(js) if x >= j), len(js) - 1)))
    w = (j - js[k - 1]) / (js[k] - js[k - 1])
    return ys[k - 1] + w * (ys[k] - ys[k - 1]), k
def operating_line(c, motor, low_rpm):
    js, q, ok = c
    out = []
    for vf in range(40, 201, 10):
        v = vf * FPS
        # bisection on Ω in [2000, 7999] rpm for motor(Ω) − Q(J(Ω))·Ω² = 0 (decreasing in Ω)
        lo, hi = low_rpm * math.pi / 30, 7999 * math.pi / 30
        def f(w):
            j = v / (w / (2 * math.pi) * D)
            r = interp(js, q, j)
            if r is None: return None
            return motor(w) - r[0] * w * w
        flo, fhi = f(lo), f(hi)
        if flo is None or fhi is None or flo < 0 or fhi > 0:
            return None
        for _ in range(60):
            m = 0.5 * (lo + hi); fm = f(m)
            if fm is None: return None
            if fm > 0: lo = m
            else: hi = m
        w = 0.5 * (lo + hi)
        j = v / (w / (2 * math.pi) * D)
        qq, k = interp(js, q, j)
        if not (ok[k - 1] and ok[k]): return None
        out.append((vf, w * 30 / math.pi, qq * w * w, j))
    return out
def spread(xs):
    return max(abs(x / xs[0] - 1) for x in xs), (max(xs) - min(xs)) / (max(xs) + min(xs))
if __name__ == "__main__":
    rows = load(sys.argv[1]); n = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    res = []
    for d, rs in rows.items():
        c = curve(rs)
        lines = {m: operating_line(c, f, LOW_RPM[m]) for m, f in MOTORS.items()}
        if any(l is None for l in lines.values()): continue
        score = []
        for m, l in lines.items():
            ql, qm = spread([x[2] for x in l]); rl, rm = spread([x[1] for x in l])
            score.append((ql, rl, qm, rm, l[0][1], l[-1][1], l[0][2], l[-1][2]))
        worst = max(max(s[0] / 0.15, s[1] / 0.05) for s in score)
        res.append((worst, d, rs[0]["counterweight_kg"], rs[0]["counterweight_arm_m"], rs[0]["counterweight_angle_deg"], score))
    res.sort()
    passing = sum(1 for r in res if r[0] <= 1.0)
    print(f"{len(rows)} designs, {len(res)} with an operating line for both motors (all points ok), {passing} pass")
    for w, d, kg, arm, ang, sc in res[:n]:
        print(f"worst/limit {w:.3f} id {d} kg {kg} arm {arm} angle {ang}")
        for m, s in zip(MOTORS, sc):
            print(f"   {m:8s} load within {100*s[0]:.1f}% of 40 ft/s (±{100*s[2]:.1f}% mid)  rpm within {100*s[1]:.1f}% (±{100*s[3]:.1f}%)  rpm {s[4]:.0f}->{s[5]:.0f} load {s[6]:.3f}->{s[7]:.3f}")
