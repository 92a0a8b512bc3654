"""The UAV application of metaopt, as one plug-in on top of the physics in :mod:`metaopt.problems.uav`.

It registers, through the same registry as a user's plug-in (:data:`metaopt.registry.BUILTIN_PLUGINS`):

- the problems ``paper``, ``paper_literal`` (a preset) and ``paper_t0`` (:mod:`metaopt.uav.problems`);
- the mission task (:mod:`metaopt.uav.task`): the receding-horizon loop, its run files
  (:mod:`metaopt.uav.run_files`), its figures (:mod:`metaopt.uav.figures`), its metrics
  (:mod:`metaopt.uav.metrics`) and its part of the report (:mod:`metaopt.uav.report`);
- the convex reference as the optimizer ``convex`` (:mod:`metaopt.uav.convex`);
- the clairvoyant ceiling's command, ``python -m metaopt.uav.ceiling`` (:mod:`metaopt.uav.ceiling`).

The problem these solve is stated in docs/problem.md. Nothing outside this package knows a threat, an
airspace or a mission outcome.
"""

from metaopt.uav import convex, problems, task  # noqa: F401  (registers the optimizer, problems, task)
