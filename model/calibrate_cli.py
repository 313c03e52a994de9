"""``blower-model calibrate ROTOR LOG.mcap [--fit TABLE:NAME:KEY]... -o CAL.toml [--json]``: its arguments.

The work is in ``model.calibrate_command``, imported only when the command runs (scipy and
matplotlib would otherwise load with every ``blower-model`` command).
"""

from __future__ import annotations

from .clikit import output_file_arg, positive_number
from .reading_args import DEFAULT_BALANCE_GRADE_MM_S, add_noise_arguments


def cmd_calibrate(args) -> int:
    from .calibrate_command import run

    return run(args)


def add_parser(sub, command) -> None:
    """The ``calibrate`` subcommand (``command`` is ``model.cli``'s helper that adds ROTOR and logging)."""
    c = command("calibrate", "fit the rotor's uncertain parameters to a logged run-up or coast-down", cmd_calibrate,
                json_help="print parameters, unbalance, critical speeds, AFs, residuals and warnings as one JSON object")
    c.add_argument("log", metavar="LOG.mcap", help="MCAP log with the 1X amplitude and phase of a run-up or coast-down")
    c.add_argument("--fit", action="append", default=[], metavar="TABLE:NAME:KEY",
                   help="a parameter to fit, e.g. bearing:NDE:radial_stiffness or disk:impeller:damping; may repeat "
                        "(default: every bearing's radial_stiffness and damping, pedestals' support_*, every disk's damping)")
    c.add_argument("-o", "--output", required=True, type=output_file_arg((".toml",), "calibrated rotor file"),
                   metavar="CAL.toml", help="the calibrated rotor file to write")
    c.add_argument("--plot", type=output_file_arg((".png",), "Bode plot"), metavar="PNG",
                   help="before/after Bode plot (default: CAL.bode.png beside -o)")
    c.add_argument("--asset", help="the asset in the log (default: its only one)")
    c.add_argument("--grade", type=positive_number, default=DEFAULT_BALANCE_GRADE_MM_S, metavar="MM_S",
                   help=f"ISO 21940-11 balance grade for the permissible unbalance (default {DEFAULT_BALANCE_GRADE_MM_S})")
    add_noise_arguments(c, "weights amplitude against phase")


