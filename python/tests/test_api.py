"""Errors as exceptions with the engine's message, threads, the GIL released during engine calls."""

import threading
import time

import numpy as np
import pytest

import freepitch
from conftest import DESIGNS

GRAUPNER = DESIGNS / "graupner-cam-10x8.toml"


def test_syntax_error_names_file_and_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[geometry]\nblades = two\n')
    with pytest.raises(freepitch.FreepitchError) as e:
        freepitch.analyze(bad, j=[0.5])
    assert f"{bad}:3:" in str(e.value)


def test_missing_file_is_named(tmp_path):
    with pytest.raises(freepitch.FreepitchError, match="nothing-here.toml"):
        freepitch.analyze(tmp_path / "nothing-here.toml", j=[0.5])


def test_bad_settings_are_refused_by_name():
    with pytest.raises(freepitch.FreepitchError, match="static_margin -0.1"):
        freepitch.analyze(GRAUPNER, static_margin=-0.1)
    with pytest.raises(freepitch.FreepitchError, match='unknown setting "chord"'):
        freepitch.analyze(GRAUPNER, chord=1.1)
    with pytest.raises(freepitch.FreepitchError, match="unknown parameter \"diameter\""):
        freepitch.analyze(GRAUPNER, derivatives=["diameter"])
    with pytest.raises(freepitch.FreepitchError, match="at fixed J"):
        freepitch.analyze(GRAUPNER, v=[5.0], derivatives=["rpm"])
    with pytest.raises(freepitch.FreepitchError, match="backend \"tpu\""):
        freepitch.sweep(DESIGNS / "heinzen-graupner-10x8.space.toml", backend="tpu")


def test_overrides_follow_the_clis_rules():
    """One implementation (design::overrides) behind these keywords and analyze's flags
    (tests/cli_analyze.rs checks the same rules by flag): both pivot settings refused, rpm and
    panels within limits.rs's bounds."""
    with pytest.raises(freepitch.FreepitchError, match="give static_margin or pivot_x_over_c, not both"):
        freepitch.analyze(GRAUPNER, j=[0.5], static_margin=0.1, pivot_x_over_c=0.3)
    with pytest.raises(freepitch.FreepitchError, match=r"rpm = 2000000 rpm is outside \[1, 1000000\]"):
        freepitch.analyze(GRAUPNER, j=[0.5], rpm=2e6)
    with pytest.raises(freepitch.FreepitchError, match="panels = 1 must be within 2..2000"):
        freepitch.analyze(GRAUPNER, j=[0.5], panels=1)


def test_dict_design_error_names_the_key():
    with pytest.raises(freepitch.FreepitchError, match="design dict"):
        freepitch.analyze({"name": "x", "geometry": {"blades": 2}}, j=[0.5])


def test_threads_settable_and_results_independent_of_them():
    space = DESIGNS / "heinzen-graupner-10x8.space.toml"
    freepitch.set_threads(1)
    assert freepitch.threads() == 1
    one = freepitch.sweep(space)["designs"]
    freepitch.set_threads(2)
    assert freepitch.threads() == 2
    two = freepitch.sweep(space)["designs"]
    assert one.equals(two)
    freepitch.set_threads(0)


def test_gil_released_while_the_engine_runs():
    """A Python thread keeps running while another is inside a sweep (about a second of work)."""
    space = DESIGNS / "heinzen-graupner-10x8.space.toml"
    freepitch.set_threads(1)
    ticks = []
    done = threading.Event()

    def work():
        freepitch.sweep(space)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    start = time.perf_counter()
    while not done.is_set():
        ticks.append(time.perf_counter() - start)
        time.sleep(0.001)
    t.join()
    freepitch.set_threads(0)
    # With the GIL held for the whole call this loop could not tick until it returned.
    assert len(ticks) > 50, len(ticks)


def test_plain_arrays_without_frames():
    r = freepitch.analyze(GRAUPNER, j=0.5, as_frame=False)
    assert isinstance(r, dict) and r["J"].dtype == np.float64 and r["status"][0] == "ok"
