"""The import's options that take one of a few words (the command line's choices).

Kept apart from the readers, so that the command line's parser takes them without
loading the readers' libraries.
"""

__all__ = ["ACCELERATION_KINDS", "TIME_ZEROS"]

ACCELERATION_KINDS = ("specific-force", "kinematic")
"""What an acceleration log holds: what an accelerometer reads (1 g hanging still,
about 0 g in free fall), or a measured dv/dt along the flight path."""

TIME_ZEROS = ("snatch", "line-stretch", "keep")
"""Where a record's time zero is put: at the snatch-force peak, at line stretch (the
force's first rise), or at the log's own zero."""
