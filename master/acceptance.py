"""The design checks of a run: its contact force and uplift against the criteria of EN 50367 and
EN 50119, one table per pantograph (the trailing pantograph of a double unit often governs).

Each :class:`Check` names its criterion, the value it takes from the run's statistics (the 0–20 Hz
contact force over the pantograph's analysis section, the uplift at the supports of the section
during its passage), the limit, its source, and what is assumed where the standard's figure
depends on what the run does not know (the line's electrification, the steady arms' clearance).
The limits are those the public literature quotes from the standards and the TSI Energy
(4.2.11, 4.2.12); check them against the edition you design to. A check without a limit (no
``catenary.supports.uplift_allowance``) is reported as not assessed, neither passed nor failed.

Contact loss is reported twice: as EN 50318's quantity (the share of samples with F ≤ 0, which a
simulation shows and which must be 0), and as an NQ-like proxy of the measured arcing NQ of
EN 50367 / TSI Energy (the contact-loss intervals of at least 5 ms, EN 50317's shortest arc, in %
of the running time), against the limit of the speed band: 0.1 % at or below 200 km/h, 0.2 %
above, as the literature quotes them (check the edition).

No verdict is given over an analysis section shorter than :data:`MIN_SECTION_SPANS` spans: the
contact force repeats with the span, and its statistics over a part of one depend on where the
part lies; EN 50318's reference model is evaluated over two whole spans (its central ones, as the
literature quotes it: check the edition) and measured NQ over a run of many spans. Below it every
check and the table are "not assessed", with the reason.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any

from master.analysis import pantograph_blocks

#: EN 50367's target mean contact force on AC lines, Fm = a·v² + b (v in km/h), N
FM_TARGET_AC = (0.00097, 70.0)
#: the ratio of σ to Fm the standards allow
SIGMA_RATIO = 0.3
#: EN 50119's maximum contact force on AC lines, N: above and at or below 200 km/h
FMAX_AC_HIGH_SPEED, FMAX_AC = 350.0, 300.0
#: the NQ limits on AC lines, %: above and at or below 200 km/h (as quoted, check the edition)
NQ_AC_HIGH_SPEED, NQ_AC = 0.2, 0.1
#: EN 50119's bound on the train speed as a fraction of the contact wire's wave speed
SPEED_RATIO_MAX = 0.7
#: the shortest analysis section (in spans of the line) over which a verdict is given
MIN_SECTION_SPANS = 2.0
NQ_SOURCE = ("TSI Energy (EU) 1301/2014 4.2.12 / EN 50367, percentage of arcing NQ of arcs of at least 5 ms "
             "(EN 50317), as quoted in the literature: check the edition")


@dataclass(frozen=True)
class Check:
    """One criterion of the acceptance table. ``passed`` is None when it is not assessed."""

    quantity: str
    value: float
    unit: str
    criterion: str
    limit: float | None
    passed: bool | None
    source: str
    assumed: str = ""

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def target_mean_force(speed_kmh: float) -> float:
    """EN 50367's target mean contact force for AC lines at ``speed_kmh``, N."""
    a, b = FM_TARGET_AC
    return a * speed_kmh ** 2 + b


def section_too_short(block: dict[str, Any], span_length: float | None) -> str:
    """Why no verdict is given over ``block``'s analysis section ("" when one is): shorter than
    :data:`MIN_SECTION_SPANS` spans of ``span_length`` (m; None: not checked)."""
    if span_length is None or "analysis_section_m" not in block:
        return ""
    lo, hi = block["analysis_section_m"]
    if hi - lo >= MIN_SECTION_SPANS * span_length - 1e-9:
        return ""
    return (f"not assessed: the analysis section {lo:.0f}-{hi:.0f} m is {hi - lo:.0f} m long, "
            f"{(hi - lo) / span_length:.2f} spans of {span_length:g} m; a verdict needs "
            f"{MIN_SECTION_SPANS:g} spans ({MIN_SECTION_SPANS * span_length:g} m) at least")


