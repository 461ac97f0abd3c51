"""Compile every kernel up front (``ehsd warmup``), and list what is compiled.

The kernels compile on their first call (:mod:`ehsd.compute.jit`); :func:`compile_all`
makes those calls on small problems, so that the compiled code lands in the cache and a
later run only loads it.  It imports every kernel module on the way (through the
computations that call them), which :mod:`ehsd.compute.jit`, imported by the kernels,
must not.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from ehsd.compute.jit import compiled_signatures, dispatchers

__all__ = ["compile_all", "compiled_signatures", "dispatchers"]


def compile_all(progress: Callable[[str, int, int], None] | None = None) -> dict[str, float]:
    """Compile every kernel for the argument types the library calls it with.

    Runs each computation of :mod:`ehsd.compute` that calls a kernel on a small problem
    (the paper's drive with a real PD link and a lead-lag, a single design and a batch;
    a small nonlinear step of the physical preset ``paper``; the digital real PD link's
    figures and response), so that the compiled code
    lands in the cache (:data:`CACHE_DIR`) and a later run only loads it.  Kernels
    already in the cache load in a moment.

    Parameters
    ----------
    progress : callable, optional
        Called as ``progress(stage, done, total)`` before each stage.

    Returns
    -------
    dict
        The wall time of each stage [s].
    """
    import numpy as np

    from ehsd.compute.frequency import margins
    from ehsd.compute.nonlinear import nonlinear_step
    from ehsd.compute.quality import following_error, step_quality
    from ehsd.compute.sampled import sampled_step_quality, sampled_step_response
    from ehsd.compute.simulation import step_response
    from ehsd.compute.stability import stability_limit
    from ehsd.model.links import LeadLag, RealPD
    from ehsd.model.parameters import preset
    from ehsd.model.physical import physical_preset

    drive = preset("paper")
    # a batch large enough for the parallel kernels (smaller ones run serially)
    batch = RealPD(k=np.linspace(2.0, 6.0, 16), T=np.linspace(0.0, 0.04, 16))
    stages: dict[str, Callable[[], object]] = {
        "step figures": lambda: (
            step_quality(drive, RealPD(k=6.0, T=0.04)),
            step_quality(drive, batch),
            step_quality(drive, LeadLag(k=2.0, T_1=0.05, T_2=0.005)),
        ),
        "step response": lambda: step_response(drive, RealPD(k=6.0, T=0.04)),
        "stability limit": lambda: stability_limit(drive, "real-pd", "T", {"k": 6.0}),
        "margins": lambda: margins(drive, batch),
        "ramp error": lambda: following_error(drive, batch, rate=1.0),
        # one signature serves every link, span, load and sampling (simulate --nonlinear)
        "nonlinear step": lambda: [
            nonlinear_step(
                physical_preset("paper"), RealPD(k=6.0, T=0.04), 0.27, samples=3, method=method
            )
            for method in ("rosenbrock", "dopri5")
        ],
        "digital link": lambda: (
            sampled_step_quality(drive, RealPD(k=6.0, T=0.04, T_in=1.17e-4), sample_time=1e-4),
            sampled_step_response(
                drive,
                RealPD(k=6.0, T=0.04, T_in=1.17e-4),
                np.linspace(0.0, 1e-3, 3),
                sample_time=1e-4,
            ),
        ),
    }
    timings: dict[str, float] = {}
    for done, (stage, run) in enumerate(stages.items()):
        if progress is not None:
            progress(stage, done, len(stages))
        start = time.perf_counter()
        run()
        timings[stage] = time.perf_counter() - start
    if progress is not None:
        progress("done", len(stages), len(stages))
    return timings
