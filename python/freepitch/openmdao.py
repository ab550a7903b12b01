"""An OpenMDAO component around ``freepitch.analyze``: inputs cm0, static_margin, pitch_offset_deg,
chord_scale and rpm; outputs thrust, torque, power, eta and dbeta at the given advance ratios, with
``compute_partials`` from the engine's exact derivatives through the trim.

Needs OpenMDAO (``pip install openmdao``); importing ``freepitch`` alone does not.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import openmdao.api as om

from . import analyze, design_info

#: Inputs, in the order of ``freepitch.parameters()``.
INPUTS = ("cm0", "static_margin", "pitch_offset_deg", "chord_scale", "rpm")
#: Outputs and the analyze columns they come from.
OUTPUTS = {
    "thrust": ("thrust_N", "N"),
    "torque": ("torque_Nm", "N*m"),
    "power": ("power_W", "W"),
    "eta": ("eta", None),
    "dbeta": ("dbeta_deg", "deg"),
}
_UNITS = {"pitch_offset_deg": "deg", "rpm": "rpm"}


class FreePitchPropeller(om.ExplicitComponent):
    """One propeller design at advance ratios ``j`` (fixed: V moves with the rpm input).

    Options: ``design`` (a path or dict), ``j`` (the advance ratios), ``fixed`` (lock the blade at
    δβ = 0 instead of letting it trim), ``overrides`` (other design settings, as ``analyze``'s
    keyword arguments). The inputs default to the design's own values.
    """

    def initialize(self) -> None:
        self.options.declare("design", desc="design file path or dict with its TOML keys")
        self.options.declare("j", types=(list, tuple, np.ndarray), desc="advance ratios J")
        self.options.declare("fixed", default=False, types=bool, desc="lock the blade at dbeta 0")
        self.options.declare("overrides", default={}, types=dict, desc="other design settings")
        self._cache: dict = {}

    def setup(self) -> None:
        j = np.asarray(self.options["j"], dtype=float)
        n = j.size
        info = design_info(self.options["design"], **self.options["overrides"])
        defaults = {
            "cm0": info["cm0"] if info["cm0"] is not None else 0.0,
            "static_margin": info["static_margin"] if info["static_margin"] is not None else 0.1,
            "pitch_offset_deg": 0.0,
            "chord_scale": 1.0,
            "rpm": info["rpm"] if info["rpm"] is not None else 5000.0,
        }
        for name in INPUTS:
            self.add_input(name, val=defaults[name], units=_UNITS.get(name))
        for name, (_, units) in OUTPUTS.items():
            self.add_output(name, val=np.zeros(n), units=units)
        self.declare_partials(list(OUTPUTS), list(INPUTS))

    def _solve(self, inputs) -> Any:
        values = tuple(float(inputs[k][0]) for k in INPUTS)
        if values not in self._cache:
            settings = dict(self.options["overrides"])
            settings.update(zip(INPUTS[:4], values[:4]))
            self._cache = {
                values: analyze(
                    self.options["design"],
                    j=self.options["j"],
                    rpm=values[4],
                    fixed=self.options["fixed"],
                    derivatives=list(INPUTS),
                    as_frame=False,
                    **settings,
                )
            }
        return self._cache[values]

    def compute(self, inputs, outputs) -> None:
        r = self._solve(inputs)
        for name, (column, _) in OUTPUTS.items():
            outputs[name] = r[column]

    def compute_partials(self, inputs, partials) -> None:
        r = self._solve(inputs)
        for name, (column, _) in OUTPUTS.items():
            for p in INPUTS:
                partials[name, p] = r[f"d{column}/d{p}"].reshape(-1, 1)
