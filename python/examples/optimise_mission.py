"""Optimise one free-pitch propeller for a three-leg mission with OpenMDAO's ScipyOptimizeDriver.

The Graupner CAM 10x8 free-pitch design at 5000 rpm flies a climb, a cruise and a dash at fixed
advance ratios. The airframe needs 95 % of the thrust the baseline design gives in the climb and
85 % and 80 % in the cruise and the dash. SLSQP chooses the blade's CM0, static margin and chord
scale to minimise the mission's shaft energy with at least the thrust needed on every leg, using the
engine's exact derivatives through the trim. (The rest-pitch offset is no design variable here: off
its stops a free blade trims it away, d(thrust)/d(offset) = 0.)

Run: python python/examples/optimise_mission.py
"""

from pathlib import Path

import numpy as np
import openmdao.api as om

import freepitch
from freepitch.openmdao import FreePitchPropeller

DESIGN = Path(__file__).resolve().parents[2] / "designs" / "graupner-cam-10x8.toml"
LEGS_J = [0.3, 0.6, 0.9]  # climb, cruise, dash
LEGS_S = [60.0, 600.0, 60.0]  # time on each leg [s]
THRUST_FACTOR = [0.95, 0.85, 0.80]  # thrust needed over the baseline design's


def build(thrust_required):
    p = om.Problem(reports=False)
    m = p.model
    m.add_subsystem("prop", FreePitchPropeller(design=str(DESIGN), j=LEGS_J), promotes=["*"])
    m.add_subsystem(
        "mission",
        om.ExecComp(
            "energy = sum(shaft_power * durations)",
            shaft_power={"shape": len(LEGS_J), "units": "W"},
            durations={"val": LEGS_S, "units": "s"},
            energy={"units": "J"},
        ),
        promotes_inputs=[("shaft_power", "power"), "durations"],
        promotes_outputs=["energy"],
    )
    m.add_design_var("cm0", lower=0.0, upper=0.12, ref=0.1)
    m.add_design_var("static_margin", lower=0.05, upper=0.25, ref=0.1)
    m.add_design_var("chord_scale", lower=0.6, upper=1.4)
    m.add_objective("energy", ref=1e4)
    m.add_constraint("thrust", lower=thrust_required, units="N")
    p.driver = om.ScipyOptimizeDriver(optimizer="SLSQP", tol=1e-8, maxiter=60, disp=False)
    p.setup()
    return p


def main(verbose=True):
    base = freepitch.analyze(DESIGN, j=LEGS_J, as_frame=False)
    thrust_required = base["thrust_N"] * np.array(THRUST_FACTOR)
    p = build(thrust_required)
    p.run_model()
    energy_initial = float(p.get_val("energy")[0])
    outcome = p.run_driver()
    # OpenMDAO >= 3.28 returns a result with .success; older versions return "failed".
    success = outcome.success if hasattr(outcome, "success") else not outcome
    result = {
        "success": bool(success),
        "energy_initial_J": energy_initial,
        "energy_final_J": float(p.get_val("energy")[0]),
        "thrust_N": p.get_val("thrust").copy(),
        "thrust_required_N": thrust_required,
        "eta": p.get_val("eta").copy(),
        "eta_initial": base["eta"],
        "design": {k: float(p.get_val(k)[0]) for k in ("cm0", "static_margin", "chord_scale")},
    }
    if verbose:
        print(f"mission energy {result['energy_initial_J'] / 1e3:.3f} kJ -> {result['energy_final_J'] / 1e3:.3f} kJ")
        print("design:", ", ".join(f"{k} {v:.4f}" for k, v in result["design"].items()))
        print("eta per leg:", np.round(result["eta_initial"], 4), "->", np.round(result["eta"], 4))
        print("thrust per leg [N]:", np.round(result["thrust_N"], 4), ">=", np.round(thrust_required, 4))
    return result


if __name__ == "__main__":
    main()
