"""Batch Bayesian optimisation: the GP (GPJax), the acquisitions, the batch maximiser and the
report's kappa schedule, behind `BO` and `BOLevel`.

Part of the `algorithms` layer: may import `mjxcpg.errors`, `mjxcpg.validate` and `runtime`.
"""

from mjxcpg.algorithms.bo.algorithm import BO, BOLevel

__all__ = ["BO", "BOLevel"]
