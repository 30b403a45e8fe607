"""Many hosts: one batch of walks spread over several processes (JAX's multi-process runtime).

Start every process (one per host, typically) with `initialize(...)` before any JAX
computation, then build and call the evaluator exactly as on one host: every process is given
the same full batch and returns the same full results. After `initialize`, `jax.devices()`
lists every process's devices, so the MJX backend's pool of walk slots is laid over all of them
(`devices.batch_sharding`): each process steps the walks in the slots on its own devices, and
after every chunk the few scalars per slot that say which walks ended are gathered to every
process (`to_host`), so each runs the same refill logic on the same data and the pool stays in
step. The results equal, bit for bit, those of one process with as many devices (docs/design.md,
"Many hosts").

Settings come from the arguments, else the environment (`MJXCPG_COORDINATOR`,
`MJXCPG_NUM_PROCESSES`, `MJXCPG_PROCESS_ID`), else JAX's cluster auto-detection (SLURM, Open
MPI, Cloud TPU). On CPUs the processes' collectives go over Gloo (TCP).
"""

from __future__ import annotations

import functools
import hashlib
import os

import numpy as np

from mjxcpg.errors import UsageError

ENV_COORDINATOR = "MJXCPG_COORDINATOR"
ENV_NUM_PROCESSES = "MJXCPG_NUM_PROCESSES"
ENV_PROCESS_ID = "MJXCPG_PROCESS_ID"
ENV_VARS = (ENV_COORDINATOR, ENV_NUM_PROCESSES, ENV_PROCESS_ID)
AUTO = "auto"  # num_processes: let JAX's cluster auto-detection fill in the settings

# How long a process waits for the others to join (and for the coordinator) before giving up.
DEFAULT_TIMEOUT_S = 300


def _env_int(name: str) -> int | str | None:
    raw = os.environ.get(name, "").strip()
    if not raw:
        return None
    if raw.lower() == AUTO and name == ENV_NUM_PROCESSES:
        return AUTO
    try:
        return int(raw)
    except ValueError:
        choices = "a whole number or 'auto'" if name == ENV_NUM_PROCESSES else "a whole number"
        raise UsageError(f"{name} must be {choices}, got {raw!r}") from None


def settings(
    coordinator: str | None = None,
    num_processes: int | str | None = None,
    process_id: int | None = None,
) -> tuple[str | None, int | None, int | None]:
    """The checked settings: the arguments, else the MJXCPG_* environment variables.

    num_processes None or "auto" (given nowhere) means cluster auto-detection: then the other
    two may be left out too. A whole number of processes needs, when it is above 1, the
    coordinator's host:port and this process's id in 0 .. num_processes - 1. A bad value is a
    UsageError naming it.
    """
    if coordinator is None:
        coordinator = os.environ.get(ENV_COORDINATOR, "").strip() or None
    if num_processes is None:
        num_processes = _env_int(ENV_NUM_PROCESSES)
    if process_id is None:
        process_id = _env_int(ENV_PROCESS_ID)
    if isinstance(num_processes, str):
        if num_processes.strip().lower() != AUTO:
            raise UsageError(
                f"num_processes must be a whole number or 'auto', got {num_processes!r}"
            )
        num_processes = None
    if coordinator is not None:
        host, sep, port = coordinator.rpartition(":")
        if not (sep and host and port.isdigit() and 0 < int(port) < 65536):
            raise UsageError(
                f"coordinator must be host:port (the address of process 0), got {coordinator!r}"
            )
    if process_id is not None and process_id < 0:
        raise UsageError(f"process_id must be 0 or more, got {process_id}")
    if num_processes is None:  # auto-detection fills in what is missing
        return coordinator, None, process_id
    if num_processes < 1:
        raise UsageError(f"num_processes must be at least 1, got {num_processes}")
    if process_id is None:
        if num_processes > 1:
            raise UsageError(
                f"num_processes is {num_processes} but no process_id was given "
                f"(0 .. {num_processes - 1}; {ENV_PROCESS_ID})"
            )
        process_id = 0
    if process_id >= num_processes:
        raise UsageError(
            f"process_id {process_id} is out of range for {num_processes} processes "
            f"(0 .. {num_processes - 1})"
        )
    if num_processes > 1 and coordinator is None:
        raise UsageError(
            f"num_processes is {num_processes} but no coordinator address was given "
            f"(host:port of process 0; {ENV_COORDINATOR})"
        )
    return coordinator, num_processes, process_id


