"""freepitch from Python: the Rust engine's analyze, sweep and mission, with exact derivatives.

Designs, spaces and aircraft are given as file paths or as dicts with the TOML files' keys. Results
are pandas DataFrames when pandas is installed (``as_frame=False`` gives a dict of NumPy arrays).
Every engine call releases the GIL; ``set_threads(n)`` sets the worker threads of later calls.
Errors from the engine are raised as ``FreepitchError`` with the engine's message, which names the
file and line (or the setting) at fault.
"""

from __future__ import annotations

import csv
import json
import os
import tempfile
from typing import Any, Iterable, Mapping, Optional, Sequence, Union

import numpy as np

from . import _core
from ._core import FreepitchError, parameters, set_threads, threads

try:  # pandas is optional
    import pandas as _pd
except ImportError:  # pragma: no cover - exercised only without pandas
    _pd = None

__version__ = _core.__version__
__all__ = [
    "FreepitchError",
    "analyze",
    "design_info",
    "mission",
    "parameters",
    "set_threads",
    "sweep",
    "threads",
]

PathLike = Union[str, "os.PathLike[str]"]
Source = Union[PathLike, Mapping[str, Any]]

#: Columns of ``analyze`` that are not numbers.
_TEXT_COLUMNS = ("status",)


def _json_default(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, os.PathLike):
        return os.fspath(x)
    raise TypeError(f"{type(x).__name__} is not expressible in a design file")


def _toml_text(d: Mapping[str, Any]) -> str:
    return _core.toml_text(json.dumps(d, default=_json_default))


def _source(x: Source, base_dir: Optional[PathLike], what: str) -> tuple[str, Optional[str]]:
    """A path, or (a virtual path in ``base_dir``, the TOML text) for a dict."""
    if isinstance(x, (str, os.PathLike)):
        return os.fspath(x), None
    if isinstance(x, Mapping):
        base = os.fspath(base_dir) if base_dir is not None else os.getcwd()
        return os.path.join(base, f"<{what} dict>"), _toml_text(x)
    raise TypeError(f"{what}: give a file path or a dict with the TOML file's keys, not {type(x).__name__}")


class _AsFile:
    """A dict written as a hidden TOML file in ``base_dir`` (relative paths in it resolve there),
    removed afterwards; a path is passed through."""

    def __init__(self, x: Source, base_dir: Optional[PathLike], suffix: str, what: str):
        self.path, self.text = _source(x, base_dir, what)
        self.suffix = suffix
        self.tmp: Optional[str] = None

    def __enter__(self) -> str:
        if self.text is None:
            return self.path
        fd, self.tmp = tempfile.mkstemp(
            prefix=".freepitch-", suffix=self.suffix, dir=os.path.dirname(self.path)
        )
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(self.text)
        return self.tmp

    def __exit__(self, *exc: object) -> None:
        if self.tmp is not None:
            os.unlink(self.tmp)


def _values(x: Any) -> Optional[list]:
    if x is None:
        return None
    return [float(v) for v in np.atleast_1d(np.asarray(x, dtype=float))]


def _table(columns: Mapping[str, Sequence], as_frame: Optional[bool]):
    arrays = {}
    for k, v in columns.items():
        arrays[k] = np.asarray(v, dtype=str if k in _TEXT_COLUMNS else None)
    if as_frame is None:
        as_frame = _pd is not None
    if as_frame:
        if _pd is None:
            raise ImportError("as_frame=True needs pandas (pip install pandas)")
        return _pd.DataFrame(arrays)
    return arrays


