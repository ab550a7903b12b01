"""Derivatives through the trim against central differences of the engine (the trim re-solved at
perturbed inputs), for every parameter and output, free and fixed, linear and tabulated sections."""

import numpy as np
import pytest

import freepitch
from conftest import DESIGNS

OUTPUTS = ("thrust_N", "torque_Nm", "power_W", "eta", "dbeta_deg")
# Central-difference steps: small enough for the truncation error (O(h²)), large enough that the
# trim's 1e-10 rad tolerance does not dominate (tests/sensitivity.rs shows the errors fall as h²).
STEPS = {"cm0": 2.5e-5, "static_margin": 2.5e-5, "pitch_offset_deg": 2.5e-4, "chord_scale": 2.5e-5, "rpm": 0.125}
J = [0.0, 0.25, 0.5, 0.75]


def base_values(design):
    info = freepitch.design_info(design)
    return {
        "cm0": info["cm0"],
        "static_margin": info["static_margin"],
        "pitch_offset_deg": 0.0,
        "chord_scale": 1.0,
        "rpm": info["rpm"],
    }


def perturbed(design, name, x, fixed, settings):
    kwargs = {"rpm": x} if name == "rpm" else {name: x}
    return freepitch.analyze(design, j=J, fixed=fixed, as_frame=False, **settings, **kwargs)


# Tolerances about 5x the worst relative error measured (this 2-core Xeon): linear free 2.9e-7,
# with stops 3.3e-7, fixed 1.5e-10, tabulated polars 1.8e-6.
@pytest.mark.parametrize(
    "design, fixed, settings, tol",
    [
        ("graupner-cam-10x8.toml", False, {}, 1.5e-6),
        ("graupner-cam-10x8.toml", False, {"stops_deg": (-10.0, 10.0)}, 1.5e-6),
        ("graupner-cam-10x8.toml", True, {}, 1e-9),
        ("graupner-cam-10x8-polar.toml", False, {}, 1e-5),
    ],
)
def test_derivatives_match_central_differences(design, fixed, settings, tol):
    design = DESIGNS / design
    base = freepitch.analyze(design, j=J, fixed=fixed, derivatives=True, as_frame=False, **settings)
    assert set(base["status"]) <= {"ok", "stop_min", "stop_max"}, base["status"]
    if settings:
        assert "stop_min" in set(base["status"])
    for name, x in base_values(design).items():
        h = STEPS[name]
        up = perturbed(design, name, x + h, fixed, settings)
        down = perturbed(design, name, x - h, fixed, settings)
        for out in OUTPUTS:
            fd = (up[out] - down[out]) / (2 * h)
            exact = base[f"d{out}/d{name}"]
            # Relative to the output's size per unit of the parameter's size, or the derivative's.
            size = np.abs(base[out]) / max(abs(x), 1.0) if out not in ("eta", "dbeta_deg") else 1.0
            scale = np.maximum(np.abs(fd), size) + 1e-12
            err = np.abs(exact - fd) / scale
            assert err.max() < tol, (name, out, exact, fd, err)


def test_free_blade_undoes_a_pitch_offset():
    """Off the stops the trim turns the blade back by the offset: dδβ/d(offset) = -1 exactly and
    thrust, torque and power do not move."""
    r = freepitch.analyze(DESIGNS / "graupner-cam-10x8.toml", j=[0.3, 0.6], derivatives=["pitch_offset_deg"])
    assert (r["status"] == "ok").all()
    np.testing.assert_allclose(r["ddbeta_deg/dpitch_offset_deg"], -1.0, rtol=1e-12)
    np.testing.assert_allclose(r["dthrust_N/dpitch_offset_deg"], 0.0, atol=1e-9 * r["thrust_N"].abs().max())


def test_stop_points_have_no_pitch_derivative():
    # Stops at ±10 deg: the blade trims from -14.6 deg (J 0) to +24 deg (J 2) without them.
    r = freepitch.analyze(
        DESIGNS / "graupner-cam-10x8.toml", j=np.arange(0, 2.01, 0.1), derivatives=["cm0"], stops_deg=(-10, 10)
    )
    on_stop = r["status"].str.startswith("stop")
    assert set(r.loc[on_stop, "status"]) == {"stop_min", "stop_max"}
    assert (r.loc[on_stop, "ddbeta_deg/dcm0"] == 0.0).all()
    assert (r.loc[~on_stop, "ddbeta_deg/dcm0"] != 0.0).all()
