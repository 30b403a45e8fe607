"""JAX's persistent compilation cache: one directory per machine, and a quiet loader.

An XLA:CPU executable is compiled for the host's instruction set, so a cache written on one CPU
must never be loaded on another (an instruction the host lacks is a SIGILL). The directory is
therefore keyed to the machine: `~/.cache/mjxcpg/jax/<key>`, the key a hash of the CPU model,
its feature flags and the jax/jaxlib versions.

On every load of a cached CPU executable, XLA's `cpu_aot_loader.cc` logs an ERROR line per
compile-only tuning pseudo-feature (`+prefer-no-gather`, `+prefer-no-scatter`) that the host
feature probe never reports, even on the machine that wrote the entry, and `pjrt_executable.cc`
a warning that it assumes version compatibility. Both are false alarms once the directory is
keyed to the machine and the jax version, so `quiet_loader` drops exactly those lines from the
process's stderr and passes everything else through; no log level is lowered.
"""

from __future__ import annotations

import atexit
import hashlib
import os
import platform
import sys
import threading
from importlib import metadata
from pathlib import Path

CACHE_ROOT = Path.home() / ".cache" / "mjxcpg" / "jax"
# jax caches only compiles slower than this: MJX programs (tens of seconds) and BO's GP kernels,
# not the many sub-second helpers that would fill the directory for nothing.
MIN_COMPILE_SECONDS = "1"
# The two false alarms (see the module docstring), matched on the logging call site.
_NOISE = (b"cpu_aot_loader.cc", b"Assume version compatibility")


def machine_key() -> str:
    """16 hex digits naming this CPU (model and feature flags) and the jax/jaxlib versions."""
    cpu = ""
    try:
        text = Path("/proc/cpuinfo").read_text()
        # The first processor's model name and flags; every core of one host shares them.
        keep = ("model name", "flags", "Features", "CPU implementer", "CPU part")
        block = text.split("\n\n", 1)[0]
        cpu = "\n".join(ln for ln in block.splitlines() if ln.split(":")[0].strip() in keep)
    except OSError:  # not Linux: the platform's own description is the best there is
        pass
    versions = []
    for dist in ("jax", "jaxlib"):
        try:
            versions.append(f"{dist}={metadata.version(dist)}")
        except metadata.PackageNotFoundError:
            versions.append(f"{dist}=?")
    text = "\n".join([cpu or platform.processor(), platform.machine(), *versions])
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def cache_dir() -> Path:
    """This machine's cache directory (see `machine_key`)."""
    return CACHE_ROOT / machine_key()


def configure() -> Path:
    """Point JAX at this machine's cache directory unless the environment already chose one."""
    os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", str(cache_dir()))
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", MIN_COMPILE_SECONDS)
    return Path(os.environ["JAX_COMPILATION_CACHE_DIR"])


_filter: threading.Thread | None = None


def quiet_loader() -> None:
    """Drop the cache loader's false alarms from this process's stderr (file descriptor 2).

    XLA logs from C++ straight to descriptor 2, so the filter sits there: a pipe, and a thread
    that copies every line but the noise to the real stderr. At exit the descriptor is restored
    and the pipe drained, so nothing written before exit (a traceback included) is lost.
    """
    global _filter
    if _filter is not None:
        return
    try:
        sys.stderr.flush()
        real = os.dup(2)
        read, write = os.pipe()
        os.dup2(write, 2)
        os.close(write)
    except OSError:  # no usable descriptor 2 (embedded interpreters): leave stderr alone
        return

    def put(data: bytes) -> None:
        while data:  # a terminal or pipe may take less than all of it
            data = data[os.write(real, data) :]

    def copy() -> None:
        with os.fdopen(read, "rb", buffering=0) as pipe:
            pending = b""
            while chunk := pipe.read(65536):
                pending += chunk
                *lines, pending = pending.split(b"\n")
                out = b"".join(ln + b"\n" for ln in lines if not any(n in ln for n in _NOISE))
                put(out)
            if not any(n in pending for n in _NOISE):
                put(pending)

    _filter = threading.Thread(target=copy, name="mjxcpg-stderr-filter", daemon=True)
    _filter.start()

    def restore() -> None:
        try:
            sys.stderr.flush()
        except (OSError, ValueError):
            pass
        os.dup2(real, 2)  # closes the pipe's last write end: the thread reads to EOF and stops
        _filter.join(timeout=5)

    atexit.register(restore)
