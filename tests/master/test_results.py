"""One results contract: a run's folder has the same files, series, shapes and summary keys whichever
solver produced it, and the co-simulation's numbers are the monolithic solver's."""
import json

import numpy as np
import pytest

from master.cosim import CouplingOptions
from master.run import SolverOptions, run_case
from tests.helpers import CASE, short_line

pytestmark = pytest.mark.fmu


def _keys(value, prefix=""):
    """Every key path of a JSON value (list items by their first element's keys)."""
    if isinstance(value, dict):
        return {k for key, v in value.items() for k in ({prefix + key} | _keys(v, prefix + key + "."))}
    if isinstance(value, list) and value and isinstance(value[0], dict):
        return _keys(value[0], prefix + "[]")
    return set()


def test_both_solvers_write_the_same_results_folder(tmp_path):
    preset = short_line(spans=5, **{**CASE, "simulation.duration": 1.0, "simulation.output_step": 1e-3})
    folders = {"mono": tmp_path / "mono", "cosim": tmp_path / "cosim"}
    run_case(preset, options=SolverOptions(monolithic=True), out=folders["mono"])
    run_case(preset, options=SolverOptions(coupling=CouplingOptions(), build_dir=tmp_path / "fmus"),
             out=folders["cosim"])
    files = {name: sorted(p.name for p in f.iterdir()) for name, f in folders.items()}
    assert files["mono"] == files["cosim"] == [".pantocat-results", "contact.csv", "inputs.toml", "summary.json",
                                               "timeseries.npz"]
    series = {name: dict(np.load(f / "timeseries.npz")) for name, f in folders.items()}
    assert series["mono"].keys() == series["cosim"].keys()
    for key, mono in series["mono"].items():
        cosim = series["cosim"][key]
        assert mono.shape == cosim.shape and mono.dtype == cosim.dtype, key
        assert np.allclose(mono, cosim, rtol=1e-6, atol=1e-6 * max(1.0, float(np.abs(mono).max()))), key
    assert series["mono"]["time"].size == 1001                      # every output_step
    summaries = {name: json.loads((f / "summary.json").read_text()) for name, f in folders.items()}
    solver_keys = {"inputs.coupling", "inputs.exchange_period_s", "inputs.iterations"}
    assert _keys(summaries["mono"]) == _keys(summaries["cosim"]) - solver_keys
    assert summaries["mono"]["inputs"]["solver"] == "monolithic"
    assert summaries["cosim"]["inputs"]["exchange_period_s"] == preset.simulation.time_step
    assert (folders["mono"] / "inputs.toml").read_text() == (folders["cosim"] / "inputs.toml").read_text()


def test_retension_impacts_are_the_peaks_after_each_slack_interval():
    from master.analysis import RETENSION_WINDOW, dropper_statistics
    dt = 1e-3
    time = dt * np.arange(200)
    force = np.full(200, 100.0)
    force[50:60] = 0.0                      # slack, then an impact of 400 N 3 ms after re-tensioning
    force[63] = 400.0
    force[120:125] = 0.0                    # slack, then a peak of 300 N beyond the window: not counted
    force[125 + int(RETENSION_WINDOW / dt) + 5] = 300.0
    stats = dropper_statistics(time, force[:, None], np.array([100.0]))[0]
    assert stats["slack_intervals"] == 2 and stats["slack_time"] == pytest.approx(0.015)
    assert stats["retension_peaks"] == [400.0, 100.0] and stats["retension_peak_max"] == 400.0
