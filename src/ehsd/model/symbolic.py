r"""Closed-loop transfer function of the drive in closed form, with sympy (eq. (4) of the paper).

The structural scheme of Fig. 3: the error :math:`e = U - k_{fb} y` passes the electronic
block :math:`k_{eb}`, the correcting link :math:`W_c = N_c/D_c`, the control winding
:math:`1/(T_{cw}s+1)`, the electrohydraulic amplifier :math:`k_{Qi}/(T_{2a}^2s^2+T_{1a}s+1)`
and the hydraulic cylinder :math:`1/(F s (T_c^2s^2+2\zeta_cT_cs+1))`.  With

.. math::

    P(s) = (T_{cw}s+1)(T_{2a}^2s^2+T_{1a}s+1)(T_c^2s^2+2\zeta_cT_cs+1),\qquad
    D_{EHSD} = \frac{k_{eb}k_{Qi}k_{fb}}{F},\qquad k_{yu} = \frac{1}{k_{fb}},

the closed loop is

.. math::

    W(s) = \frac{\Delta y(s)}{\Delta U(s)}
         = k_{yu}\,\frac{N_c(s)}{N_c(s) + s\,P(s)\,D_c(s)/D_{EHSD}},

which for the PD link :math:`W_c = Ts + k` is eq. (4) of the paper, with
:math:`a_0 = k`, :math:`a_1 = T + 1/D_{EHSD}`, ...  The coefficients are kept in terms of
the symbol :math:`D_{EHSD}`, as the paper prints them.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import sympy

from ehsd.errors import ParameterError

__all__ = ["LATEX_NAMES", "SYMBOLS", "SymbolicTF", "symbolic_transfer_function"]

#: LaTeX spelling of every parameter, as the paper writes it.
LATEX_NAMES: Mapping[str, str] = MappingProxyType(
    {
        "k_eb": "k_{eb}",
        "T_cw": "T_{cw}",
        "k_Qi": "k_{Qi}",
        "T_2a": "T_{2a}",
        "T_1a": "T_{1a}",
        "F": "F",
        "T_c": "T_{c}",
        "zeta_c": r"\zeta_{c}",
        "k_fb": "k_{fb}",
        "k": "k",
        "T": "T",
        "T_in": "T_{in}",
        "T_1": "T_{1}",
        "T_2": "T_{2}",
        "k_p": "k_{p}",
        "k_i": "k_{i}",
        "k_d": "k_{d}",
        "T_f": "T_{f}",
        "D_EHSD": "D_{EHSD}",
        "k_yu": "k_{yu}",
        "s": "s",
    }
)

#: The sympy symbols by parameter name (all ``positive=True``), including ``s``.
SYMBOLS: Mapping[str, Any] = MappingProxyType(
    {name: sympy.Symbol(name, positive=True) for name in LATEX_NAMES}
)

_DRIVE = ("k_eb", "T_cw", "k_Qi", "T_2a", "T_1a", "F", "T_c", "zeta_c", "k_fb")
_LINK_PARAMETERS: dict[str, tuple[str, ...]] = {
    "none": (),
    "ideal-pd": ("k", "T"),
    "real-pd": ("k", "T", "T_in"),
    "lead-lag": ("k", "T_1", "T_2"),
    "pid": ("k_p", "k_i", "k_d", "T_f"),
}
_ALL_LINK_PARAMETERS = frozenset(p for ps in _LINK_PARAMETERS.values() for p in ps)
_KNOWN = (*_DRIVE, *sorted(_ALL_LINK_PARAMETERS), "D_EHSD", "k_yu")
_LATEX_SYMBOLS = {SYMBOLS[name]: tex for name, tex in LATEX_NAMES.items()}

# Printed by hand so the factors keep the paper's order (sympy would sort them).
_DEFINITIONS_LATEX = (
    r"D_{EHSD} = \frac{k_{eb} k_{Qi} k_{fb}}{F}",
    r"k_{yu} = \frac{1}{k_{fb}}",
)
_DEFINITIONS_TEXT = ("D_EHSD = k_eb*k_Qi*k_fb/F", "k_yu = 1/k_fb")


def _sym(name: str) -> Any:
    return SYMBOLS[name]


def _definitions() -> dict[Any, Any]:
    """The paper's shorthands :math:`D_{EHSD}` and :math:`k_{yu}` as sympy expressions."""
    S = _sym
    return {
        S("D_EHSD"): S("k_eb") * S("k_Qi") * S("k_fb") / S("F"),
        S("k_yu"): 1 / S("k_fb"),
    }


