"""Pyomo builders, one module per formulation. They build models; they never solve."""

# P2's variants of the sensor-site linking rows, named here so that options and the
# command line can list them without loading Pyomo
LINKING_VARIANTS = ("aggregated", "strong")  # the default first
