"""The machine a bench ran on, for bench.json: timings mean little without it."""

from __future__ import annotations

import os
import platform


def _blas_from_build_config(numpy) -> tuple[object, str]:
    """The BLAS/LAPACK numpy was built against, from numpy.show_config."""
    try:
        config = numpy.show_config(mode="dicts")
    except (TypeError, AttributeError):  # numpy < 1.25 has no mode="dicts"
        return "unknown", "unavailable"
    deps = config.get("Build Dependencies", {})
    blas = {k: {kk: v.get(kk) for kk in ("name", "version", "openblas configuration")
                if kk in v}
            for k, v in deps.items() if k in ("blas", "lapack")}
    return blas, "numpy.show_config (build configuration)"


def machine_description() -> dict:
    """CPU count, affinity, load, Python, numpy/scipy versions and the BLAS numpy uses
    (threadpoolctl's view of the loaded libraries if installed, else the build
    configuration)."""
    import numpy
    import scipy

    info = dict(cpu_count=os.cpu_count(), platform=platform.platform(),
                processor=platform.processor() or platform.machine(),
                python=platform.python_version(), numpy=numpy.__version__,
                scipy=scipy.__version__)
    if hasattr(os, "sched_getaffinity"):
        info["cpus_available"] = len(os.sched_getaffinity(0))
    load = load_average()
    if load is not None:
        info["load_average_1_5_15"] = load
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        info["blas"], info["blas_source"] = _blas_from_build_config(numpy)
    else:
        info["blas"] = threadpool_info()
        info["blas_source"] = "threadpoolctl"
    return info


def load_average() -> list | None:
    """The 1, 5 and 15 minute load averages now (None where the system has none)."""
    return list(os.getloadavg()) if hasattr(os, "getloadavg") else None
