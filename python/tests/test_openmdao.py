"""The OpenMDAO component: partials against OpenMDAO's own finite differences, and the example
optimisation improves its objective while meeting the thrust constraints."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
from openmdao.utils.assert_utils import assert_check_partials
import openmdao.api as om

from freepitch.openmdao import FreePitchPropeller
from conftest import DESIGNS, ROOT


def test_check_partials():
    p = om.Problem(reports=False)
    prop = FreePitchPropeller(design=str(DESIGNS / "graupner-cam-10x8.toml"), j=[0.2, 0.5, 0.8])
    p.model.add_subsystem("prop", prop)
    p.setup()
    # Central differences with steps of the size tests/test_derivatives.py uses.
    steps = {"cm0": 2.5e-5, "static_margin": 2.5e-5, "pitch_offset_deg": 2.5e-4, "chord_scale": 2.5e-5, "rpm": 0.125}
    for name, step in steps.items():
        prop.set_check_partial_options(wrt=name, method="fd", form="central", step=step, step_calc="abs")
    p.run_model()
    data = p.check_partials(out_stream=None)
    # The trimmed blade undoes a pitch offset, so d(thrust)/d(offset) is 0 against FD noise of
    # ~1e-6 N/deg: an absolute floor of 1e-5 besides the relative 1e-5.
    assert_check_partials(data, atol=1e-5, rtol=1e-5)


def test_example_optimisation():
    path = ROOT / "python" / "examples" / "optimise_mission.py"
    spec = importlib.util.spec_from_file_location("optimise_mission", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    result = example.main(verbose=False)
    assert result["success"], result
    assert result["energy_final_J"] < result["energy_initial_J"]
    assert np.all(result["thrust_N"] >= result["thrust_required_N"] * (1 - 1e-6))
