"""Shared helpers of the replay tests: a synthetic response map, free ports, small process tools.

The synthetic map is two SDOF modes superposed (closed form, independent of our solver):
``X_s(W) = sum_k phi_ks (U / m_k) W^2 / (W_k^2 - W^2 + 2 i zeta_k W_k W)``, near the paper's TMM
critical speeds 2167 and 4819 rpm, for code that only consumes a map.
"""

from __future__ import annotations

import socket

import numpy as np

from model.response_map import ResponseMap
from synthetic_maps import modal_map

SYNTHETIC_CRITICALS_RPM = (2167.0, 4819.0)
SENSORS = ("NDE-accel", "DE-accel")


def synthetic_map(zeta: float = 0.05, step_rpm: float = 10.0) -> ResponseMap:
    unbalance_kg_m = 2.6e-3
    modal_mass_kg = (300.0, 250.0)
    # per mode: NDE, DE participation; the bearings (and sensors) sit near the nodes of both modes
    shapes = ((0.10, 0.06), (0.05, -0.09))
    gains_m = [[shapes[k][s] * unbalance_kg_m / modal_mass_kg[k] for k in range(2)] for s in range(2)]
    return modal_map(np.arange(0.0, 8000.0 + step_rpm, step_rpm), gains_m, SYNTHETIC_CRITICALS_RPM, (zeta, zeta),
                     sensors=SENSORS, sensor_positions_m=[0.18, 0.98], rotor_mass_kg=523.0,
                     reference_unbalance_kg_m=unbalance_kg_m)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def write_run_up_log(directory, start_ns: int, with_map: bool = False):
    """A real monitor log (the monitor's own writer) of a 20 s run-up and 5 s steady on
    :func:`synthetic_map`, in 8 KiB chunks so that there are many; ``with_map``: with a config
    and a map record, as the monitor writes them. Returns its path."""
    from monitor.config import MonitorConfig
    from monitor.mcap_log import McapLog
    from replay.simulate import build_scenario, simulate

    rmap = synthetic_map()
    events = simulate(build_scenario("run-up", rmap, run_up_s=20.0, steady_s=5.0), rmap,
                      unbalance_scale=1.0, start_ns=start_ns, seed=1)
    with McapLog(directory, chunk_size=8 * 1024) as log:
        if with_map:
            log.add_metadata("config", {"format": "json", "data": MonitorConfig().model_dump_json()})
            log.write_map(rmap.asset, rmap, "synthetic", start_ns)
        for e in events:
            log.write_sample(e)
    return log.path
