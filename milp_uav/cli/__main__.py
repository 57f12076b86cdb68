"""``python -m milp_uav.cli``: the same as the ``milp-uav`` command."""

import sys

from milp_uav.cli import main

sys.exit(main())
