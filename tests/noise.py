"""What the dependencies print when they speak, shared by the quiet and tutorial tests."""

from __future__ import annotations

import re

# what the dependencies print when they speak: Pyomo's logger ("WARNING: DEPRECATED: ..."),
# HiGHS's banner and log, OR-Tools' (absl/glog) log lines, cvxpy's logger, PyVRP's display,
# Python warnings and tracebacks
NOISE = re.compile(
    r"warning|deprecat|traceback|running highs|copyright|coefficient ranges|presolv"
    r"|solving (mip|lp)|objective function|^[IWEF]\d{4} |absl::|search progress"
    r"|\(cvxpy\)|pyvrp v?\d|solving an instance",
    re.IGNORECASE | re.MULTILINE,
)