def _read_csv(path: str, as_frame: Optional[bool]):
    """A CSV the engine wrote, each column as float where every value parses (Python's float is
    correctly rounded, so the numbers are the file's exactly), else as text."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    columns: dict[str, Sequence] = {}
    text = []
    for i, name in enumerate(header):
        raw = [r[i] for r in body]
        try:
            columns[name] = [float(x) for x in raw]
        except ValueError:
            columns[name] = raw
            text.append(name)
    arrays = {
        k: np.asarray(v, dtype=str if k in text else float) for k, v in columns.items()
    }
    if as_frame is None:
        as_frame = _pd is not None
    if as_frame:
        if _pd is None:
            raise ImportError("as_frame=True needs pandas (pip install pandas)")
        return _pd.DataFrame(arrays)
    return arrays


def analyze(
    design: Source,
    j: Any = None,
    rpm: Optional[float] = None,
    fixed: bool = False,
    *,
    v: Any = None,
    dbeta_deg: float = 0.0,
    derivatives: Union[None, bool, Iterable[str]] = None,
    as_frame: Optional[bool] = None,
    base_dir: Optional[PathLike] = None,
    **overrides: Any,
):
    """One design along advance ratios ``j`` (or speeds ``v`` in m/s), free (trimmed) or ``fixed``
    at ``dbeta_deg``: the columns of the CLI's ``points.csv``, the same numbers.

    ``overrides`` replace the design's settings: cm0, static_margin, pivot_x_over_c, j_ref,
    straight_chord_fraction, stops_deg=(min, max), panels, chord_scale, pitch_offset_deg, with the
    rules of the CLI's flags (one implementation): static_margin and pivot_x_over_c each place the
    pivot, so giving both is refused.
    ``derivatives`` (a list of names from ``parameters()``, or True for all) adds the columns
    ``d<output>/d<parameter>`` for thrust_N, torque_Nm, power_W, eta and dbeta_deg: exact through
    the trim (implicit function theorem on M_pivot = 0); zero dδβ where the blade rests on a stop
    or is fixed; NaN where the point did not converge. Derivatives with respect to rpm are at fixed
    J (V moves with the rpm), so they need ``j``. A dict design resolves relative files against
    ``base_dir`` (default: the current directory).
    """
    path, text = _source(design, base_dir, "design")
    if derivatives is True:
        names = list(parameters())
    elif derivatives in (None, False):
        names = []
    elif isinstance(derivatives, str):
        names = [derivatives]
    else:
        names = list(derivatives)
    cols = _core.analyze(
        path,
        text,
        j=_values(j),
        v=_values(v),
        rpm=None if rpm is None else float(rpm),
        fixed=bool(fixed),
        dbeta_deg=float(dbeta_deg),
        derivatives=names,
        overrides=overrides,
    )
    return _table(cols, as_frame)


def design_info(design: Source, *, base_dir: Optional[PathLike] = None, **overrides: Any) -> dict:
    """The settings a design runs with after ``overrides``: name, blades, diameter_m, rpm, j,
    v_mps, cm0, static_margin, pivot_x_over_c, j_ref, stops_deg, panels."""
    path, text = _source(design, base_dir, "design")
    return dict(_core.design_info(path, text, overrides))


def sweep(
    space: Source,
    backend: str = "cpu",
    *,
    out: Optional[PathLike] = None,
    distributions: bool = False,
    as_frame: Optional[bool] = None,
    base_dir: Optional[PathLike] = None,
) -> dict:
    """Sweeps a design space (``*.space.toml`` path or dict) on ``backend`` ("cpu", "gpu" or
    "auto"). Writes the CLI's files into ``out`` (a temporary folder, removed, when None) and
    returns {"designs", "points", "fixed_points", "pareto"} as tables, "backend" (the choice
    made and why) and "out"."""
    with _AsFile(space, base_dir, ".space.toml", "space") as path:
        if out is not None:
            return _sweep_into(path, os.fspath(out), backend, distributions, as_frame)
        with tempfile.TemporaryDirectory(prefix="freepitch-sweep-") as tmp:
            result = _sweep_into(path, tmp, backend, distributions, as_frame)
            result["out"] = None
            return result


def _sweep_into(path: str, out: str, backend: str, distributions: bool, as_frame) -> dict:
    note = _core.sweep(path, out, backend=backend, distributions=distributions)
    result: dict = {"backend": note, "out": out}
    for name in ("designs", "points", "fixed_points", "pareto"):
        result[name] = _read_csv(os.path.join(out, f"{name}.csv"), as_frame)
    return result


def mission(
    aircraft: Source,
    designs: Union[Source, Sequence[Source]],
    *,
    out: Optional[PathLike] = None,
    as_frame: Optional[bool] = None,
    base_dir: Optional[PathLike] = None,
) -> dict:
    """Flies each design (design or space files, or dicts) on the aircraft's mission (thrust =
    drag, the rpm trimmed). Writes the CLI's files into ``out`` (a temporary folder when None) and
    returns {"points", "designs"} as tables and "summary" (mission.json)."""
    if isinstance(designs, (str, os.PathLike, Mapping)):
        designs = [designs]
    files = [_AsFile(aircraft, base_dir, ".aircraft.toml", "aircraft")]
    for d in designs:
        is_space = isinstance(d, (str, os.PathLike)) and os.fspath(d).endswith(".space.toml")
        files.append(_AsFile(d, base_dir, ".space.toml" if is_space else ".toml", "design"))
    paths = []
    try:
        for f in files:
            paths.append(f.__enter__())
        if out is not None:
            return _mission_into(paths[0], paths[1:], os.fspath(out), as_frame)
        with tempfile.TemporaryDirectory(prefix="freepitch-mission-") as tmp:
            result = _mission_into(paths[0], paths[1:], tmp, as_frame)
            result["out"] = None
            return result
    finally:
        for f in files[: len(paths)]:
            f.__exit__(None, None, None)


def _mission_into(aircraft: str, designs: list, out: str, as_frame) -> dict:
    _core.mission(aircraft, designs, out)
    with open(os.path.join(out, "mission.json"), encoding="utf-8") as f:
        summary = json.load(f)
    return {
        "points": _read_csv(os.path.join(out, "mission_points.csv"), as_frame),
        "designs": _read_csv(os.path.join(out, "mission_designs.csv"), as_frame),
        "summary": summary,
        "out": out,
    }
