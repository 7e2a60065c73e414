"""The acceptance table of a run (master/acceptance.py): each check against its limit, the checks
not assessed, the wave indicators, and the table in summary.json and in what ``run`` prints."""
import pytest

from master.acceptance import MIN_SECTION_SPANS, acceptance, checks, indicators, target_mean_force
from master.console import acceptance_lines
from models.presets import load_preset

GOOD = {"index": 1, "contact_force": {"mean": 180.0, "std": 36.0, "stat_max": 288.0, "stat_min": 72.0,
                                      "max": 260.0, "min": 100.0, "loss_pct": 0.0, "nq_proxy_pct": 0.0},
        "uplift_at_support_max": 0.062, "analysis_section_m": [100.0, 400.0]}


def _by_name(rows):
    return {c.quantity: c for c in rows}


def test_the_en50367_target_mean_force_for_ac_lines():
    assert target_mean_force(350.0) == pytest.approx(0.00097 * 350 ** 2 + 70)      # 188.8 N
    assert target_mean_force(300.0) == pytest.approx(157.3)


def test_a_good_run_passes_every_check_and_the_uplift_needs_an_allowance():
    rows = _by_name(checks(GOOD, speed_kmh=350.0, uplift_allowance=None))
    assert all(c.passed for q, c in rows.items() if q != "uplift at the supports")
    uplift = rows["uplift at the supports"]
    assert uplift.passed is None and uplift.limit is None and "uplift_allowance" in uplift.assumed
    assert _by_name(checks(GOOD, speed_kmh=350.0, uplift_allowance=0.15))["uplift at the supports"].passed
    tight = _by_name(checks(GOOD, speed_kmh=350.0, uplift_allowance=0.12))["uplift at the supports"]
    assert tight.passed is False and tight.limit == pytest.approx(60.0)             # 62 mm > 120 mm / 2


@pytest.mark.parametrize("change, failing", [
    ({"mean": 200.0}, "mean contact force Fm"),
    ({"std": 60.0}, "standard deviation σ"),
    ({"stat_min": -5.0}, "statistical minimum Fm − 3σ"),
    ({"stat_max": 360.0}, "statistical maximum Fm + 3σ"),
    ({"max": 351.0}, "maximum of the 0–20 Hz force"),
    ({"loss_pct": 0.05}, "contact loss (EN 50318)"),
    ({"nq_proxy_pct": 0.25}, "NQ-like proxy (loss ≥ 5 ms)"),
])
def test_each_check_fails_past_its_limit(change, failing):
    block = {**GOOD, "contact_force": {**GOOD["contact_force"], **change}}
    rows = _by_name(checks(block, speed_kmh=350.0, uplift_allowance=0.15))
    failed = {q for q, c in rows.items() if c.passed is False}
    assert failed == {failing}


def test_the_maximum_force_limit_is_lower_at_200_kmh_and_below():
    block = {**GOOD, "contact_force": {**GOOD["contact_force"], "mean": 100.0, "std": 25.0, "stat_max": 320.0}}
    assert _by_name(checks(block, speed_kmh=350.0, uplift_allowance=None))["statistical maximum Fm + 3σ"].passed
    assert not _by_name(checks(block, speed_kmh=200.0, uplift_allowance=None))["statistical maximum Fm + 3σ"].passed


def test_one_table_per_pantograph_and_its_lines():
    trailing = {**GOOD, "index": 2, "contact_force": {**GOOD["contact_force"], "std": 70.0}}
    summary = {"contact_force": GOOD["contact_force"], "uplift_at_support_max": 0.062, "analysis_section_m": [0, 1],
               "spans": [], "pantographs": [GOOD, trailing]}
    blocks = acceptance(summary, speed_kmh=350.0, uplift_allowance=None)
    assert [b["pantograph"] for b in blocks] == [1, 2]
    assert blocks[0]["pass"] and not blocks[1]["pass"]          # a check not assessed does not fail a table
    lines = acceptance_lines({"acceptance": blocks})
    assert "acceptance (leading pantograph): pass" in lines and "acceptance (pantograph 2): FAILS" in lines
    assert any(line.strip().startswith("FAIL") and "standard deviation" in line for line in lines)
    assert any(line.strip().startswith("n/a") for line in lines)
    assert acceptance_lines({}) == []                            # a summary written before the table


def test_a_run_writes_and_prints_its_acceptance_table(tmp_path):
    import json

    from master.console import format_summary
    from master.results import write_results
    from models.coupling.monolithic import MonolithicSolver
    from tests.helpers import CASE, short_line
    preset = short_line(spans=5, **{**CASE, "simulation.duration": 2.6, "simulation.start_position": 10.0,
                                    "catenary.supports.uplift_allowance": 0.3})
    summary = write_results(MonolithicSolver(preset).run(), tmp_path / "run")
    on_disk = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert on_disk["acceptance"] == summary["acceptance"]
    table = {c["quantity"]: c for c in summary["acceptance"][0]["checks"]}
    cf = summary["contact_force"]
    assert table["mean contact force Fm"]["value"] == cf["mean"]
    assert table["mean contact force Fm"]["passed"] == (cf["mean"] <= target_mean_force(300.0))
    assert table["uplift at the supports"]["limit"] == pytest.approx(150.0)
    lo, hi = summary["analysis_section_m"]
    assert hi - lo >= MIN_SECTION_SPANS * 60.0                   # long enough for a verdict
    assert summary["acceptance"][0]["verdict"] in ("pass", "fails") and not summary["acceptance"][0]["reason"]
    assert table["NQ-like proxy (loss ≥ 5 ms)"]["value"] == cf["nq_proxy_pct"]
    assert table["speed ratio v/c"]["value"] == pytest.approx(summary["indicators"]["speed_ratio"])
    assert "acceptance:" in format_summary(summary, tmp_path / "run")


