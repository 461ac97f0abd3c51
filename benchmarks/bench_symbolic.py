"""Benchmark: the closed form of the transfer function, cold, for every kind of link.

Times, in one run, ``ehsd.symbolic_transfer_function(kind)`` built cold (its cache and
sympy's cleared) for every registered kind, against what a sympy user would write for the same
closed loop: the blocks of Fig. 3 as a rational function,
``cancel(forward / (1 + k_fb·forward + feedback))``, then the coefficients of its
denominator collected in powers of s.  Both give the same W(s) (checked on a substitution
of the paper's drive).  ``ehsd tf --symbolic`` and the study's report pay this once per
process (it was a timed assertion, < 2 s for the PID, in the tests before).

Usage::

    python benchmarks/bench_symbolic.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from types import SimpleNamespace
from typing import Any

import sympy as sp
from sympy.core.cache import clear_cache

import ehsd
from ehsd.design.bounds import search_space
from ehsd.model import symbolic


def _by_hand(kind: str) -> sp.Expr:
    """W(s) from the blocks, as a sympy user would form it (no normalisation)."""
    cls = ehsd.LINK_TYPES[kind]
    S = {n: sp.Symbol(n, positive=True) for n in (*ehsd.DRIVE_UNITS, *cls.PARAMETERS, "s")}
    s = S["s"]
    p = SimpleNamespace(**{n: S[n] for n in cls.PARAMETERS})
    if cls.inertia is not None:
        setattr(p, cls.inertia, 0)
    d = SimpleNamespace(**{n: S[n] for n in ehsd.DRIVE_UNITS})
    for name, value in cls.drive_change(d, p).items():  # e.g. a leakage changes the drive
        setattr(d, name, value)

    def rational(coefficients: list[object]) -> sp.Expr:
        n = len(coefficients) - 1
        return sum(sp.nsimplify(c) * s ** (n - i) for i, c in enumerate(coefficients))

    num, den = cls.series(p)
    w_c = rational(num) / rational(den)
    winding = d.k_eb / (d.T_cw * s + 1)  # voltage -> current
    amplifier = d.k_Qi / (d.T_2a**2 * s**2 + d.T_1a * s + 1)  # current -> flow
    cylinder = 1 / (d.F * s * (d.T_c**2 * s**2 + 2 * d.zeta_c * d.T_c * s + 1))  # flow -> y
    forward = w_c * winding * amplifier * cylinder
    loop = d.k_fb * forward
    fb = cls.feedback(p, d)
    if fb is not None:  # the additional feedback of y, joining at the link's point
        f = rational(fb[0]) / rational(fb[1])
        after = {
            "input": forward,  # at the electronic block's input, in volts
            "current": d.k_eb * amplifier * cylinder,  # after the winding: i - k_eb u_f
            "flow": cylinder,  # at the cylinder's flow, in m^3/s
        }[cls.point]
        loop = loop + f * after
    w = sp.cancel(forward / (1 + loop))
    _, denom = sp.fraction(w)
    sp.Poly(denom, s).all_coeffs()
    return w


def measure(repeat: int = 3) -> dict[str, Any]:
    """Run the benchmark: per kind the best cold times [s] of ehsd and of the hand-written
    sympy closed loop, and whether both give the same W(s)."""
    symbolic.symbolic_transfer_function("real-pd")  # sympy's own first-use cost, not timed
    _by_hand("real-pd")
    kinds = []
    for kind in ehsd.LINK_TYPES:
        ours, theirs = [], []
        for _ in range(repeat):
            symbolic._build.cache_clear()
            clear_cache()  # sympy's own cache too: every run is cold
            t0 = time.perf_counter()
            closed = symbolic.symbolic_transfer_function(kind)
            ours.append(time.perf_counter() - t0)
            clear_cache()
            t0 = time.perf_counter()
            w = _by_hand(kind)
            theirs.append(time.perf_counter() - t0)
        values = {**ehsd.preset("paper").as_dict()}
        cls = ehsd.LINK_TYPES[kind]
        bounds, held = search_space(ehsd.preset("paper"), kind)
        values.update({n: (lo + hi) / 2 for n, (lo, hi) in bounds.items()})
        values.update(held)
        if cls.inertia is not None:
            values[cls.inertia] = 0.0
        num, den = closed.substitute(values)  # type: ignore[arg-type]
        s0 = 3.0 + 40.0j
        ours_w = complex(sum(c * s0 ** (len(num) - 1 - i) for i, c in enumerate(num))) / complex(
            sum(c * s0 ** (len(den) - 1 - i) for i, c in enumerate(den))
        )
        subs = {sp.Symbol(k, positive=True): v for k, v in values.items()}
        subs[sp.Symbol("s", positive=True)] = s0
        hand_w = complex(w.subs(subs).evalf())
        agree = abs(ours_w - hand_w) <= 1e-9 * abs(hand_w)
        kinds.append({"kind": kind, "ehsd": min(ours), "by_hand": min(theirs), "agree": agree})
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return {"kinds": kinds, "repeat": repeat, "load": load, "sympy": sp.__version__}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="timed runs (default 3)")
    args = parser.parse_args()
    r = measure(args.repeat)
    print(f"{'kind':<18}{'ehsd [s]':>10}{'by hand [s]':>13}{'ratio':>8}")
    for k in r["kinds"]:
        print(
            f"{k['kind']:<18}{k['ehsd']:>10.3f}{k['by_hand']:>13.3f}"
            f"{k['by_hand'] / k['ehsd']:>7.1f}×" + ("" if k["agree"] else "  DISAGREE")
        )
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, sympy {sp.__version__}; load {r['load']:.2f}; best of "
        f"{args.repeat}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
