"""Compiled per-design kernels (numba) behind the batched simulation and step metrics.

Why compiled: a measured profile of the numpy formulation on 10^4 designs of order 7
(batched ``scipy.linalg.expm`` 13 µs/design, ``numpy.linalg.eigvals`` 7 µs/design, batched
7×7 matmul over a 512-sample horizon 80 µs/design) put it above python-control's own
per-design cost divided by the 300× target.  Here every design runs start to finish in
one compiled call, in parallel over designs; there is no Python loop per design or per
time step.

The modules, by responsibility (all exact up to rounding):

* :mod:`~ehsd.compute.kernels.linalg`: small dense algebra, the matrix exponential
  ([7/7] Padé with scaling and squaring), balancing, the padded step of the loops;
* :mod:`~ehsd.compute.kernels.poly`: the tests on the characteristic polynomial
  (Routh–Hurwitz stability, decay rate, bounds of the spectral radius, the ISE);
* :mod:`~ehsd.compute.kernels.series`: the Taylor series between two samples, their
  roots and integrals;
* :mod:`~ehsd.compute.kernels.events`: the events between samples and the running
  figures they make (shared with the sampled-data kernel,
  :mod:`ehsd.compute._sampled_kernel`);
* :mod:`~ehsd.compute.kernels.slots`: the output slots ``F_*``, ``I_*``;
* :mod:`~ehsd.compute.kernels.tail`: the tail of a slow mode, in closed form;
* :mod:`~ehsd.compute.kernels.step`: the drivers of the step figures
  (:func:`step_metrics`);
* :mod:`~ehsd.compute.kernels.response`: the response at the samples
  (:func:`grid_response`).

This package re-exports the kernels the rest of ehsd calls; the output slots are
:mod:`~ehsd.compute.kernels.slots`'s.
"""

from __future__ import annotations

from ehsd.compute.kernels.events import TAIL
from ehsd.compute.kernels.poly import (
    FAST_REAL,
    hurwitz_many,
    poly_decay_rate,
    poly_hurwitz,
    poly_rho_bound,
    poly_step_radius,
)
from ehsd.compute.kernels.response import grid_response
from ehsd.compute.kernels.series import JMAX
from ehsd.compute.kernels.step import step_metrics, step_metrics_serial
from ehsd.compute.kernels.tail import JUMP_SPAN, REAL_CHECK

__all__ = [
    "FAST_REAL",
    "JMAX",
    "JUMP_SPAN",
    "REAL_CHECK",
    "TAIL",
    "grid_response",
    "hurwitz_many",
    "poly_decay_rate",
    "poly_hurwitz",
    "poly_rho_bound",
    "poly_step_radius",
    "step_metrics",
    "step_metrics_serial",
]
