"""Which backend is faster on this host: the rule `--backend auto` follows."""

from __future__ import annotations

import jax


def auto_backend() -> str:
    """native on a CPU-only host, mjx where JAX has an accelerator."""
    return "native" if jax.default_backend() == "cpu" else "mjx"
