"""Physics backends behind one interface: a registry from name to backend class.

Every backend walks a batch of CPG parameter sets with `walk(params) -> WalkResult`, one walk
with its trajectory with `trace`, and (where it can) walks on per-walk perturbed models with
`perturbed`. The evaluator looks a backend up here by name; nothing else tests which one it is.

The `backends` layer may import `walk`, `media`, `model` and `runtime`.
"""

from __future__ import annotations

from mjxcpg.backends.base import Backend
from mjxcpg.backends.mjx import MJXBackend
from mjxcpg.backends.native import NativeBackend

REGISTRY: dict[str, type[Backend]] = {"mjx": MJXBackend, "native": NativeBackend}


def get(name: str) -> type[Backend]:
    """The backend class registered under `name`.

    Args:
        name: "mjx" or "native".

    Returns:
        The `Backend` subclass.

    Raises:
        UsageError: (a ValueError) any other name, naming the choices.
    """
    from mjxcpg.validate import backend

    return REGISTRY[backend(name, auto=False)]


__all__ = ["REGISTRY", "Backend", "MJXBackend", "NativeBackend", "get"]
