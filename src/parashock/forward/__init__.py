"""Forward solvers: force-time histories from a pair of input functions.

- :mod:`~parashock.forward.reference`: one case with ``solve_ivp`` at tight tolerance;
- :mod:`~parashock.forward.batch`: many cases at once, fixed-step RK4 on arrays
  (:func:`~parashock.forward.batch.solve_batch`,
  :func:`~parashock.forward.batch.solve_pairs`), built from
  :mod:`~parashock.forward.stages` (the stage terms),
  :mod:`~parashock.forward.integrator` (nodes and RK4),
  :mod:`~parashock.forward.fillingtime` (the filling-time iteration) and
  :mod:`~parashock.forward.chunk` (a chunk solved whole);
- :mod:`~parashock.forward.twobody`: load and canopy joined by elastic lines;
- :mod:`~parashock.forward.segments`: the one-case integration both the reference and
  the two-body solver use;
- :mod:`~parashock.forward.peaks`, :mod:`~parashock.forward.results`: the force peak
  between nodes, and the result containers.
"""
