"""The physics that extraction and the forward model share.

- :mod:`~parashock.physics.geometry`: the canopy as a cap on a truncated cone
  (Eqs. 8-10, 20, 21);
- :mod:`~parashock.physics.masses`: included and apparent air masses (Eqs. 15-19);
- :mod:`~parashock.physics.dynamics`: per-case constants and the state terms of the
  single-body model (Eqs. 2-5, 13, 14) and of continuity (Eqs. 4, 6, 11).

Extraction (:mod:`parashock.extraction`) and the forward solvers
(:mod:`parashock.forward`) both import from here and never from each other.
"""
