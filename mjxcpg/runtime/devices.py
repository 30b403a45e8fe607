"""Spreading a batch over the local devices: one XLA host device per CPU core, or the GPUs.

On a CPU, XLA runs one program per device, so a batch on one host device uses one core for most
of an MJX step. With `--xla_force_host_platform_device_count=<cores>` and the batch axis sharded
over those devices, MJX throughput on a CPU nearly doubles (docs/measurements.md). The flag is
read once, when JAX initialises, so `use_cpu_cores()` must run before the first `import jax` of
the process: the CLI does it first thing; notebooks call it in their first cell (or set
XLA_FLAGS in the environment).

Several hosts: start every process with `distributed.initialize(...)` (JAX's multi-process
runtime); `jax.devices()` then lists every host's devices and the evaluator's mesh spans them
all, each process stepping the walks on its own devices. For independent sweeps (different
seeds or algorithms) it is simpler and as fast to run one `mjxcpg` process per host with its
own `--out`.
"""

from __future__ import annotations

import os
import sys
import warnings

_FLAG = "--xla_force_host_platform_device_count"


def use_cpu_cores(n: int | None = None) -> int:
    """Ask XLA for one host device per core (n, default all cores); returns the count asked for.

    Does nothing when XLA_FLAGS already sets a count (the user's choice wins). Warns when JAX is
    already initialised, because the flag can no longer take effect in this process.
    """
    n = n or os.cpu_count() or 1
    flags = os.environ.get("XLA_FLAGS", "")
    if _FLAG in flags:
        return n
    if "jax" in sys.modules:
        import jax

        if jax._src.xla_bridge.backends_are_initialized():  # noqa: SLF001
            warnings.warn(
                "use_cpu_cores() called after JAX initialised; call it before the first JAX "
                "computation (or set XLA_FLAGS) to shard over all CPU cores",
                stacklevel=2,
            )
            return n
    os.environ["XLA_FLAGS"] = f"{flags} {_FLAG}={n}".strip()
    return n


def use_offscreen_gl() -> str | None:
    """Pick MuJoCo's OpenGL backend for a headless host, before `mujoco` is first imported.

    With no display (neither DISPLAY nor WAYLAND_DISPLAY) and no MUJOCO_GL set, choose OSMesa
    where its library is installed. Where it is not, leave MUJOCO_GL alone: `import mujoco` with
    MUJOCO_GL=osmesa and no libOSMesa fails outright, which would break everything, not just
    rendering. With a display MuJoCo keeps its default, GLFW, which the interactive viewer
    (`evaluate --view`) draws with too. Returns the backend in effect.
    """
    import ctypes.util

    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    if "MUJOCO_GL" not in os.environ and not display:
        if ctypes.util.find_library("OSMesa"):
            os.environ["MUJOCO_GL"] = "osmesa"
    return os.environ.get("MUJOCO_GL")


def batch_sharding():
    """A sharding that splits axis 0 over every local device (and replicates the rest)."""
    import jax
    import numpy as np
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    mesh = Mesh(np.array(jax.devices()), ("batch",))
    return NamedSharding(mesh, PartitionSpec("batch"))