@dataclass(frozen=True)
class SymbolicTF:
    r"""Closed-loop transfer function :math:`W(s) = k_{yu}\,N(s)/D(s)` in closed form.

    Normalised as eq. (4) of the paper: the numerator is the correcting link's numerator
    :math:`N_c(s)` and the denominator is :math:`N_c + s P D_c / D_{EHSD}`, so for the PD
    links its constant term is :math:`a_0 = k`.  Build it with
    :func:`symbolic_transfer_function`.

    Parameters
    ----------
    link
        Link type (``"none"``, ``"ideal-pd"``, ``"real-pd"``, ``"lead-lag"``, ``"pid"``).
    inertia
        Whether the real PD link keeps its inertia :math:`T_{in}`.
    numerator
        Coefficients :math:`b_m, \dots, b_0` of :math:`N(s)` (sympy expressions), highest
        power of :math:`s` first.
    denominator
        Coefficients :math:`a_n, \dots, a_0` of :math:`D(s)`, highest power first, in terms
        of the symbol :math:`D_{EHSD}`.

    Examples
    --------
    >>> tf = symbolic_transfer_function("real-pd")
    >>> tf.coefficients()["a1"]
    T + 1/D_EHSD
    >>> len(tf.denominator) - 1
    6
    """

    link: str
    inertia: bool
    numerator: tuple[Any, ...]
    denominator: tuple[Any, ...]

    # ------------------------------------------------------------------ structure
    def coefficients(self) -> dict[str, Any]:
        """Named coefficients: ``a_n .. a_0`` of the denominator, then ``b_m .. b_0``.

        Names carry the power of :math:`s` they multiply (``"a6"`` multiplies
        :math:`s^6`).

        Examples
        --------
        >>> c = symbolic_transfer_function("real-pd").coefficients()
        >>> list(c)
        ['a6', 'a5', 'a4', 'a3', 'a2', 'a1', 'a0', 'b1', 'b0']
        >>> c["a0"], c["b1"], c["a6"]
        (k, T, T_2a**2*T_c**2*T_cw/D_EHSD)
        """
        out: dict[str, Any] = {}
        for letter, coeffs in (("a", self.denominator), ("b", self.numerator)):
            n = len(coeffs) - 1
            for i, c in enumerate(coeffs):
                out[f"{letter}{n - i}"] = c
        return out

    def expression(self, *, definitions: bool = False) -> Any:
        r"""The transfer function :math:`W(s)` as one sympy expression.

        Parameters
        ----------
        definitions
            If true, :math:`D_{EHSD}` and :math:`k_{yu}` are replaced by their definitions
            in the drive parameters; otherwise they stay symbols, as in the paper.

        Examples
        --------
        >>> symbolic_transfer_function("none").expression().subs(SYMBOLS["s"], 0)
        k_yu
        """
        s = _sym("s")
        num = sum(c * s**p for p, c in enumerate(reversed(self.numerator)))
        den = sum(c * s**p for p, c in enumerate(reversed(self.denominator)))
        w = _sym("k_yu") * num / den
        if definitions:
            w = w.subs(_definitions())
        return w

    # ------------------------------------------------------------------ printing
    def latex(self) -> str:
        r"""LaTeX of :math:`W(s)` in the paper's notation, then the coefficient definitions.

        Lines are separated by ``\\`` and a newline, so the string can be placed in a
        ``gathered`` (or ``aligned``) environment.

        Examples
        --------
        >>> print(symbolic_transfer_function("ideal-pd").latex().splitlines()[1])
        a_{0} = k, \\
        """
        num = _poly_text(
            [sympy.latex(c, symbol_names=_LATEX_SYMBOLS) for c in self.numerator],
            "s",
            " ",
            "^{{{}}}",
            r"\left({}\right)",
        )
        if num == "1":
            num = "k_{yu}"
        elif sum(c != 0 for c in self.numerator) > 1:
            num = rf"k_{{yu}} \left({num}\right)"
        else:
            num = rf"k_{{yu}} {num}"
        n = len(self.denominator) - 1
        den = _poly_text([f"a_{{{n - i}}}" for i in range(n + 1)], "s", " ", "^{{{}}}", "({})")
        lines = [rf"W(s) = \frac{{\Delta y(s)}}{{\Delta U(s)}} = \frac{{{num}}}{{{den}}}"]
        for i, c in enumerate(reversed(self.denominator)):
            lines.append(f"a_{{{i}}} = {sympy.latex(c, symbol_names=_LATEX_SYMBOLS)}")
        lines.extend(_DEFINITIONS_LATEX)
        return ", \\\\\n".join(lines)

    def __str__(self) -> str:
        """Plain-text (ASCII) form: :math:`W(s)` on one line, then one definition a line."""
        num, den = self._text_fraction()
        lines = [f"W(s) = dy(s)/dU(s) = {num}/({den})"]
        for i, c in enumerate(reversed(self.denominator)):
            lines.append(f"a{i} = {sympy.sstr(c)}")
        lines.extend(_DEFINITIONS_TEXT)
        return "\n".join(lines)

    def pretty(self, *, unicode: bool = False) -> str:
        """Two-dimensional plain-text form (sympy's pretty printer), ASCII by default.

        Examples
        --------
        >>> print(symbolic_transfer_function("ideal-pd").pretty().splitlines()[-1])
        k_yu = 1/k_fb
        """
        num, den = self._text_fraction()
        width = max(len(num), len(den))
        head = "W(s) = "
        pad = " " * len(head)
        blocks = [
            "\n".join(
                (pad + num.center(width).rstrip(), head + "-" * width, pad + den.center(width))
            ).rstrip()
        ]
        for i, c in enumerate(reversed(self.denominator)):
            eq = sympy.Eq(sympy.Symbol(f"a{i}"), c)
            blocks.append(sympy.pretty(eq, use_unicode=unicode, wrap_line=False))
        blocks.extend(_DEFINITIONS_TEXT)
        return "\n".join(line.rstrip() for line in "\n\n".join(blocks).splitlines())

    def _text_fraction(self) -> tuple[str, str]:
        num = _poly_text([sympy.sstr(c) for c in self.numerator], "s", "*", "**{}", "({})")
        if num == "1":
            num = "k_yu"
        elif sum(c != 0 for c in self.numerator) > 1:
            num = f"k_yu*({num})"
        else:
            num = f"k_yu*{num}"
        n = len(self.denominator) - 1
        den = _poly_text([f"a{n - i}" for i in range(n + 1)], "s", "*", "**{}", "({})")
        return num, den

    # ------------------------------------------------------------------ numbers
    def substitute(self, values: Mapping[str, float]) -> tuple[list[float], list[float]]:
        r"""Numeric numerator and denominator of :math:`W(s)` for SI parameter values.

        The numerator includes the factor :math:`k_{yu}`, so ``num/den`` is :math:`W(s)`
        itself (highest power first).  :math:`D_{EHSD}` is computed from
        ``k_eb, k_Qi, k_fb, F`` unless given, and :math:`k_{yu}` from ``k_fb`` unless given.

        Parameters
        ----------
        values
            Parameter values in SI units keyed by name (``"k_eb"``, ``"T_cw"``, ...,
            ``"k"``, ``"T"``; also ``"D_EHSD"``, ``"k_yu"``).

        Raises
        ------
        ParameterError
            If a needed value is missing, a key is unknown or belongs to another link, or a
            value is not a finite number of the right sign.

        Examples
        --------
        >>> tf = symbolic_transfer_function("ideal-pd")
        >>> num, den = tf.substitute({"D_EHSD": 10.0, "k_yu": 0.01, "k": 6.0, "T": 0.0,
        ...     "T_cw": 0.01, "T_2a": 1e-3, "T_1a": 1e-3, "T_c": 2e-3, "zeta_c": 0.25})
        >>> num, den[-2:]
        ([0.0, 0.06], [0.1, 6.0])
        """
        v = self._check_values(values)
        D = v["D_EHSD"] if "D_EHSD" in v else v["k_eb"] * v["k_Qi"] * v["k_fb"] / v["F"]
        k_yu = v["k_yu"] if "k_yu" in v else 1.0 / v["k_fb"]
        args = [v.get(name, 0.0) for name in self._free] + [D]
        num, den = self._numeric(*args)
        return [k_yu * float(c) for c in num], [float(c) for c in den]

    @functools.cached_property
    def _free(self) -> tuple[str, ...]:
        """Names of the parameters the coefficients depend on, besides ``D_EHSD``."""
        syms: set[Any] = set()
        for c in (*self.numerator, *self.denominator):
            syms |= sympy.sympify(c).free_symbols
        return tuple(sorted(str(x) for x in syms if str(x) != "D_EHSD"))

    @functools.cached_property
    def _numeric(self) -> Callable[..., tuple[list[float], list[float]]]:
        args = [_sym(name) for name in (*self._free, "D_EHSD")]
        fn = sympy.lambdify(args, [list(self.numerator), list(self.denominator)], modules="math")
        return fn  # type: ignore[no-any-return]

    def _check_values(self, values: Mapping[str, float]) -> dict[str, float]:
        own = set(_LINK_PARAMETERS[self.link])
        if self.link == "real-pd" and not self.inertia:
            own.discard("T_in")
        out: dict[str, float] = {}
        for key, raw in values.items():
            if key not in _KNOWN:
                raise ParameterError(key, raw, f"one of {', '.join(_KNOWN)}")
            value = _as_float(key, raw, positive=key in (*_DRIVE, "D_EHSD", "k_yu"))
            if key in _ALL_LINK_PARAMETERS and key not in own:
                if key == "T_in" and self.link == "real-pd":
                    if value == 0.0:
                        continue
                    expected = "0 here: inertia=False sets T_in = 0 (eq. 4); use inertia=True"
                else:
                    takes = ", ".join(sorted(own)) or "no link parameters"
                    expected = f"no value: link {self.link!r} takes {takes}"
                raise ParameterError(key, raw, expected)
            out[key] = value
        needed = [name for name in self._free if name not in out]
        if "D_EHSD" not in out:
            needed += [name for name in ("k_eb", "k_Qi", "k_fb", "F") if name not in out]
        if "k_yu" not in out and "k_fb" not in out:
            needed.append("k_fb")
        if needed:
            name = sorted(set(needed))[0]
            raise ParameterError(name, "missing", f"a value for link {self.link!r}")
        return out


