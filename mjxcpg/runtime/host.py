"""The host a figure was measured on."""

from __future__ import annotations

import os
import platform
from pathlib import Path

__all__ = ["cpu_name"]


def cpu_name() -> str:
    """The CPU's model name and core count, as every printed speed figure names it.

    Returns:
        "MODEL NAME, N cores" (the model name from /proc/cpuinfo where there is one, else
        what `platform` knows).
    """
    name = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                name = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{name}, {os.cpu_count()} cores"
