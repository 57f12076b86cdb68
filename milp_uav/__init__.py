"""milp-uav: energy-efficient multi-UAV data collection from clustered IoT sensors.

Exact mathematical-programming models (Pyomo + HiGHS) for the clustering problem P2
and the UAV routing problem P4 of Ghdiri et al., the paper's metaheuristics on
OR-Tools, and an independent checker for every solution.

The public API is importable from here (``from milp_uav import plan, check_solution``): a
scenario, its field, the clustering and routing methods, the whole pipeline, the
checker, the solution document and its records, the gap, the errors. The names are
loaded on first use, so that ``import milp_uav`` stays cheap.
"""

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing (a few ms)

__version__ = "0.1.0"

# Each public name and the module that defines it, loaded on first access (PEP 562).
_EXPORTS = {
    # scenario and field
    "Scenario": "milp_uav.scenario",
    "load_scenario": "milp_uav.api",
    "SensorField": "milp_uav.field",
    "generate_field": "milp_uav.field",
    "FieldFrame": "milp_uav.field",
    "read_sensor_file": "milp_uav.sensor_files",
    "SensorFile": "milp_uav.sensor_files",
    # the whole job
    "plan": "milp_uav.api",
    "best_plan": "milp_uav.planner",
    "BestPlanOptions": "milp_uav.planner",
    "run_pipeline": "milp_uav.pipeline",
    "PipelineResult": "milp_uav.pipeline",
    # clustering (P2)
    "cluster": "milp_uav.api",
    "CLUSTERING_METHODS": "milp_uav.clustering",
    "Clustering": "milp_uav.problems.clustering",
    "ClusteringKeywords": "milp_uav.clustering.keywords",
    "ClusteringOptions": "milp_uav.clustering.keywords",
    # routing (P4)
    "route": "milp_uav.api",
    "ROUTERS": "milp_uav.routing",
    "RoutingInstance": "milp_uav.problems.routing",
    "RoutingSolution": "milp_uav.routing.base",
    "RouterKeywords": "milp_uav.routing.keywords",
    "uav_routing_instance": "milp_uav.problems.uav",
    "read_routing_instance": "milp_uav.problems.routing_io",
    "write_routing_instance": "milp_uav.problems.routing_io",
    "read_solomon": "milp_uav.problems.solomon",
    # results, the document and the checker
    "SolveInfo": "milp_uav.result",
    "Termination": "milp_uav.result",
    "SolutionStatus": "milp_uav.result",
    "SolutionDocument": "milp_uav.solution",
    "check_solution": "milp_uav.api",
    "Violation": "milp_uav.check",
    "plan_geojson": "milp_uav.gis",
    "write_plan_geojson": "milp_uav.gis",
    # the gap
    "LexReference": "milp_uav.objective",
    "LexGap": "milp_uav.objective",
    "lexicographic_gap": "milp_uav.objective",
    # errors
    "InputError": "milp_uav.errors",
    "ScenarioError": "milp_uav.errors",
    "DocumentError": "milp_uav.errors",
    "InstanceError": "milp_uav.errors",
    "OutputError": "milp_uav.errors",
}

__all__ = [
    "CLUSTERING_METHODS",
    "ROUTERS",
    "BestPlanOptions",
    "Clustering",
    "ClusteringKeywords",
    "ClusteringOptions",
    "DocumentError",
    "FieldFrame",
    "InputError",
    "InstanceError",
    "LexGap",
    "LexReference",
    "OutputError",
    "PipelineResult",
    "RouterKeywords",
    "RoutingInstance",
    "RoutingSolution",
    "Scenario",
    "ScenarioError",
    "SensorField",
    "SensorFile",
    "SolutionDocument",
    "SolutionStatus",
    "SolveInfo",
    "Termination",
    "Violation",
    "__version__",
    "best_plan",
    "check_solution",
    "cluster",
    "generate_field",
    "lexicographic_gap",
    "load_scenario",
    "plan",
    "plan_geojson",
    "read_routing_instance",
    "read_sensor_file",
    "read_solomon",
    "route",
    "run_pipeline",
    "uav_routing_instance",
    "write_plan_geojson",
    "write_routing_instance",
]

if TYPE_CHECKING:
    from typing import Any

    from milp_uav.api import check_solution, cluster, load_scenario, plan, route
    from milp_uav.check import Violation
    from milp_uav.clustering import CLUSTERING_METHODS
    from milp_uav.clustering.keywords import ClusteringKeywords, ClusteringOptions
    from milp_uav.errors import (
        DocumentError,
        InputError,
        InstanceError,
        OutputError,
        ScenarioError,
    )
    from milp_uav.field import FieldFrame, SensorField, generate_field
    from milp_uav.gis import plan_geojson, write_plan_geojson
    from milp_uav.objective import LexGap, LexReference, lexicographic_gap
    from milp_uav.pipeline import PipelineResult, run_pipeline
    from milp_uav.planner import BestPlanOptions, best_plan
    from milp_uav.problems.clustering import Clustering
    from milp_uav.problems.routing import RoutingInstance
    from milp_uav.problems.routing_io import read_routing_instance, write_routing_instance
    from milp_uav.problems.solomon import read_solomon
    from milp_uav.problems.uav import uav_routing_instance
    from milp_uav.result import SolutionStatus, SolveInfo, Termination
    from milp_uav.routing import ROUTERS
    from milp_uav.routing.base import RoutingSolution
    from milp_uav.routing.keywords import RouterKeywords
    from milp_uav.scenario import Scenario
    from milp_uav.sensor_files import SensorFile, read_sensor_file
    from milp_uav.solution import SolutionDocument


def __getattr__(name: str) -> "Any":
    """Load a public name from its module on first access (PEP 562)."""
    from importlib import import_module

    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'milp_uav' has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    """The module's names with the public ones not loaded yet."""
    return sorted({*globals(), *_EXPORTS})
