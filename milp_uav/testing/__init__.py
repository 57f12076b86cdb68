"""Differential testing: random instances, brute-force oracles and the harness that compares.

- :mod:`milp_uav.testing.instances`: seeded random cases of every kind the package
  accepts (generic and non-metric routing instances, Solomon subsets, UAV scenarios,
  clustering fields, several docks);
- :mod:`milp_uav.testing.oracle`: exhaustive oracles for tiny instances whose evaluation
  shares no code with the routers or the clustering methods;
- :mod:`milp_uav.testing.dock_oracle`: the exhaustive oracle of routing from several
  docks, sharing no code with :func:`milp_uav.routing.multi_depot.route_from_depots`;
- :mod:`milp_uav.testing.harness` (and :mod:`milp_uav.testing.scenarios` for the UAV and
  clustering cases, :mod:`milp_uav.testing.docks` for the multi-dock ones): every router
  and clustering method on a case, each result judged (crash, invalid, disagreement),
  with a reproducer per failure.

``python -m milp_uav.testing --kind K --seed S [--method M]`` reruns one case;
``benchmarks/differential/run.py`` runs a thousand and commits the tally;
``tests/testing/test_differential.py`` runs a seeded subset.
"""
