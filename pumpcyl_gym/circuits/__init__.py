"""The two circuits (SPC, DPC) as node-branch networks over shared components, and their integrator.

Both circuits have the same three hydraulic nodes (chamber A, chamber B, accumulator) and the same
state vector; they differ only in the branches between the nodes (``spc.py``, ``dpc.py``).
"""
from .layout import CIRCUITS, DPC, SPC  # noqa: F401
