"""Unit constants shared by the core and the shell: one definition each."""

SECONDS_PER_DAY = 86_400.0
SECONDS_PER_HOUR = 3_600.0
ARCSEC_PER_DEG = 3_600.0