def _as_float(key: str, raw: object, *, positive: bool) -> float:
    if isinstance(raw, bool):
        raise ParameterError(key, raw, "a number, not a boolean")
    try:
        value = float(raw)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(key, raw, "a number") from None
    if not math.isfinite(value):
        raise ParameterError(key, raw, "a finite number")
    if positive and not value > 0:
        raise ParameterError(key, raw, "a number > 0")
    if not positive and value < 0:
        raise ParameterError(key, raw, "a number >= 0")
    return value


def _poly_text(coeffs: list[str], s: str, times: str, power: str, group: str) -> str:
    """``c_n s^n + ... + c_0`` from printed coefficients (highest power first), skipping zeros.

    ``power`` formats the exponent (``"^{{{}}}"`` or ``"**{}"``), ``group`` wraps a
    coefficient that is a sum.
    """
    n = len(coeffs) - 1
    terms = []
    for i, c in enumerate(coeffs):
        p = n - i
        if c == "0":
            continue
        var = "" if p == 0 else (s if p == 1 else s + power.format(p))
        if not var:
            terms.append(c)
        elif c == "1":
            terms.append(var)
        elif "+" in c or " - " in c:
            terms.append(group.format(c) + times + var)
        else:
            terms.append(c + times + var)
    return " + ".join(terms) if terms else "0"


