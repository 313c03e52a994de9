"""Command-line flags of the ``blower-model`` commands that read logged 1X readings (``balance``,
``calibrate``): the reading-noise flags, trial runs, the balance grade.

No numpy here: ``blower-model``'s parser is built from these before any command runs, so ``--help``
and a refused flag cost the interpreter's start-up, not the numerics' (``model.cli``). The noise
model itself is ``model.reading_noise``.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

from .clikit import positive_number

#: ISO 21940-11 balance grade of fans [mm/s] (``standards.md``: fans G6.3).
DEFAULT_BALANCE_GRADE_MM_S = 6.3
#: Default 1-sigma amplitude noise of a 1X reading [%]: the simulated plant's default and the
#: issue's test noise (2 %); a tracking filter with a few revolutions' bandwidth scatters 1-3 %.
DEFAULT_AMPLITUDE_NOISE_PCT = 2.0
#: Default 1-sigma phase noise of a 1X reading [deg]: the issue's 2 deg (the simulated plant's
#: default is 1 deg; stating more noise than there is makes the goodness-of-fit test lenient, never
#: a false alarm).
DEFAULT_PHASE_NOISE_DEG = 2.0


def add_noise_arguments(parser, purpose: str) -> None:
    """``--amplitude-noise-pct P`` and ``--phase-noise-deg D`` (the defaults above) on a command's
    parser; ``purpose`` says in the help what the command uses the noise for."""
    parser.add_argument("--amplitude-noise-pct", type=positive_number, default=DEFAULT_AMPLITUDE_NOISE_PCT, metavar="P",
                        help=f"1-sigma relative noise of a 1X amplitude [%%] ({purpose}; default "
                             f"{DEFAULT_AMPLITUDE_NOISE_PCT:g}, as blower-replay simulate and an order tracker)")
    parser.add_argument("--phase-noise-deg", type=positive_number, default=DEFAULT_PHASE_NOISE_DEG, metavar="D",
                        help=f"1-sigma noise of a 1X phase [deg] (default {DEFAULT_PHASE_NOISE_DEG:g})")


def sigmas_from_args(args) -> tuple[float, float]:
    """``(sigma_amplitude_rel, sigma_phase_rad)`` from the flags of :func:`add_noise_arguments`."""
    return args.amplitude_noise_pct / 100.0, math.radians(args.phase_noise_deg)


# -- trial weights --------------------------------------------------------------------------------
@dataclass(frozen=True)
class TrialRun:
    plane: str
    mass_kg: float
    angle_deg: float
    log: str


def parse_trial(text: str) -> TrialRun:
    """``PLANE:MASS_KG:ANGLE_DEG:LOG`` (an argparse ``type``); LOG may itself contain ':'."""
    parts = text.split(":", 3)
    if len(parts) != 4 or not parts[0] or not parts[3]:
        raise argparse.ArgumentTypeError(f"--trial {text!r}: expected PLANE:MASS_KG:ANGLE_DEG:LOG, "
                                         "e.g. impeller:0.05:0:trial1.mcap")
    try:
        mass, angle = float(parts[1]), float(parts[2])
    except ValueError:
        raise argparse.ArgumentTypeError(f"--trial {text!r}: MASS_KG and ANGLE_DEG must be numbers") from None
    if not (math.isfinite(mass) and mass > 0 and math.isfinite(angle)):
        raise argparse.ArgumentTypeError(f"--trial {text!r}: MASS_KG must be > 0 and ANGLE_DEG finite")
    return TrialRun(parts[0], mass, angle, parts[3])


def add_balance_arguments(c: argparse.ArgumentParser) -> None:
    c.add_argument("log", metavar="LOG.mcap", help="MCAP log with 1X phasors (blower-monitor run, blower-replay simulate -o)")
    c.add_argument("--speed-rpm", type=positive_number, default=None, metavar="S",
                   help="balance at the log's steady speed near S rpm only (default: every steady speed)")
    c.add_argument("--run-up", action="store_true", help="use every 1X reading of the run (run-up or coast-down), "
                   "not only steady speeds")
    c.add_argument("--grade", type=positive_number, default=None, metavar="G",
                   help="ISO 21940-11 balance grade [mm/s] (default: the log's monitor configuration, else G6.3 fans)")
    add_noise_arguments(c, "the goodness-of-fit test and the uncertainty")
    c.add_argument("--trial", type=parse_trial, action="append", default=[], metavar="PLANE:MASS_KG:ANGLE_DEG:LOG",
                   help="a trial run: LOG recorded with a trial MASS_KG added on PLANE at ANGLE_DEG (at the plane's "
                        "correction radius); repeat per plane; prints the trial-weight influence coefficients beside "
                        "the model's")