def checks(block: dict[str, Any], *, speed_kmh: float, uplift_allowance: float | None,
           speed_ratio: float | None = None, span_length: float | None = None) -> list[Check]:
    """The acceptance table of one pantograph's statistics ``block`` (an entry of summary.json's
    ``pantographs``) at ``speed_kmh``, with the steady arms' ``uplift_allowance`` (m, None: the
    uplift is not checked), the line's ``speed_ratio`` v/c (None: not checked) and its
    ``span_length`` (m; the mean span of a line of unequal spans; None: the section's length is not
    checked). Over a section shorter than :data:`MIN_SECTION_SPANS` spans every check is not
    assessed."""
    cf = block["contact_force"]
    fm, sigma = cf["mean"], cf["std"]
    target = target_mean_force(speed_kmh)
    fmax = FMAX_AC_HIGH_SPEED if speed_kmh > 200.0 else FMAX_AC
    ac = "an AC line (the run does not know the electrification; DC lines have other targets)"
    out = [
        Check("mean contact force Fm", fm, "N", f"≤ 0.00097·v² + 70 = {target:.1f} N", target, fm <= target,
              "EN 50367 / TSI Energy 4.2.11, target mean force for AC lines", ac),
        Check("standard deviation σ", sigma, "N", f"≤ 0.3·Fm = {SIGMA_RATIO * fm:.1f} N", SIGMA_RATIO * fm,
              sigma <= SIGMA_RATIO * fm, "EN 50367 / TSI Energy 4.2.12, σmax = 0.3·Fm at the line speed"),
        Check("statistical minimum Fm − 3σ", cf["stat_min"], "N", "> 0 N", 0.0, cf["stat_min"] > 0.0,
              "EN 50119, the statistical minimum stays positive"),
        Check("statistical maximum Fm + 3σ", cf["stat_max"], "N", f"≤ {fmax:g} N", fmax, cf["stat_max"] <= fmax,
              "EN 50119, maximum contact force", ac + f"; {FMAX_AC:g} N at or below 200 km/h"),
        Check("maximum of the 0–20 Hz force", cf["max"], "N", f"≤ {fmax:g} N", fmax, cf["max"] <= fmax,
              "EN 50119, maximum contact force", ac),
        Check("contact loss (EN 50318)", cf["loss_pct"], "%", "= 0 %", 0.0, cf["loss_pct"] <= 0.0,
              "EN 50318, the percentage of contact loss of the simulation (samples with F ≤ 0)",
              "no loss of contact allowed in the simulation"),
    ]
    nq = cf.get("nq_proxy_pct")
    nq_limit = NQ_AC_HIGH_SPEED if speed_kmh > 200.0 else NQ_AC
    band = "above 200 km/h" if speed_kmh > 200.0 else "at or below 200 km/h"
    nq_assumed = (ac + f"; {NQ_AC:g} % at or below 200 km/h, {NQ_AC_HIGH_SPEED:g} % above; a proxy: contact-loss "
                  "intervals of the raw force of at least 5 ms over the running time of the section, not "
                  "measured arcing")
    if nq is None:
        out.append(Check("NQ-like proxy (loss ≥ 5 ms)", float("nan"), "%", f"≤ {nq_limit:g} % ({band})", nq_limit,
                         None, NQ_SOURCE, "not assessed: a summary written before the proxy"))
    else:
        out.append(Check("NQ-like proxy (loss ≥ 5 ms)", nq, "%", f"≤ {nq_limit:g} % ({band})", nq_limit,
                         nq <= nq_limit, NQ_SOURCE, nq_assumed))
    if speed_ratio is not None:
        out.append(Check("speed ratio v/c", speed_ratio, "", f"< {SPEED_RATIO_MAX:g}", SPEED_RATIO_MAX,
                         speed_ratio < SPEED_RATIO_MAX,
                         "EN 50119, the train speed below 70 % of the contact wire's wave speed c = √(T/ρ), as "
                         "quoted in the literature: check the edition",
                         "c of the contact wire's tension and mass per length"))
    uplift = block.get("uplift_at_support_max")
    if uplift is not None:
        value = 1000.0 * uplift
        if uplift_allowance is None:
            out.append(Check("uplift at the supports", value, "mm", "≤ half the steady arms' allowance", None, None,
                             "EN 50119 / TSI Energy 4.2.12, space for the steady arm's uplift 2·S0",
                             "not assessed: set catenary.supports.uplift_allowance (m)"))
        else:
            half = 500.0 * uplift_allowance
            out.append(Check("uplift at the supports", value, "mm", f"≤ allowance / 2 = {half:.1f} mm", half,
                             value <= half, "EN 50119 / TSI Energy 4.2.12, space for the steady arm's uplift 2·S0",
                             f"the allowance catenary.supports.uplift_allowance = {1000 * uplift_allowance:g} mm"))
    reason = section_too_short(block, span_length)
    if reason:
        out = [replace(c, passed=None, assumed=reason + (f"; {c.assumed}" if c.assumed else "")) for c in out]
    return out