def _link_polynomials(link: str, inertia: bool) -> tuple[Any, Any]:
    """:math:`N_c(s)` and :math:`D_c(s)` of each link, as in :mod:`ehsd.model.links`."""
    S = _sym
    s = S("s")
    if link == "none":
        return sympy.Integer(1), sympy.Integer(1)
    if link == "ideal-pd" or (link == "real-pd" and not inertia):
        return S("T") * s + S("k"), sympy.Integer(1)
    if link == "real-pd":
        return S("T") * s + S("k"), S("T_in") * s + 1
    if link == "lead-lag":
        return S("k") * S("T_1") * s + S("k"), S("T_2") * s + 1
    kp, ki, kd, tf = S("k_p"), S("k_i"), S("k_d"), S("T_f")
    return (kp * tf + kd) * s**2 + (kp + ki * tf) * s + ki, tf * s**2 + s


def symbolic_transfer_function(link: str = "real-pd", *, inertia: bool = False) -> SymbolicTF:
    r"""Closed-loop transfer function of the drive with a correcting link, in closed form.

    :math:`W(s) = k_{yu} N_c / (N_c + s P D_c / D_{EHSD})`; for ``"real-pd"`` without
    inertia (or ``"ideal-pd"``) this is eq. (4) of the paper.  Results are cached: equal
    arguments return the same object.

    Parameters
    ----------
    link
        ``"none"`` (:math:`W_c = 1`), ``"ideal-pd"`` (eq. 1, :math:`Ts + k`), ``"real-pd"``
        (eq. 2, :math:`(Ts + k)/(T_{in}s + 1)`), ``"lead-lag"``
        (:math:`k(T_1s+1)/(T_2s+1)`) or ``"pid"``
        (:math:`k_p + k_i/s + k_d s/(T_f s + 1)`).
    inertia
        Only for ``"real-pd"``: keep :math:`T_{in}` (7th-order denominator, not printed in
        the paper).  If false, :math:`T_{in} = 0` as the paper assumes for eq. (4).

    Raises
    ------
    ParameterError
        If ``link`` is unknown, or ``inertia`` is set for a link other than ``"real-pd"``.

    Examples
    --------
    >>> tf = symbolic_transfer_function("real-pd")
    >>> tf.coefficients()["a2"]
    (T_1a + 2*T_c*zeta_c + T_cw)/D_EHSD
    >>> len(symbolic_transfer_function("real-pd", inertia=True).denominator) - 1
    7
    """
    if link not in _LINK_PARAMETERS:
        raise ParameterError("link", link, f"one of {', '.join(_LINK_PARAMETERS)}")
    if inertia and link != "real-pd":
        raise ParameterError(
            "inertia", inertia, f"False for link {link!r}: only 'real-pd' has the inertia T_in"
        )
    return _build(link, bool(inertia))


