"""Balancing benchmark: ``blower-model balance`` on the issue's run-up (0 -> 6000 rpm at 100 rpm/s, then
30 s steady, 2 % amplitude and 2 deg phase noise; heavy spots 3 x the G6.3 permissible on the impeller
at 120 deg and 1 x on the pulley at 250 deg, standards.md), the plant being the model itself.

Run: ``python bench/bench_balance.py``. Prints best-of-N wall times of reading the log, of the
least squares at the steady speed and over the whole run-up (target < 100 ms), and, as the in-process
baseline, the influence coefficients computed one plane per propagation against all planes in one.
"""

from __future__ import annotations

import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
from _timing import best

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # the simulated-plant log writer of the tests

from tests.balance_helpers import ISSUE_NOISE, blower_with, write_plant_log  # noqa: E402

from model.balance_cli import balance, coefficient_rows, select_rows  # noqa: E402
from model.response import plane_unbalance_columns  # noqa: E402
from model.tmm import unbalance_response, unbalance_responses  # noqa: E402
from model.units import rpm_to_rad_s  # noqa: E402
from monitor.log_phasors import read_log_phasors  # noqa: E402
from replay.simulate import Scenario  # noqa: E402
from tests.rotor_helpers import build  # noqa: E402

SPOTS = (("impeller", 3 * 2.652e-3, 120.0), ("pulley", 1.594e-3, 250.0))


def main():
    data = blower_with(SPOTS)
    rotor = build(data)
    scenario = Scenario(name="run-up", description="", duration_s=90.0,
                        speed_knots=((0.0, 0.0), (60.0, 6000.0), (90.0, 6000.0)), unbalance_knots=((0.0, 1.0),),
                        noise=ISSUE_NOISE)
    with tempfile.TemporaryDirectory() as tmp:
        log = write_plant_log(Path(tmp) / "runup.mcap", data, scenario)
        t_read = best(lambda: read_log_phasors(log), 5)
        phasors = read_log_phasors(log)
    t_steady = best(lambda: balance(rotor, phasors), 7)
    t_runup = best(lambda: balance(rotor, phasors, run_up=True), 7)
    rows = select_rows(rotor, phasors, run_up=True)
    t_coeff = best(lambda: coefficient_rows(rotor, rows.sensor, rows.speed_rpm), 7)

    speeds = np.unique(np.round(rows.speed_rpm, 1))
    w = rpm_to_rad_s(speeds)
    u = plane_unbalance_columns(rotor)
    t_one = best(lambda: unbalance_responses(rotor.stations, w, u), 7)
    t_each = best(lambda: [unbalance_response(replace(rotor.stations, unbalance_kg_m=u[:, j]), w)
                           for j in range(u.shape[1])], 7)

    print(f"log: {len(phasors)} 1X readings, {phasors.speed_stream_rpm.size} speed samples; read in {t_read * 1e3:.1f} ms")
    for label, t, result in (("steady 6000 rpm", t_steady, balance(rotor, phasors)),
                             ("whole run-up", t_runup, balance(rotor, phasors, run_up=True))):
        spots = "; ".join(f"{p['name']} {p['unbalance_kg_m'] * 1e6:.0f} g mm at {p['angle_deg']:.1f} deg "
                          f"(+/- {p['uncertainty_kg_m'] * 1e6:.0f})" for p in result["planes"])
        print(f"balance, {label:<15}: {t * 1e3:7.1f} ms (target < 100 ms), {result['readings_used']} readings; {spots}")
    print(f"truth: impeller {SPOTS[0][1] * 1e6:.0f} g mm at 120.0 deg; pulley {SPOTS[1][1] * 1e6:.0f} g mm at 250.0 deg")
    print(f"influence coefficients at {speeds.size} speeds: {t_coeff * 1e3:.1f} ms")
    print(f"  all {u.shape[1]} planes in one propagation {t_one * 1e3:.1f} ms vs one propagation per plane "
          f"{t_each * 1e3:.1f} ms: {t_each / t_one:.2f}x")


if __name__ == "__main__":
    main()
