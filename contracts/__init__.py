"""The ground floor: the contracts and the geometry every other part of femcheck shares.

- ``problem``: the Problem every solver receives; ``solution``: the Solution every solver
  returns, and its file form;
- ``validation``: bad input stops at the door (``validate(problem)``);
- ``checks``: a checked quantity with its tolerance, source and reason; baselines;
- ``geometry``: signed measures, edge lengths, facets; ``rigid_modes``: rigid-body modes;
- ``sources``: the code manifest a cached result is checked against.

It imports nothing else of the project, so that the oracle (``reference``), the cases and
the adapters can all stand on it without standing on each other or on the harness.
"""