@functools.lru_cache(maxsize=8)  # 6 valid (link, inertia) pairs; arguments checked by caller
def _build(link: str, inertia: bool) -> SymbolicTF:
    """Expand the closed loop (slow part of :func:`symbolic_transfer_function`, cached)."""
    S = _sym
    s = S("s")
    n_c, d_c = _link_polynomials(link, inertia)
    p = (
        (S("T_cw") * s + 1)
        * (S("T_2a") ** 2 * s**2 + S("T_1a") * s + 1)
        * (S("T_c") ** 2 * s**2 + 2 * S("zeta_c") * S("T_c") * s + 1)
    )
    n_coeffs = [sympy.expand(c) for c in sympy.Poly(n_c, s).all_coeffs()]
    p_coeffs = [sympy.expand(c) for c in sympy.Poly(sympy.expand(s * p * d_c), s).all_coeffs()]
    degree = max(len(n_coeffs), len(p_coeffs)) - 1
    n_full = [sympy.Integer(0)] * (degree + 1 - len(n_coeffs)) + n_coeffs
    p_full = [sympy.Integer(0)] * (degree + 1 - len(p_coeffs)) + p_coeffs
    # The link's part and the plant's part stay apart, so a1 prints as T + 1/D_EHSD and
    # the plant's part as one polynomial over D_EHSD, as in the paper.
    den = tuple(nc + pc / S("D_EHSD") for nc, pc in zip(n_full, p_full, strict=True))
    return SymbolicTF(link=link, inertia=inertia, numerator=tuple(n_coeffs), denominator=den)
