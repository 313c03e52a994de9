"""``blower-model balance``: the unbalance per balancing plane from a log's 1X phasors, and the
trial-weight cross-check. The command layer: it reads logs (``monitor.log_phasors``, imported only
here and only when the command runs) and formats; the numerics are ``model.balance``.

Rows used: every 1X sample with a phase of every rotor sensor in the log, taken at

- every steady speed of the log at or above ``MIN_BALANCING_SPEED_FRACTION`` x the working speed
  (default), or only those within ``SPEED_MATCH`` of ``--speed-rpm``; or
- with ``--run-up``, every sample at or above that speed (a run-up or coast-down, transient).

Each row's coefficients are the model's at the row's own speed (rounded to 0.1 rpm, so a steady
stretch costs a few dozen TMM speeds), so a slightly wandering steady speed costs no accuracy.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from .balance import (MIN_BALANCING_SPEED_FRACTION, MIN_STEADY_DURATION_S,
                      STEADY_TOLERANCE_FRACTION, STEADY_TOLERANCE_RPM, STEADY_WINDOW_S, BalanceInputError,
                      heavy_spot_angle_deg, least_squares_unbalance, plane_results, row_weights, rows_in, steady_speeds,
                      stretch_of, trial_weight_influence, MAX_DISAGREEMENT_SIGMA, LeastSquaresUnbalance,
                      disagreement, fit_summary, fit_warnings)
from .influence import influence_coefficients
from .phase import QUANTITY_UNITS, phase_lag_deg, quantity_factor
from .reading_args import DEFAULT_BALANCE_GRADE_MM_S, TrialRun, sigmas_from_args
from .reading_noise import default_sigmas
from .response import plane_mass_shares_kg
from .rotor import Rotor
from .units import rpm_to_rad_s

#: A steady speed matches ``--speed-rpm`` (or a trial run's speed the reference's) within this
#: fraction of it, at least ``SPEED_MATCH_RPM``.
SPEED_MATCH = 0.01
SPEED_MATCH_RPM = 20.0
#: Speeds of the rows are rounded to this [rpm] before the TMM is evaluated at them.
SPEED_ROUNDING_RPM = 0.1


def _matches(a_rpm: float, b_rpm: float) -> bool:
    return abs(a_rpm - b_rpm) <= max(SPEED_MATCH_RPM, SPEED_MATCH * abs(b_rpm))


@dataclass(frozen=True)
class Rows:
    """The selected 1X rows: rotor sensor index, speed [rpm], measured phasor, and what was used."""

    sensor: np.ndarray
    speed_rpm: np.ndarray
    measured: np.ndarray
    mode: str
    speeds_used_rpm: list[float]
    warnings: list[str]
    #: (n,) label of the row's speed: its steady stretch, or its ``SPEED_MATCH`` bin in a run-up;
    #: rows of one sensor and one label are repeated readings of one thing (the lack-of-fit groups)
    speed_group: np.ndarray
    #: rows of the log at other speeds for the consistency check (``balance``): the transient rows in
    #: steady mode, the steady ones in run-up mode (None: none)
    other: "Rows | None" = None

    def groups(self) -> np.ndarray:
        """(n,) one label per (sensor, speed group)."""
        return np.unique(np.stack([self.sensor, self.speed_group]), axis=1, return_inverse=True)[1].reshape(-1)


def select_rows(rotor: Rotor, phasors, speed_rpm: float | None = None, run_up: bool = False) -> Rows:
    """The rows of ``phasors`` (``monitor.log_phasors.LogPhasors``) to balance from (module docstring)."""
    names = [s.name for s in rotor.sensors]
    warnings = []
    unknown = [n for n in phasors.sensor_names if n not in names]
    if unknown:
        warnings.append(f"sensors not in the rotor file, left out: {', '.join(unknown)}")
    known = np.array([n in names for n in phasors.sensor_names], dtype=bool)
    if not known.any():
        raise BalanceInputError(f"{phasors.source}: none of the log's sensors ({', '.join(phasors.sensor_names)}) is in "
                                f"the rotor file {rotor.source} ({', '.join(names) or 'no sensors'})")
    to_rotor = np.array([names.index(n) if n in names else -1 for n in phasors.sensor_names], dtype=np.int64)
    keep = known[phasors.sensor_index]
    floor_rpm = MIN_BALANCING_SPEED_FRACTION * rotor.working_speed_rpm
    fast = phasors.speed_rpm >= floor_rpm
    stretches = steady_speeds(phasors.speed_timestamp_ns, phasors.speed_stream_rpm, min_speed_rpm=floor_rpm)
    stretch = stretch_of(phasors.timestamp_ns, stretches)
    speed_bin = _speed_bins(phasors.speed_rpm)

    def rows(mask, mode, used, group, other=None) -> Rows:
        return Rows(to_rotor[phasors.sensor_index[mask]], phasors.speed_rpm[mask], phasors.phasor[mask], mode, used,
                    warnings, group[mask], other)

    if run_up:
        keep &= fast
        if speed_rpm is not None:
            raise BalanceInputError("--run-up uses the whole run; it does not go with --speed-rpm")
        used = sorted({float(v) for v in np.round(phasors.speed_rpm[keep])})
        mode = "run-up"
        other_mask, other_mode, other_group = keep & (stretch >= 0), "steady", stretch
    else:
        other_mask, other_mode, other_group = keep & fast & (stretch < 0), "run-up", speed_bin
        if not stretches:
            raise BalanceInputError(
                f"{phasors.source}: the speed never stays steady (within {100 * STEADY_TOLERANCE_FRACTION:g} % or "
                f"{STEADY_TOLERANCE_RPM:g} rpm per {STEADY_WINDOW_S:g} s, for {MIN_STEADY_DURATION_S:g} s) above "
                f"{floor_rpm:g} rpm: no steady speed to balance at; pass --run-up to use the whole run")
        if speed_rpm is not None:
            near = [s for s in stretches if _matches(s.speed_rpm, speed_rpm)]
            if not near:
                raise BalanceInputError(f"{phasors.source}: no steady speed near --speed-rpm {speed_rpm:g} (steady speeds in "
                                        f"the log: {', '.join(f'{s.speed_rpm:.0f}' for s in stretches)} rpm)")
            stretches = near
        keep &= rows_in(phasors.timestamp_ns, stretches)
        used = [round(s.speed_rpm, 1) for s in stretches]
        mode = "steady"
    if not keep.any():
        raise BalanceInputError(f"{phasors.source}: no 1X reading with a phase at the speeds selected ({mode})")
    other = rows(other_mask, other_mode, [], other_group) if other_mask.any() else None
    return rows(keep, mode, used, speed_bin if run_up else stretch, other)


def _speed_bins(speed_rpm) -> np.ndarray:
    """(n,) bin of each speed, ``SPEED_MATCH`` wide in log speed: readings of one sensor in one bin
    differ only by the speed noise (one reading repeated)."""
    return np.round(np.log(np.maximum(np.asarray(speed_rpm), 1.0)) / np.log1p(SPEED_MATCH)).astype(np.int64)


def coefficient_rows(rotor: Rotor, sensor: np.ndarray, speed_rpm: np.ndarray, planes=None) -> np.ndarray:
    """(n, n_planes) the model's influence coefficients of each row's sensor at its speed."""
    rounded = np.round(np.asarray(speed_rpm) / SPEED_ROUNDING_RPM) * SPEED_ROUNDING_RPM
    unique, inverse = np.unique(rounded, return_inverse=True)
    ic = influence_coefficients(rotor, unique, planes)
    return ic.coefficients[sensor, :, inverse]


def _require_independent_readings(rotor: Rotor, rows: Rows, planes) -> None:
    """Refuse data with fewer independent readings than planes: readings of one sensor at speeds
    within ``SPEED_MATCH`` of each other are one reading repeated (the coefficients differ only by
    the speed noise, which would make the least squares look determined when it is not)."""
    independent = np.unique(np.stack([rows.sensor, _speed_bins(rows.speed_rpm)]), axis=1).shape[1]
    if independent < len(planes):
        seen = sorted({rotor.sensors[i].name for i in np.unique(rows.sensor)})
        raise BalanceInputError(
            f"rank-deficient: {independent} independent 1X reading(s) ({len(seen)} sensor(s): {', '.join(seen)}; "
            f"speeds {', '.join(f'{v:.0f}' for v in rows.speeds_used_rpm[:5])} rpm) for {len(planes)} planes "
            f"({', '.join(repr(p.name) for p in planes)}): the planes cannot be told apart; add a sensor or a steady "
            "speed, or use --run-up")


def _acceleration_scale(rotor: Rotor, sensor: np.ndarray, speed_rpm: np.ndarray) -> np.ndarray:
    """|acceleration / own quantity| of each row: converts a residual to m/s^2."""
    w = rpm_to_rad_s(speed_rpm)
    out = np.empty(sensor.size)
    for i, s in enumerate(rotor.sensors):
        rows = sensor == i
        out[rows] = np.abs(quantity_factor("acceleration", w[rows]) / quantity_factor(s.quantity, w[rows]))
    return out


def _fit(rotor: Rotor, rows: Rows, planes, noise) -> LeastSquaresUnbalance:
    h = coefficient_rows(rotor, rows.sensor, rows.speed_rpm)
    return least_squares_unbalance(h, rows.measured, row_weights(rows.measured, rows.sensor), [p.name for p in planes],
                                   groups=rows.groups(), sigma_amplitude_rel=noise[0], sigma_phase_rad=noise[1])


def _consistency(rotor: Rotor, rows: Rows, fit, planes, noise) -> tuple[dict | None, list[str]]:
    """The same fit on the log's other rows (steady against run-up, ``Rows.other``) and how far the
    two estimates differ per plane (``model.balance.disagreement``); (None, []) when the other rows
    cannot give an estimate of their own."""
    other = rows.other
    if other is None or np.unique(np.stack([other.sensor, _speed_bins(other.speed_rpm)]), axis=1).shape[1] < len(planes):
        return None, []
    try:
        fit_b = _fit(rotor, other, planes, noise)
    except BalanceInputError:
        return None, []
    sigma = disagreement(fit, fit_b)
    report = {"other": other.mode, "readings": int(other.sensor.size),
              "planes": [{"name": p.name, "unbalance_kg_m": float(abs(u)), "angle_deg": float(heavy_spot_angle_deg(u)),
                          "uncertainty_kg_m": float(s), "difference_sigma": float(d)}
                         for p, u, s, d in zip(planes, fit_b.unbalance_kg_m, fit_b.uncertainty_kg_m, sigma)]}
    bad = [f"{p.name} {d:.1f} sigma" for p, d in zip(planes, sigma) if d > MAX_DISAGREEMENT_SIGMA]
    warnings = [f"the {rows.mode} and {other.mode} readings of this log give different unbalances ({', '.join(bad)} "
                f"apart, more than {MAX_DISAGREEMENT_SIGMA:g}): the model's speed dependence does not match the machine; "
                "calibrate it (blower-model calibrate)"] if bad else []
    return report, warnings


def balance(rotor: Rotor, phasors, speed_rpm: float | None = None, run_up: bool = False,
            grade_mm_s: float | None = None, noise: tuple[float, float] | None = None) -> dict:
    """The ``balance`` result (JSON-ready; README "Balancing") from a log's phasors; ``noise`` is
    ``(sigma_amplitude_rel, sigma_phase_rad)`` of a 1X reading (default ``model.reading_noise``)."""
    noise = noise or default_sigmas()
    rows = select_rows(rotor, phasors, speed_rpm, run_up)
    planes = rotor.balancing_planes
    if not planes:
        raise BalanceInputError(f"{rotor.source}: no balancing plane (no [[disk]] and no [[balancing_plane]])")
    _require_independent_readings(rotor, rows, planes)
    fit = _fit(rotor, rows, planes, noise)
    grade = grade_mm_s or getattr(phasors, "balance_grade_mm_s", None) or DEFAULT_BALANCE_GRADE_MM_S
    masses = plane_mass_shares_kg(rotor, planes)
    n_service = rotor.working_speed_rpm
    out_planes = plane_results(fit.unbalance_kg_m, fit.uncertainty_kg_m, [p.name for p in planes],
                               [p.position_m for p in planes], [p.radius_m for p in planes], masses, grade, n_service)
    warnings = list(rows.warnings) + fit_warnings(fit)
    for p, unc in zip(out_planes, fit.uncertainty_kg_m):
        if unc > p["unbalance_kg_m"]:
            warnings.append(f"plane {p['name']!r}: the 1-sigma uncertainty {unc:.3g} kg m exceeds the estimate; "
                            "the data barely see this plane")
    consistency, disagree = _consistency(rotor, rows, fit, planes, noise)
    warnings += disagree
    residual_m_s2 = np.abs(fit.residual) * _acceleration_scale(rotor, rows.sensor, rows.speed_rpm)
    return {
        "planes": out_planes,
        "residual_rms_m_s2": float(np.sqrt(np.mean(residual_m_s2**2))),
        "speeds_used_rpm": rows.speeds_used_rpm,
        "asset": rotor.name, "log": str(phasors.source), "mode": rows.mode, "readings_used": int(rows.sensor.size),
        "sensors_used": sorted({rotor.sensors[i].name for i in np.unique(rows.sensor)}),
        "grade_mm_s": float(grade), "service_speed_rpm": float(n_service),
        "condition_number": fit.condition_number, "degrees_of_freedom": fit.dof,
        "fit": fit_summary(fit) | {"noise": {"amplitude_pct": 100.0 * noise[0], "phase_deg": math.degrees(noise[1])}},
        "consistency": consistency,
        "weighting": "amplitude and phase residuals of each reading over its stated noise x max(|reading|, 1 % of "
                     "its sensor's largest): relative error",
        "warnings": warnings,
    }


# -- trial weights --------------------------------------------------------------------------------
def steady_readings(rotor: Rotor, phasors, speed_rpm: float) -> np.ndarray:
    """(n_sensors,) mean complex reading of each rotor sensor over the log's steady stretches at
    ``speed_rpm`` (NaN for a sensor with no reading there). Raises when the log has no such speed."""
    floor_rpm = MIN_BALANCING_SPEED_FRACTION * rotor.working_speed_rpm
    near = [s for s in steady_speeds(phasors.speed_timestamp_ns, phasors.speed_stream_rpm, min_speed_rpm=floor_rpm)
            if _matches(s.speed_rpm, speed_rpm)]
    if not near:
        raise BalanceInputError(f"{phasors.source}: no steady speed near {speed_rpm:.0f} rpm, the balancing speed "
                                "of the reference run")
    mask = rows_in(phasors.timestamp_ns, near)
    out = np.full(len(rotor.sensors), np.nan, dtype=complex)
    for i, s in enumerate(rotor.sensors):
        if s.name in phasors.sensor_names:
            rows = mask & phasors.for_sensor(s.name)
            if rows.any():
                out[i] = phasors.phasor[rows].mean()
    return out


def trial_weight_check(rotor: Rotor, reference, trials: list[tuple[TrialRun, object]], speeds_rpm: list[float]) -> dict:
    """Influence coefficients from trial runs (``model.balance.trial_weight_influence``) at each
    steady speed of the reference, beside the model's, and the unbalance they give."""
    planes = {p.name: p for p in rotor.balancing_planes}
    used_planes = []
    for run, _ in trials:
        if run.plane not in planes:
            raise BalanceInputError(f"--trial plane {run.plane!r}: no such balancing plane "
                                    f"(the rotor's: {', '.join(planes)})")
        if run.plane in used_planes:
            raise BalanceInputError(f"--trial plane {run.plane!r} given twice: one trial run per plane")
        used_planes.append(run.plane)
    plane_list = tuple(planes[name] for name in used_planes)
    t = np.array([run.mass_kg * planes[run.plane].radius_m * np.exp(1j * np.radians(run.angle_deg)) for run, _ in trials])
    model = influence_coefficients(rotor, np.array(speeds_rpm), plane_list).coefficients  # (s, p, n)
    coefficients, estimates = [], []
    for k, n in enumerate(speeds_rpm):
        q0 = steady_readings(rotor, reference, n)
        qj = np.stack([steady_readings(rotor, log, n) for _, log in trials], axis=1)
        h = trial_weight_influence(q0, qj, t)
        seen = np.all(np.isfinite(h), axis=1)
        for i, s in enumerate(rotor.sensors):
            for j, p in enumerate(plane_list):
                if not seen[i]:
                    continue
                hm = model[i, j, k]
                coefficients.append({
                    "speed_rpm": float(n), "sensor": s.name, "plane": p.name, "unit": QUANTITY_UNITS[s.quantity] + " per kg m",
                    "trial": {"amplitude": float(abs(h[i, j])), "phase_deg": float(phase_lag_deg(h[i, j]))},
                    "model": {"amplitude": float(abs(hm)), "phase_deg": float(phase_lag_deg(hm))},
                    "amplitude_ratio": float(abs(h[i, j]) / abs(hm)) if hm != 0 else None,
                    "phase_difference_deg": float((phase_lag_deg(h[i, j]) - phase_lag_deg(hm) + 180.0) % 360.0 - 180.0),
                })
        if seen.sum() >= len(plane_list):
            u, *_ = np.linalg.lstsq(h[seen], q0[seen], rcond=None)
            estimates.append({"speed_rpm": float(n), "planes": [
                {"name": p.name, "unbalance_kg_m": float(abs(u[j])), "angle_deg": float(heavy_spot_angle_deg(u[j]))}
                for j, p in enumerate(plane_list)]})
    return {"method": "influence coefficients from trial weights, H = (Q_trial - Q_ref) / T",
            "trials": [{"plane": r.plane, "mass_kg": r.mass_kg, "angle_deg": r.angle_deg, "log": r.log,
                        "radius_m": planes[r.plane].radius_m} for r, _ in trials],
            "coefficients": coefficients, "unbalance": estimates}


