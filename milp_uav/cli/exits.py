"""Exit statuses of ``milp-uav`` (see :mod:`milp_uav.cli`)."""

EXIT_OK = 0
EXIT_VIOLATIONS = 1
EXIT_INPUT = 2
EXIT_INTERNAL = 3
EXIT_INTERRUPTED = 130
DEBUG_ENV = "MILP_UAV_DEBUG"
