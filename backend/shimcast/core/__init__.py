"""The functional core: numbers in, numbers out.

Mechanics of the split worm, the per-axis estimator and forecast, ISO 230-2 evaluation and the
reversal detector. Nothing here imports a web, database or validation library, nor any part of
Shimcast outside ``shimcast.core`` (``tests/unit/core/test_functional_core.py`` checks it).
"""
