"""Simulators for demos, tests and benchmarks: physical models that make data, never read it.

``wear`` makes a head's backlash, thermal and motor-current history; ``encoders`` makes
dual-encoder motion with a known backlash for the reversal detector. They build on the core.
"""
