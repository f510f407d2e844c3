"""Manufactured test data whose truth is known.

- :mod:`~parashock.synth.generator`: the USAF-style reference datasets, from
  :mod:`~parashock.synth.plans` (the planned tests), :mod:`~parashock.synth.truth`
  (each test's model and run) and :mod:`~parashock.synth.noise` (its measurement);
- :mod:`~parashock.synth.rawlogs`: raw logger and film files written from records;
- :mod:`~parashock.synth.flights`: whole flights as loggers on the load record them.
- :mod:`~parashock.synth.ranges`: cases spread over the paper's range.
"""
