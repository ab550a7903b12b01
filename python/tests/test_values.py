"""The package gives the CLI's numbers: analyze against points.csv (every column, exactly), sweep and
mission against the CLI's files (byte for byte) and their tables against those files."""

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11: the same parser as a package (.ci/run installs it)
    import tomli as tomllib

import numpy as np
import pandas as pd
import pytest

import freepitch
from conftest import DESIGNS, read_csv

GRAUPNER = DESIGNS / "graupner-cam-10x8.toml"


def assert_columns_equal(table, csv_columns):
    """Every CSV column equals the table's: numbers exactly (float() of the CSV text), text as is."""
    assert list(table.keys()) == list(csv_columns.keys())
    for name, text in csv_columns.items():
        got = np.asarray(table[name])
        if name == "status":
            assert list(got) == text, name
        else:
            # An empty field is an undefined number (η where T <= 0 or P <= 0): NaN in the table.
            want = np.array([float(x) if x != "" else np.nan for x in text])
            np.testing.assert_array_equal(got.astype(float), want, err_msg=name)


@pytest.mark.parametrize(
    "flags, kwargs",
    [
        ([], {}),
        (["--fixed", "--dbeta", "3"], {"fixed": True, "dbeta_deg": 3.0}),
        (
            ["--cm0", "0.05", "--static-margin", "0.12", "--stops=-20:30", "--rpm", "6000"],
            {"cm0": 0.05, "static_margin": 0.12, "stops_deg": (-20, 30), "rpm": 6000},
        ),
        (["--v", "0:20:2.5"], {"v": np.arange(0, 20.01, 2.5)}),
    ],
)
def test_analyze_equals_cli_points_csv(cli, tmp_path, flags, kwargs):
    cli("analyze", GRAUPNER, *flags, "--out", tmp_path, "--quiet")
    table = freepitch.analyze(GRAUPNER, **kwargs)
    assert isinstance(table, pd.DataFrame)
    assert_columns_equal(table, read_csv(tmp_path / "points.csv"))


def test_analyze_polar_design_equals_cli(cli, tmp_path):
    design = DESIGNS / "graupner-cam-10x8-polar.toml"
    cli("analyze", design, "--j", "0:1:0.1", "--out", tmp_path, "--quiet")
    table = freepitch.analyze(design, j=np.linspace(0, 1, 11).round(12), as_frame=False)
    assert isinstance(table["eta"], np.ndarray)
    assert_columns_equal(table, read_csv(tmp_path / "points.csv"))


def test_dict_design_equals_file():
    with open(GRAUPNER, "rb") as f:
        d = tomllib.load(f)
    by_path = freepitch.analyze(GRAUPNER, as_frame=False)
    by_dict = freepitch.analyze(d, base_dir=DESIGNS, as_frame=False)
    for k in by_path:
        np.testing.assert_array_equal(by_path[k], by_dict[k], err_msg=k)


def test_sweep_chord_and_pitch_match_analyze_overrides(tmp_path):
    """The sweep's chord_scale / pitch_offset_deg axes and analyze's keywords are the same change."""
    space = {
        "name": "tiny",
        "base": "graupner-cam-10x8.toml",
        "axes": {"chord_scale": [0.9, 1.1], "pitch_offset_deg": [-2.0, 3.0]},
        "operating": {"rpm": 5000.0, "j": "0.1:0.9:0.2"},
    }
    r = freepitch.sweep(space, base_dir=DESIGNS)
    pts = r["points"]
    for (cs, po), rows in pts.groupby(["chord_scale", "pitch_offset_deg"]):
        a = freepitch.analyze(GRAUPNER, j=rows["J"].to_numpy(), chord_scale=cs, pitch_offset_deg=po)
        for col in ("thrust_N", "torque_Nm", "eta", "dbeta_deg"):
            np.testing.assert_allclose(a[col].to_numpy(), rows[col].to_numpy(), rtol=1e-12, atol=1e-12, err_msg=col)


def test_sweep_files_equal_cli(cli, tmp_path):
    space = DESIGNS / "heinzen-graupner-10x8.space.toml"
    cli("sweep", space, "--backend", "cpu", "--out", tmp_path / "cli", "--quiet")
    r = freepitch.sweep(space, backend="cpu", out=tmp_path / "py")
    assert r["backend"] == "backend cpu"
    for name in ("points", "fixed_points", "designs", "pareto"):
        a = (tmp_path / "cli" / f"{name}.csv").read_bytes()
        b = (tmp_path / "py" / f"{name}.csv").read_bytes()
        assert a == b, name
        table = r[name]
        want = read_csv(tmp_path / "cli" / f"{name}.csv")
        assert list(table.columns) == list(want)
        for col in (table.columns[0], "thrust_N" if "thrust_N" in want else table.columns[-1]):
            got = table[col].to_numpy()
            text = want[col]
            if got.dtype.kind == "f":
                want_col = np.array([float(x) if x != "" else np.nan for x in text])
                np.testing.assert_array_equal(got, want_col, err_msg=col)
            else:
                assert list(got) == text, col
    assert len(r["points"]) == 576 * 140  # the main space: 576 designs, J 0.05:7.0:0.05


def test_mission_files_equal_cli(cli, tmp_path):
    aircraft = DESIGNS / "serrano-dep-uav.aircraft.toml"
    design = DESIGNS / "da4052-40mm.toml"
    cli("mission", aircraft, design, "--out", tmp_path / "cli", "--quiet")
    r = freepitch.mission(aircraft, design, out=tmp_path / "py")
    for name in ("mission_points", "mission_designs"):
        assert (tmp_path / "cli" / f"{name}.csv").read_bytes() == (tmp_path / "py" / f"{name}.csv").read_bytes()
    want = read_csv(tmp_path / "cli" / "mission_points.csv")
    assert len(r["points"]) == len(want["design_id"]) > 0
    assert r["summary"]
