"""The physics that extraction and the forward model share.

- :mod:`~parashock.physics.geometry`: the canopy as a cap on a truncated cone
  (Eqs. 8-10, 20, 21);
- :mod:`~parashock.physics.masses`: included and apparent air masses (Eqs. 15-19);
- :mod:`~parashock.physics.dynamics`: per-case constants
  (:mod:`~parashock.physics.cases`), the state terms of the single-body model
  (Eqs. 2-5, 13, 14) and of continuity (Eqs. 4, 6, 11)
  (:mod:`~parashock.physics.equations`), and the filling time's estimate and bounds
  (:mod:`~parashock.physics.filling`).

The forward solvers (:mod:`parashock.forward`) are built on this package, and
extraction (:mod:`parashock.extraction`) on both: it uses the forward solvers' public
functions (the joint fit), never the reverse (:mod:`parashock._layers`).
"""
