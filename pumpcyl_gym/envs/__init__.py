"""Gymnasium environments SPC-v0 and DPC-v0."""
from .pump_cylinder_env import PumpCylinderEnv  # noqa: F401
from .randomization import DEFAULT_RANGES, RandomizationRanges  # noqa: F401
