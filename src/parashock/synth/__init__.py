"""The manufactured reference dataset (:mod:`~parashock.synth.generator`)."""
