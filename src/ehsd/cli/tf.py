"""``ehsd tf``: the closed-loop transfer function W(s), eq. (4) of the paper."""

from __future__ import annotations

import sys
from typing import Annotated

import numpy as np
import typer

import ehsd
from ehsd.cli.app import command
from ehsd.cli.options import ConfigArg, JsonOpt, KOpt, TinOpt, TOpt, configure
from ehsd.cli.output import print_json
from ehsd.errors import ConfigError
from ehsd.report.text import fmt, link_label

__all__ = ["tf"]

_EXAMPLES = """Examples:

\b
  ehsd tf                                 # W(s) of eq. (4) with the paper's numbers
  ehsd tf --k 4 --T "20 ms" --json
  ehsd tf --symbolic                      # closed form in the drive's parameters
  ehsd tf --T-in "0.1 ms" --latex         # real PD with inertia, 7th order
"""


def _poly_text(coefficients: int, letter: str) -> str:
    terms = []
    for power in range(coefficients - 1, -1, -1):
        var = "" if power == 0 else ("·s" if power == 1 else f"·s^{power}")
        terms.append(f"{letter}{power}{var}")
    return " + ".join(terms)


@command("tf", epilog=_EXAMPLES)
def tf(
    config: ConfigArg = None,
    k: KOpt = None,
    T: TOpt = None,
    T_in: TinOpt = None,
    json_out: JsonOpt = False,
    symbolic: Annotated[
        bool, typer.Option("--symbolic", help="Print the closed form (plain text).")
    ] = False,
    latex: Annotated[bool, typer.Option("--latex", help="Print the closed form as LaTeX.")] = False,
) -> None:
    """Print the closed-loop transfer function W(s), eq. (4) of the paper.

    W(s) = Δy(s)/ΔU(s) = k_yu·b(s)/a(s) with the coefficients a_n .. a_0 and
    b_m .. b_0 for the configured drive and link (for the PD links a0 = k and
    a1 = T + 1/D_EHSD).  With --symbolic or --latex the coefficients are printed in
    closed form in terms of the drive's parameters instead, for every kind of link.
    """
    if json_out and (symbolic or latex):
        raise ConfigError("--json cannot be combined with --symbolic or --latex")
    cfg = configure(config, k=k, T=T, T_in=T_in)
    if symbolic or latex:
        from ehsd.model.symbolic import symbolic_transfer_function

        idle = cfg.link.inertia
        inertia = idle is not None and float(getattr(cfg.link, idle)) > 0
        closed = symbolic_transfer_function(cfg.link.kind, inertia=inertia)
        blocks = []
        if symbolic:
            blocks.append(str(closed))
        if latex:
            blocks.append(closed.latex())
        sys.stdout.write("\n\n".join(blocks) + "\n")
        return
    w = ehsd.transfer_function(cfg.drive, cfg.link)
    if json_out:
        print_json({**w.to_dict(), "link": cfg.link.describe()})
        return
    num = np.asarray(w.numerator, dtype=float).tolist()
    den = np.asarray(w.denominator, dtype=float).tolist()
    lines = [
        f"W(s) = Δy(s)/ΔU(s) = k_yu·({_poly_text(len(num), 'b')}) / ({_poly_text(len(den), 'a')})",
        f"link: {link_label(cfg.link)}",
        f"D_EHSD = {fmt(w.D_EHSD, 10)} 1/s",
        f"k_yu = {fmt(w.k_yu, 10)} m/V",
    ]
    for letter, coefficients in (("a", den), ("b", num)):
        n = len(coefficients) - 1
        for i, c in enumerate(coefficients):
            lines.append(f"{letter}{n - i} = {fmt(c, 10)}")
    sys.stdout.write("\n".join(lines) + "\n")