def test_the_nq_proxy_limit_follows_the_speed_band():
    block = {**GOOD, "contact_force": {**GOOD["contact_force"], "nq_proxy_pct": 0.15}}
    high = _by_name(checks(block, speed_kmh=250.0, uplift_allowance=None))["NQ-like proxy (loss ≥ 5 ms)"]
    low = _by_name(checks(block, speed_kmh=200.0, uplift_allowance=None))["NQ-like proxy (loss ≥ 5 ms)"]
    assert high.limit == 0.2 and high.passed is True
    assert low.limit == 0.1 and low.passed is False
    assert "check the edition" in high.source and "5 ms" in high.source
    loss = _by_name(checks(block, speed_kmh=250.0, uplift_allowance=None))["contact loss (EN 50318)"]
    assert loss.passed is True and "EN 50318" in loss.source     # the EN 50318 quantity, no NQ in it
    old = {**GOOD, "contact_force": {k: v for k, v in GOOD["contact_force"].items() if k != "nq_proxy_pct"}}
    assert _by_name(checks(old, speed_kmh=250.0, uplift_allowance=None))["NQ-like proxy (loss ≥ 5 ms)"].passed is None


def test_seed_350_at_400_kmh_fails_v_below_0_7_c():
    at_400 = indicators(load_preset("seed-350").replace(**{"simulation.speed_kmh": 400.0}))
    assert at_400["speed_ratio"] == pytest.approx(0.745, abs=0.001)
    row = _by_name(checks(GOOD, speed_kmh=400.0, uplift_allowance=None,
                          speed_ratio=at_400["speed_ratio"]))["speed ratio v/c"]
    assert row.passed is False and row.limit == 0.7 and "EN 50119" in row.source
    at_350 = indicators(load_preset("seed-350"))
    assert _by_name(checks(GOOD, speed_kmh=350.0, uplift_allowance=None,
                           speed_ratio=at_350["speed_ratio"]))["speed ratio v/c"].passed is True
    assert "speed ratio v/c" not in _by_name(checks(GOOD, speed_kmh=350.0, uplift_allowance=None))


@pytest.mark.parametrize("name", ["seed-350", "en50318-2002", "stitched"])
def test_the_reflection_factor_is_that_at_a_dropper(name):
    preset = load_preset(name)
    cw, mw = preset.catenary.contact_wire, preset.catenary.messenger_wire
    z_c, z_m = (cw.tension * cw.mass_per_length) ** 0.5, (mw.tension * mw.mass_per_length) ** 0.5
    ind = indicators(preset)
    assert ind["reflection_coefficient"] == pytest.approx(z_m / (z_c + z_m))
    assert 0.4 < ind["reflection_coefficient"] < 0.5
    assert ind["amplification"] == pytest.approx(ind["reflection_coefficient"] / ind["doppler_factor"])


def test_seed_350_amplification_at_350_kmh():
    assert indicators(load_preset("seed-350"))["amplification"] == pytest.approx(2.03, abs=0.01)


@pytest.mark.parametrize("section", [[100.0, 170.0], [100.0, 119.0]])
def test_a_section_shorter_than_two_spans_gives_no_verdict(section):
    bad = {**GOOD, "analysis_section_m": section, "contact_force": {**GOOD["contact_force"], "std": 70.0}}
    rows = checks(bad, speed_kmh=350.0, uplift_allowance=0.15, speed_ratio=0.745, span_length=45.0)
    assert all(c.passed is None and c.assumed.startswith("not assessed: the analysis section") for c in rows)
    summary = {"contact_force": bad["contact_force"], "uplift_at_support_max": 0.062, "analysis_section_m": section,
               "spans": [], "pantographs": [bad]}
    block, = acceptance(summary, speed_kmh=350.0, uplift_allowance=0.15, speed_ratio=0.745, span_length=45.0)
    assert block["pass"] is None and block["verdict"] == "not assessed" and "2 spans" in block["reason"]
    lines = acceptance_lines({"acceptance": [block]})
    assert lines[0].startswith("acceptance: not assessed (the analysis section")
    assert not any(line.strip().startswith(("pass", "FAIL")) for line in lines)
    assert all(line.strip().startswith("n/a") for line in lines[1:])
    # two spans exactly give a verdict
    long = {**GOOD, "analysis_section_m": [100.0, 100.0 + MIN_SECTION_SPANS * 45.0]}
    summary = {**summary, "pantographs": [long]}
    assert acceptance(summary, speed_kmh=350.0, uplift_allowance=0.15, span_length=45.0)[0]["verdict"] == "pass"