# -- output ---------------------------------------------------------------------------------------
def format_table(result: dict) -> str:
    """The readable table of ``blower-model balance`` without ``--json`` (masses in g, unbalance g mm)."""
    lines = [f"{result['asset']}: {len(result['planes'])} plane(s) from {result['readings_used']} 1X readings "
             f"({', '.join(result['sensors_used'])}), {result['mode']} at "
             + (", ".join(f"{v:.0f}" for v in result["speeds_used_rpm"]) if result["mode"] == "steady"
                else f"{min(result['speeds_used_rpm']):.0f}..{max(result['speeds_used_rpm']):.0f}") + " rpm; "
             f"ISO 21940-11 G{result['grade_mm_s']:g} at {result['service_speed_rpm']:.0f} rpm"]
    head = (f"{'plane':<12} {'unbalance':>11} {'angle':>6} {'+/- (1s)':>10} {'permissible':>11} {'ratio':>6} "
            f"{'grade':>6}   correction")
    lines += [head, f"{'':<12} {'g mm':>11} {'deg':>6} {'g mm':>10} {'g mm':>11} {'':>6} {'mm/s':>6}"]
    for p in result["planes"]:
        c = p["correction"]
        lines.append(f"{p['name']:<12} {p['unbalance_kg_m'] * 1e6:>11.0f} {p['angle_deg']:>6.1f} "
                     f"{p['uncertainty_kg_m'] * 1e6:>10.0f} {p['permissible_kg_m'] * 1e6:>11.0f} "
                     f"{p['ratio_to_permissible']:>6.2f} {p['equivalent_grade_mm_s']:>6.1f}   "
                     f"{c['mass_kg'] * 1e3:.1f} g at {c['radius_m'] * 1e3:.0f} mm, {c['angle_deg']:.1f} deg")
    lines.append(f"residual r.m.s. {result['residual_rms_m_s2']:.3g} m/s^2; condition number "
                 f"{result['condition_number']:.3g}; angles from the keyphasor notch in the direction of rotation")
    fit = result["fit"]
    lines.append("goodness of fit: untested (as many independent readings as unknowns)" if fit["dof"] <= 0 else
                 f"goodness of fit: lack of fit chi2/dof {fit['chi2_per_dof']:.3g} over {fit['dof']} dof against "
                 f"{fit['noise']['amplitude_pct']:g} % / {fit['noise']['phase_deg']:g} deg noise, p = {fit['p_value']:.2g}"
                 + ("" if fit["explained"] else f" (NOT explained; uncertainty x{fit['uncertainty_scale']:.3g})"))
    for w in result["warnings"]:
        lines.append(f"warning: {w}")
    trial = result.get("trial_weight")
    if trial:
        lines.append("trial-weight influence coefficients beside the model's (amplitude per kg m, phase lag deg):")
        lines.append(f"{'speed':>6} {'sensor':<12} {'plane':<10} {'trial':>10} {'lag':>6} {'model':>10} {'lag':>6} "
                     f"{'ratio':>6} {'d-lag':>6}")
        for c in trial["coefficients"]:
            ratio = "-" if c["amplitude_ratio"] is None else f"{c['amplitude_ratio']:.3f}"
            lines.append(f"{c['speed_rpm']:>6.0f} {c['sensor']:<12} {c['plane']:<10} {c['trial']['amplitude']:>10.4g} "
                         f"{c['trial']['phase_deg']:>6.1f} {c['model']['amplitude']:>10.4g} {c['model']['phase_deg']:>6.1f} "
                         f"{ratio:>6} {c['phase_difference_deg']:>+6.1f}")
        for e in trial["unbalance"]:
            lines.append(f"trial-weight unbalance at {e['speed_rpm']:.0f} rpm: " + "; ".join(
                f"{p['name']} {p['unbalance_kg_m'] * 1e6:.0f} g mm at {p['angle_deg']:.1f} deg" for p in e["planes"]))
    return "\n".join(lines)


def run_balance(args) -> dict:
    """``blower-model balance ROTOR LOG.mcap [--speed-rpm S | --run-up] [--grade G] [--trial ...]``: the
    whole result, computed before anything is printed (nothing half-way on bad input)."""
    from monitor.log_phasors import read_log_phasors  # mcap only when a log is balanced

    from .rotor import load_rotor

    rotor = load_rotor(args.rotor)
    phasors = read_log_phasors(args.log, asset=rotor.name)
    result = balance(rotor, phasors, args.speed_rpm, args.run_up, args.grade, sigmas_from_args(args))
    if result["fit"]["explained"] is False:    # said on stderr as well, whatever the output format
        print(f"blower-model balance: warning: {next(w for w in result['warnings'] if 'does not explain' in w)}",
              file=sys.stderr)
    if args.trial:
        if result["mode"] != "steady":
            raise BalanceInputError("--trial needs steady speeds (trial runs are compared at a steady speed), not --run-up")
        trials = [(run, read_log_phasors(run.log, asset=rotor.name)) for run in args.trial]
        result["trial_weight"] = trial_weight_check(rotor, phasors, trials, result["speeds_used_rpm"])
    return result
