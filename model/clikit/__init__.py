"""What the three console scripts share: one error path, one logging setup, one output-path check,
one progress bar (``blower-model``, ``blower-monitor``, ``blower-replay``).

Exit codes: 0 success, 1 a runtime failure, 2 bad usage or a bad input file (README, "Command-line
conventions"). Every error is one line on stderr; a traceback only with ``--log-level debug``.
"""

from .errors import EXIT_FAILED, EXIT_OK, EXIT_USAGE, RuntimeFailure, UsageError, run_cli
from .logs import add_logging_args, setup_logging
from .parser import (Parser, non_negative_int, non_negative_seconds, positive_int, positive_number, positive_seconds,
                     suggest_command)
from .paths import check_output_dir, check_output_file, output_file_arg
from .progress import progress_bar

__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_USAGE", "UsageError", "RuntimeFailure", "run_cli", "add_logging_args",
           "setup_logging", "Parser", "positive_int", "non_negative_int", "positive_number", "positive_seconds",
           "non_negative_seconds",
           "suggest_command", "check_output_file", "check_output_dir",
           "output_file_arg", "progress_bar"]
