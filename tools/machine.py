"""What every benchmark page states about the machine it ran on."""

from __future__ import annotations

import os
import platform
import time


def machine() -> dict:
    """The date, CPU, cores, memory, OS and Python of this run (each bench adds its own
    libraries' versions)."""
    cpu = next(
        (
            line.split(":", 1)[1].strip()
            for line in open("/proc/cpuinfo")
            if line.startswith("model name")
        ),
        platform.processor(),
    )
    mem = next(
        (int(line.split()[1]) for line in open("/proc/meminfo") if line.startswith("MemTotal")), 0
    )
    return {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "cpu": cpu,
        "cores": os.cpu_count(),
        "memory_gb": round(mem / 2**20, 1),
        "os": platform.platform(),
        "python": platform.python_version(),
    }