def initialize(
    coordinator: str | None = None,
    num_processes: int | str | None = None,
    process_id: int | None = None,
    *,
    timeout_s: int = DEFAULT_TIMEOUT_S,
) -> bool:
    """Join this process to the others (`jax.distributed.initialize`); True when there are several.

    Must run before any JAX computation of the process. The settings are those of `settings`;
    with none given anywhere, JAX's auto-detection reads them from the cluster (under SLURM:
    `srun` with one task per host). One process (num_processes=1) needs no runtime: nothing is
    started and False is returned. Calling it again once joined returns the same answer.
    """
    coordinator, num_processes, process_id = settings(coordinator, num_processes, process_id)
    import jax

    if jax.distributed.is_initialized():
        return jax.process_count() > 1
    if num_processes == 1:
        return False
    if "JAX_CPU_COLLECTIVES_IMPLEMENTATION" not in os.environ:
        # jax 0.9.2's default on CPU; named so that the CPU collectives never depend on it
        jax.config.update("jax_cpu_collectives_implementation", "gloo")
    try:
        jax.distributed.initialize(
            coordinator_address=coordinator,
            num_processes=num_processes,
            process_id=process_id,
            initialization_timeout=timeout_s,
        )
    except RuntimeError as err:
        if "before any JAX" in str(err):
            raise UsageError(
                "distributed.initialize() must run before the process's first JAX computation"
            ) from err
        raise
    except ValueError as err:  # auto-detection found no cluster to read the settings from
        raise UsageError(
            f"no cluster detected to run several processes ({err}); give coordinator, "
            f"num_processes and process_id, or set {', '.join(ENV_VARS)}"
        ) from None
    return jax.process_count() > 1


def initialize_from_env() -> bool:
    """For commands: join the others when MJXCPG_NUM_PROCESSES (or another MJXCPG_* setting) is
    set, "auto" meaning the cluster's own settings; with none set, do nothing. True when this
    process is one of several."""
    if not any(os.environ.get(v, "").strip() for v in ENV_VARS):
        return False
    return initialize()


def process_index() -> int:
    """This process's id (0 when alone)."""
    import jax

    return jax.process_index()


def process_count() -> int:
    """How many processes share the work (1 when alone)."""
    import jax

    return jax.process_count()


def is_main() -> bool:
    """True on process 0, the one that writes files and prints (every process computes)."""
    return process_index() == 0


def place(tree, sharding):
    """A host PyTree onto `sharding` (rows split over its devices).

    Over several processes every process holds the same full host values and fills only its
    own devices' rows; nothing crosses the network (`jax.device_put` would first check, with a
    collective per leaf, that the processes agree).
    """
    import jax

    if sharding.is_fully_addressable:
        return jax.device_put(tree, sharding)

    def one(a):
        if isinstance(a, jax.Array):
            return jax.device_put(a, sharding)
        a = np.asarray(a)
        return jax.make_array_from_callback(a.shape, sharding, lambda index: a[index])

    return jax.tree.map(one, tree)


def _identity(tree):
    return tree


@functools.cache
def _replicate(mesh):
    """One program copying a sharded PyTree whole onto every device of the mesh."""
    import jax
    from jax.sharding import NamedSharding, PartitionSpec

    return jax.jit(_identity, out_shardings=NamedSharding(mesh, PartitionSpec()))


def to_host(tree):
    """A device PyTree as host NumPy arrays, whole on every process.

    Arrays spread over several processes are gathered first (one all-gather program for the
    whole tree, a copy of the data: no arithmetic), so every process gets the same values.
    """
    import jax

    leaves = jax.tree.leaves(tree)
    spread = [a for a in leaves if isinstance(a, jax.Array) and not a.is_fully_addressable]
    if not spread:
        return jax.device_get(tree)
    whole = _replicate(spread[0].sharding.mesh)(tree)
    return jax.tree.map(lambda a: np.asarray(a.addressable_data(0)), whole)


def check_same(tree, what: str = "batch") -> None:
    """UsageError unless every process holds the same host PyTree (shapes and bytes).

    Processes given different batches would step different pools and wait on each other for
    ever; a digest per process, gathered, turns that into the same error on every process.
    """
    import jax

    if jax.process_count() == 1:
        return
    from jax.experimental import multihost_utils

    h = hashlib.sha256()
    for a in jax.tree.leaves(tree):
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype}{a.shape}".encode())
        h.update(a.tobytes())
    digest = np.frombuffer(h.digest()[:16], np.uint32)
    every = np.asarray(multihost_utils.process_allgather(digest))
    differ = [p for p in range(len(every)) if not np.array_equal(every[p], every[0])]
    if differ:
        raise UsageError(
            f"process(es) {differ} were given a different {what} from process 0: every "
            "process must evaluate the same parameter sets"
        )
