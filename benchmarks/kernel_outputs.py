"""The kernels' outputs on the benchmark grids, to compare two trees bit for bit.

A restructuring of the compiled kernels must not change a bit of what they return.  This
dumps every numeric field of the step figures (the 100 × 100 real-PD grid, with and
without T_in; an ideal PD, a PID, velocity feedback), the digital link's figures (three
sample times × Tustin, ZOH with its delay, backward Euler), a step response and the
nonlinear drive's figures (both methods, T_in = 0 and 1.17e-4) into one ``.npz``;
``--compare`` then names every array that differs (NaN equal to NaN).

Usage::

    PYTHONPATH=<old tree>/src python benchmarks/kernel_outputs.py old.npz
    PYTHONPATH=<new tree>/src python benchmarks/kernel_outputs.py new.npz
    python benchmarks/kernel_outputs.py --compare old.npz new.npz   # exit 1 when any differs
"""

from __future__ import annotations

import dataclasses
import sys
from typing import Any

import numpy as np


def _fields(prefix: str, obj: Any, out: dict[str, np.ndarray]) -> None:
    if dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            _fields(f"{prefix}.{f.name}", getattr(obj, f.name), out)
    elif isinstance(obj, tuple) and hasattr(obj, "_fields"):
        for name in obj._fields:
            _fields(f"{prefix}.{name}", getattr(obj, name), out)
    elif isinstance(obj, (tuple, list)):
        for i, v in enumerate(obj):
            _fields(f"{prefix}[{i}]", v, out)
    elif isinstance(obj, dict):
        for k, v in obj.items():
            _fields(f"{prefix}[{k}]", v, out)
    else:
        try:
            a = np.asarray(obj)
        except (TypeError, ValueError):
            return
        if a.dtype.kind in "fiucb":
            out[prefix] = a


def dump(path: str) -> None:
    import ehsd
    from ehsd.compute.nonlinear import nonlinear_step
    from ehsd.compute.sampled import sampled_step_quality
    from ehsd.model.links import RealPD
    from ehsd.model.physical import physical_preset

    out: dict[str, np.ndarray] = {}
    drive = ehsd.preset("paper")
    k = np.linspace(0.5, 12.0, 100)
    T = np.linspace(0.0, 0.08, 100)
    grid = ehsd.RealPD(k=k[:, None], T=T[None, :])
    _fields("step", ehsd.step_quality(drive, grid), out)
    _fields(
        "step_Tin",
        ehsd.step_quality(drive, ehsd.RealPD(k=k[:, None], T=T[None, :], T_in=1.17e-4)),
        out,
    )
    _fields("ideal", ehsd.step_quality(drive, ehsd.IdealPD(k=k[:, None], T=T[None, :])), out)
    _fields(
        "pid",
        ehsd.step_quality(
            drive,
            ehsd.PID(
                k_p=np.linspace(1, 8, 20)[:, None],
                k_i=np.linspace(0.0, 20.0, 20)[None, :],
                k_d=0.2,
                T_f=1e-3,
            ),
        ),
        out,
    )
    _fields(
        "velfb",
        ehsd.step_quality(drive, ehsd.VelocityFeedback(k_v=np.linspace(0.0, 0.5, 50), T_v=1e-3)),
        out,
    )
    g2 = ehsd.RealPD(
        k=np.linspace(1, 8, 30)[:, None], T=np.linspace(0, 0.06, 30)[None, :], T_in=1.17e-4
    )
    for ts in (1e-4, 1e-3, 5e-3):
        for m in ("tustin", "zoh", "backward-euler"):
            q = sampled_step_quality(drive, g2, sample_time=ts, method=m, delay=m == "zoh")
            _fields(f"sampled_{ts}_{m}", q, out)
    resp = ehsd.step_response(drive, ehsd.RealPD(k=6.0, T=0.04))
    _fields("resp", resp, out)
    physical = physical_preset("paper")
    kk, TT = np.meshgrid(np.linspace(1.0, 8.0, 12), np.linspace(0.0, 0.06, 8), indexing="ij")
    for method in ("rosenbrock", "dopri5"):
        for T_in in (0.0, 1.17e-4):
            link = RealPD(k=kk.ravel(), T=TT.ravel(), T_in=T_in)
            figs, _ = nonlinear_step(physical, link, 27.0, method=method)
            _fields(f"nl_{method}_{T_in}", figs, out)
    np.savez(path, **out)
    print(len(out), "arrays ->", path)


def compare(a: str, b: str) -> int:
    A = np.load(a)
    B = np.load(b)
    bad = 0
    for key in sorted(set(A) | set(B)):
        if key not in A or key not in B:
            print("missing", key, key in A, key in B)
            bad += 1
            continue
        x, y = A[key], B[key]
        if (
            x.shape != y.shape
            or x.dtype != y.dtype
            or not np.array_equal(x, y, equal_nan=x.dtype.kind == "f")
        ):
            print("DIFFERS", key, x.shape, y.shape)
            bad += 1
    print(f"{len(A)} arrays compared, {bad} differ")
    return 1 if bad else 0


if __name__ == "__main__":
    if sys.argv[1] == "--compare":
        sys.exit(compare(sys.argv[2], sys.argv[3]))
    dump(sys.argv[1])
