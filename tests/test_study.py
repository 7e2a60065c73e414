"""The paper's study on a shortened configuration, and the fatigue counting it reports."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from master import fatigue
from master.analysis import ResultsFolder, lowpass

ROOT = Path(__file__).resolve().parents[1]


def test_rainflow_counts_known_histories():
    r, c = fatigue.cycles(np.array([0.0, 10.0, 0.0, 10.0, 0.0, 10.0, 0.0]))
    assert np.isclose(np.sum(c[np.isclose(r, 10.0)]), 3.0)            # three cycles of 10 N (as half cycles)
    t = np.linspace(0.0, 20.0, 20001)
    x = 5.0 * np.sin(2 * np.pi * t) + 0.5 * np.sin(2 * np.pi * 37 * t)
    r, c = fatigue.cycles(x)
    big = r > 8.0
    assert abs(c[big].sum() - 20.0) <= 0.5                             # one large cycle per period
    assert 9.5 < r.max() < 11.5
    # constant amplitude: D = n ΔF^m, so ΔF_eq = ΔF n^(1/m)
    d = fatigue.dropper_fatigue(np.array([[0.0], [4.0], [0.0], [4.0], [0.0]]), exponent=4.0)[0]
    assert np.isclose(d["damage"], 2 * 4.0 ** 4) and np.isclose(d["equivalent_range"], 4.0 * 2 ** 0.25)
    ranges, count = fatigue.exceedance(np.array([1.0, 3.0, 2.0]), np.array([1.0, 0.5, 1.0]))
    assert list(ranges) == [3.0, 2.0, 1.0] and list(count) == [0.5, 1.5, 2.5]


@pytest.fixture(scope="module")
def short_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    res = subprocess.run([sys.executable, "-m", "master", "study", "--duration", "1.6", "--speeds", "300,350",
                          "--kid", "1.5e6,2.1e6,3e6", "--workers", "2", "--out", str(out)],
                         cwd=ROOT, capture_output=True, text=True, env=env, timeout=900)
    assert res.returncode == 0, res.stderr
    return out, res


def test_study_writes_report_and_comparison(short_study):
    out, res = short_study
    data = json.loads((out / "study.json").read_text())
    assert "findings agree with the paper's" in res.stdout
    html = (out / "report.html").read_text()
    for name in ("fig4_middle_dropper", "fig6_contact_force", "fig7_span_droppers", "fig8_spring_stiffness",
                 "fig9_dropper3_speeds", "fig10_dropper4_speeds", "fig11_speed_differences", "fatigue"):
        assert (out / "figures" / f"{name}.png").stat().st_size > 5000
        assert f"figures/{name}.png" in html
    rows = data["comparison"]
    assert len(rows) == 8 and all(r["verdict"] in ("agrees", "DIFFERS") for r in rows)
    for r in rows:                       # every verdict shown in the report, differing ones named
        assert html.count(r["topic"].split(" (")[0]) >= 1
    assert ("differ from the paper's" in html) == any(r["verdict"] == "DIFFERS" for r in rows)
    # 8 runs: 2 speeds x 3 models + 2 stiffnesses (2100 kN/m is the preset's own spring case)
    assert len(list((out / "runs" / "cases").iterdir())) == 8
    cpu = data["cpu_time_s"]
    assert all(cpu[m][v] > 0 for m in cpu for v in cpu[m])


def test_study_numbers_follow_from_the_runs(short_study):
    """Recompute one relative difference and one fatigue figure from the runs' own files."""
    out, _ = short_study
    data = json.loads((out / "study.json").read_text())
    folders = [ResultsFolder.load(p) for p in sorted((out / "runs" / "cases").iterdir())]

    def find(model, speed, k=2.1e6):
        for f in folders:
            sim = f.inputs["simulation"]
            if (sim["dropper_model"], sim["speed_kmh"], f.inputs["catenary"]["droppers"]["spring_stiffness"]) == \
                    (model, speed, k):
                return f
        raise AssertionError((model, speed, k))

    def dropper3(f):
        s = f.series
        j = np.flatnonzero((s["dropper_span"] == 3) & (s["dropper_index"] == 3))[0]
        return lowpass(s["dropper_force"][:, j], float(s["time"][1] - s["time"][0]))

    rod_run = find("rod", 350.0)
    rod, spring = dropper3(rod_run), dropper3(find("spring", 350.0, 3.0e6))
    s = rod_run.series
    raw = s["dropper_force"][:, np.flatnonzero((s["dropper_span"] == 3) & (s["dropper_index"] == 3))[0]]
    assert np.isclose(data["span_droppers"]["3"]["rod"]["mean"], raw.mean(), rtol=0.01)   # the filter keeps the mean
    expect = 100 * (spring.max() - rod.max()) / rod.max()
    assert np.isclose(data["k_id"]["3"]["3e+06"]["max_vs_rod_pct"], expect, rtol=1e-9)
    assert data["middle_dropper"]["rod"]["max_vs_rod_pct"] == 0.0
    fat = {(d["span"], d["index"]): d for d in data["fatigue"]["350.0"]["rod"]}
    r, c = fatigue.cycles(rod)
    keep = r >= 1.0
    assert np.isclose(fat[(3, 3)]["damage"], np.sum(c[keep] * r[keep] ** 5.0), rtol=1e-9)


def test_study_user_mistakes():
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    for args, text in ((["--speeds", "300,-5"], "--speeds"), (["--kid", "abc"], "--kid"),
                       (["--preset", "nowhere"], "preset")):
        res = subprocess.run([sys.executable, "-m", "master", "study", *args, "--out", "/nonexistent/study"],
                             cwd=ROOT, capture_output=True, text=True, env=env, timeout=120)
        assert res.returncode == 2 and text in res.stderr and "Traceback" not in res.stderr
