"""The methods a plan uses unless told: one home, read by the pipeline, the command line and
the front door (kept free of imports, so that the front door's signatures cost nothing)."""

DEFAULT_CLUSTERING = "algo1"  # the paper's Algorithm 1
DEFAULT_ROUTER = "tabu"  # the paper's pick of its three metaheuristics