def acceptance(summary: dict[str, Any], *, speed_kmh: float, uplift_allowance: float | None,
               speed_ratio: float | None = None, span_length: float | None = None) -> list[dict[str, Any]]:
    """summary.json's ``acceptance`` block: one entry per pantograph (its index, its ``verdict``,
    "pass", "fails" or "not assessed", with ``pass`` True, False or None, the ``reason`` of a
    table not assessed, and the checks). A table passes when no assessed check fails; it is not
    assessed over a section too short (:func:`section_too_short`)."""
    out = []
    for block in pantograph_blocks(summary):
        rows = checks(block, speed_kmh=speed_kmh, uplift_allowance=uplift_allowance, speed_ratio=speed_ratio,
                      span_length=span_length)
        reason = section_too_short(block, span_length)
        passed = None if reason else all(c.passed is not False for c in rows)
        out.append({"pantograph": block["index"], "pass": passed,
                    "verdict": "not assessed" if reason else ("pass" if passed else "fails"),
                    "reason": reason, "checks": [c.as_dict() for c in rows]})
    return out


def verdict(block: dict[str, Any]) -> str:
    """An ``acceptance`` entry's verdict, "pass", "fails" or "not assessed" (also of a summary
    written before ``verdict`` existed)."""
    if "verdict" in block:
        return str(block["verdict"])
    return "not assessed" if block.get("pass") is None else ("pass" if block["pass"] else "fails")


def indicators(preset: Any) -> dict[str, float]:
    """The line's wave indicators at the run's speed (``indicators`` of summary.json): the contact
    wire's wave speed c = √(T/ρ) (m/s), the speed ratio v/c, the Doppler factor α = (c − v)/(c + v),
    the reflection factor r at a dropper and the amplification r/α. As v/c nears 0.7 and r/α grows
    past about 1, the contact force's σ and the loss of contact grow.

    r is the dropper-junction reflection factor of the pantograph–catenary literature (Poetsch et
    al., "Pantograph/catenary dynamics and control", Vehicle System Dynamics 28 (1997); Kiessling,
    Puschmann, Schmieder, "Contact Lines for Electric Railways", the chapter on wave propagation;
    as quoted, check): at a dropper the contact wire (impedance Z_c = √(T_c·ρ_c)) goes on and is
    tied to the messenger (Z_m = √(T_m·ρ_m)), which runs both ways, so a wave coming along the
    contact wire meets Z_c + 2·Z_m and is reflected by (Z_c − (Z_c + 2·Z_m))/(Z_c + (Z_c + 2·Z_m))
    = −Z_m/(Z_c + Z_m), with its sign inverted; ``reflection_coefficient`` is its magnitude
    Z_m/(Z_c + Z_m). (The (Z_c − Z_m)/(Z_c + Z_m) of two wires joined end to end does not occur in
    a catenary.)"""
    cw, mw = preset.catenary.contact_wire, preset.catenary.messenger_wire
    c = (cw.tension / cw.mass_per_length) ** 0.5
    v = preset.simulation.speed
    z_c, z_m = (cw.tension * cw.mass_per_length) ** 0.5, (mw.tension * mw.mass_per_length) ** 0.5
    alpha = (c - v) / (c + v)
    r = z_m / (z_c + z_m)                  # the magnitude of the reflection at a dropper
    return {"wave_speed_m_s": c, "wave_speed_kmh": 3.6 * c, "speed_ratio": v / c, "doppler_factor": alpha,
            "reflection_coefficient": r, "amplification": r / alpha if alpha > 0 else float("inf")}
