"""mjxcpg: a CPG walk for a simulated NAO, tuned by batched black-box search.

The public API, imported lazily so that `import mjxcpg` pulls in neither JAX nor MuJoCo (the CLI
sets XLA's device count before either starts):

    from mjxcpg import Evaluator, SearchSpace, WalkConfig, run_search, History, algorithms
"""

from __future__ import annotations

import importlib
from importlib import metadata

try:
    __version__ = metadata.version("mjxcpg")
except metadata.PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

# public name -> module that defines it
_API = {
    "Evaluator": "mjxcpg.evaluator",
    "Results": "mjxcpg.evaluator",
    "WalkConfig": "mjxcpg.rollout",
    "SearchSpace": "mjxcpg.space",
    "History": "mjxcpg.history",
    "Batch": "mjxcpg.history",
    "run_search": "mjxcpg.search",
    "CompareConfig": "mjxcpg.compare",
    "run_compare": "mjxcpg.compare",
    "make_evaluator": "mjxcpg.objective",
    "make_objective": "mjxcpg.objective",
    "load_model": "mjxcpg.robot",
    "model_identity": "mjxcpg.robot",
    "ModelError": "mjxcpg.robot",
    "UsageError": "mjxcpg.errors",
    "HistoryError": "mjxcpg.errors",
    "RunError": "mjxcpg.errors",
    "ResumeMismatch": "mjxcpg.errors",
    "RunLocked": "mjxcpg.errors",
    "STANDARD_LINES": "mjxcpg.metrics",
    "final_counts": "mjxcpg.metrics",
    "counts_at_lines": "mjxcpg.metrics",
}
_MODULES = ("algorithms", "gait", "metrics", "robustness", "table")

__all__ = ["__version__", *_API, *_MODULES]


def __getattr__(name: str):
    if name in _API:
        return getattr(importlib.import_module(_API[name]), name)
    if name in _MODULES:
        return importlib.import_module(f"mjxcpg.{name}")
    raise AttributeError(f"module 'mjxcpg' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
