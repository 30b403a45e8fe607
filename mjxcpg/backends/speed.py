"""Which backend is faster on this host: measured by `mjxcpg bench` and cached, else a rule.

`mjxcpg bench` records each backend's rollouts/s on uniform random sets (its largest batch)
under a key naming this host's CPU, core count, JAX devices and library versions; `auto_backend`
picks the faster one recorded for this host. Unmeasured, the rule is the bench's finding on CPU
hosts (docs/measurements.md): native wins on any CPU-only host; with an accelerator, MJX.
"""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path

from mjxcpg.runtime.files import write_text


def _cache_file() -> Path:
    root = os.environ.get("MJXCPG_CACHE_DIR") or Path.home() / ".cache" / "mjxcpg"
    return Path(root) / "backend_speed.json"


def host_key() -> str:
    """What decides the backends' relative speed here: CPU, cores, JAX devices, versions."""
    import jax
    import mujoco

    devices = jax.devices()
    return "|".join(
        [
            platform.machine(),
            platform.processor() or "",
            str(os.cpu_count()),
            f"{devices[0].platform}:{devices[0].device_kind}x{len(devices)}",
            f"jax {jax.__version__}",
            f"mujoco {mujoco.__version__}",
        ]
    )


def record_rates(rates: dict[str, float]) -> None:
    """Remember measured rollouts/s per backend for this host (the bench calls this)."""
    if len(rates) < 2:
        return
    path = _cache_file()
    try:
        table = json.loads(path.read_text())
    except (OSError, ValueError):
        table = {}
    table[host_key()] = {k: float(v) for k, v in rates.items()}
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, json.dumps(table, indent=2))


def measured_rates() -> dict[str, float]:
    """Rollouts/s per backend recorded for this host, or {} when never measured."""
    try:
        return dict(json.loads(_cache_file().read_text()).get(host_key(), {}))
    except (OSError, ValueError, AttributeError):
        return {}


def auto_backend() -> str:
    """The backend measured faster on this host; unmeasured: native on a CPU-only host.

    Over several processes (`distributed.initialize`) MJX, the backend that spreads one batch
    over every process's devices (native would walk the whole batch in every process).
    """
    import jax

    if jax.process_count() > 1:
        return "mjx"
    rates = measured_rates()
    if rates:
        return max(sorted(rates), key=rates.get)
    return "native" if jax.default_backend() == "cpu" else "mjx"
