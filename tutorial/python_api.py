"""The README's "Use from Python" example: plan, check, a gap, an export.

``python tutorial/python_api.py`` runs it; ``tests/test_python_api.py`` runs it too and
checks that the README quotes it as it is (snippet markers, see ``milp_uav/snippets.py``).
"""

# [snippet use-from-python]
import tempfile
from pathlib import Path

from milp_uav import (
    LexReference,
    Termination,
    check_solution,
    lexicographic_gap,
    load_scenario,
    plan,
)

scenario = load_scenario(changes={"n_sensors": 200, "deadline_s": 80.0})  # Table I, changed
tabu = plan(scenario, "algo1", "tabu", routing_options={"solution_limit": 200})
exact = plan(scenario, "algo1", "sp", routing_time_limit_s=60.0)  # same CHs, proven optimum
assert check_solution(tabu) == [] and check_solution(exact) == []  # the independent checker

assert exact.routing is not None and exact.routing.info.termination == Termination.OPTIMAL
opt, mine = exact.routing.value, tabu.document.totals
reference = LexReference(opt.served, opt.vehicles, opt.cost, opt.served, opt.vehicles, opt.cost)
gap = lexicographic_gap(mine.chs_visited, mine.uavs_used, mine.energy_j, reference)
print(
    f"Tabu: {mine.uavs_used} UAVs, {mine.energy_j / 1e3:.1f} kJ; optimum: {opt.vehicles} UAVs, "
    f"{opt.cost / 1e3:.1f} kJ; gap level {gap.level}"
)

path = tabu.document.write(Path(tempfile.mkdtemp()) / "tabu.json")  # as milp-uav run --json
print(f"written to {path}; milp-uav check {path.name} reads it back")
# [end snippet]
