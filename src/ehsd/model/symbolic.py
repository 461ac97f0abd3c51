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
from types import MappingProxyType, SimpleNamespace
from typing import Any

import sympy

from ehsd.errors import ParameterError
from ehsd.model.links import LINK_TYPES, link_class
from ehsd.model.parameters import DriveParameters

__all__ = ["LATEX_NAMES", "SYMBOLS", "SymbolicTF", "symbolic_transfer_function"]


def _latex_names() -> dict[str, str]:
    """LaTeX of the drive's parameters, every registered link's, and the paper's shorthands."""
    names = {n: p.latex for n, p in DriveParameters.PARAMETERS.items()}
    for cls in LINK_TYPES.values():
        for n, p in cls.PARAMETERS.items():
            if names.setdefault(n, p.latex) != p.latex:
                raise TypeError(f"parameter {n!r} of {cls.kind} has a second LaTeX name")
    names.update({"D_EHSD": "D_{EHSD}", "k_yu": "k_{yu}", "s": "s"})
    return names


#: LaTeX spelling of every parameter, as the paper writes it.
LATEX_NAMES: Mapping[str, str] = MappingProxyType(_latex_names())

#: The sympy symbols by parameter name (all ``positive=True``), including ``s``.
SYMBOLS: Mapping[str, Any] = MappingProxyType(
    {name: sympy.Symbol(name, positive=True) for name in LATEX_NAMES}
)

_DRIVE = tuple(DriveParameters.PARAMETERS)


def _link_parameters() -> frozenset[str]:
    """Every parameter name of a registered kind (kinds may be registered later)."""
    return frozenset(p for cls in LINK_TYPES.values() for p in cls.PARAMETERS)


def _latex_symbols() -> dict[Any, str]:
    return {_sym(name): tex for name, tex in _latex_names().items()}


# Printed by hand so the factors keep the paper's order (sympy would sort them).
_DEFINITIONS_LATEX = (
    r"D_{EHSD} = \frac{k_{eb} k_{Qi} k_{fb}}{F}",
    r"k_{yu} = \frac{1}{k_{fb}}",
)
_DEFINITIONS_TEXT = ("D_EHSD = k_eb*k_Qi*k_fb/F", "k_yu = 1/k_fb")


def _sym(name: str) -> Any:
    return sympy.Symbol(name, positive=True)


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

    Normalised as eq. (4) of the paper: for a series link the numerator is the correcting
    link's numerator :math:`N_c(s)` and the denominator is :math:`N_c + s P D_c / D_{EHSD}`,
    so for the PD links its constant term is :math:`a_0 = k`; an additional feedback
    :math:`u_f = (N_f/D_f)\,y` makes them :math:`N_c D_f` and
    :math:`N_c (D_f + k_{yu} N_f) + s P D_c D_f / D_{EHSD}`.  Build it with
    :func:`symbolic_transfer_function`.

    Parameters
    ----------
    link
        The kind of link (a name of :data:`ehsd.LINK_TYPES`).
    inertia
        Whether the link keeps its inertia (:attr:`ehsd.Link.inertia`: the real PD
        link's :math:`T_{in}`, the velocity feedback's :math:`T_v`).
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
        symbols = _latex_symbols()
        num = _poly_text(
            [sympy.latex(c, symbol_names=symbols) for c in self.numerator],
            "s",
            " ",
            "^{{{}}}",
            r"\left({}\right)",
        )
        num = self._with_gain(num, "k_{yu}", " ", r"\left({}\right)")
        n = len(self.denominator) - 1
        den = _poly_text([f"a_{{{n - i}}}" for i in range(n + 1)], "s", " ", "^{{{}}}", "({})")
        lines = [rf"W(s) = \frac{{\Delta y(s)}}{{\Delta U(s)}} = \frac{{{num}}}{{{den}}}"]
        for i, c in enumerate(reversed(self.denominator)):
            lines.append(f"a_{{{i}}} = {sympy.latex(c, symbol_names=symbols)}")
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

    def _with_gain(self, num: str, gain: str, times: str, group: str) -> str:
        """The numerator's text ``num`` times the gain (in ``group`` if it has several
        terms), or the gain alone where the numerator is 1."""
        if num == "1":
            return gain
        terms = sum(c != 0 for c in self.numerator)
        return gain + times + (group.format(num) if terms > 1 else num)

    def _text_fraction(self) -> tuple[str, str]:
        num = _poly_text([sympy.sstr(c) for c in self.numerator], "s", "*", "**{}", "({})")
        num = self._with_gain(num, "k_yu", "*", "({})")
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
        args = [v.get(name, 0.0) for name in self._free] + [D, k_yu]
        num, den = self._numeric(*args)
        return [k_yu * float(c) for c in num], [float(c) for c in den]

    @functools.cached_property
    def _free(self) -> tuple[str, ...]:
        """Names of the parameters the coefficients depend on, besides ``D_EHSD``."""
        syms: set[Any] = set()
        for c in (*self.numerator, *self.denominator):
            syms |= sympy.sympify(c).free_symbols
        return tuple(sorted(str(x) for x in syms if str(x) not in ("D_EHSD", "k_yu")))

    @functools.cached_property
    def _numeric(self) -> Callable[..., tuple[list[float], list[float]]]:
        args = [_sym(name) for name in (*self._free, "D_EHSD", "k_yu")]
        fn = sympy.lambdify(args, [list(self.numerator), list(self.denominator)], modules="math")
        return fn  # type: ignore[no-any-return]

    def _check_values(self, values: Mapping[str, float]) -> dict[str, float]:
        cls = link_class(self.link)
        own = set(cls.PARAMETERS)
        idle = cls.inertia if (cls.inertia is not None and not self.inertia) else None
        own.discard(idle or "")
        everyone = _link_parameters()
        known = (*_DRIVE, *sorted(everyone), "D_EHSD", "k_yu")
        out: dict[str, float] = {}
        for key, raw in values.items():
            if key not in known:
                raise ParameterError(key, raw, f"one of {', '.join(known)}")
            value = _as_float(key, raw, positive=key in (*_DRIVE, "D_EHSD", "k_yu"))
            if key in everyone and key not in own:
                if key == idle:
                    if value == 0.0:
                        continue
                    paper = " (eq. 4)" if self.link == "real-pd" else ""
                    expected = f"0 here: inertia=False sets {key} = 0{paper}; use inertia=True"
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


def symbolic_transfer_function(link: str = "real-pd", *, inertia: bool = False) -> SymbolicTF:
    r"""Closed-loop transfer function of the drive with a correcting link, in closed form.

    :math:`W(s) = k_{yu} N_c / (N_c + s P D_c / D_{EHSD})` for a series link; for
    ``"real-pd"`` without inertia (or ``"ideal-pd"``) this is eq. (4) of the paper.  An
    additional feedback :math:`u_f = (N_f/D_f)\,y` joins the gauge:
    :math:`W = k_{yu} N_c D_f / (N_c (D_f + k_{yu} N_f) + s P D_c D_f / D_{EHSD})`; a link
    that changes the drive's blocks enters :math:`P` and :math:`D_{EHSD}`.  Each kind's
    polynomials are those of its class (:meth:`ehsd.Link.series`, ...).  Results are
    cached: equal arguments return the same object.

    Parameters
    ----------
    link
        The kind (a name of :data:`ehsd.LINK_TYPES`): ``"none"`` (:math:`W_c = 1`),
        ``"ideal-pd"`` (eq. 1, :math:`Ts + k`), ``"real-pd"`` (eq. 2,
        :math:`(Ts + k)/(T_{in}s + 1)`), ``"lead-lag"`` (:math:`k(T_1s+1)/(T_2s+1)`),
        ``"pid"`` (:math:`k_p + k_i/s + k_d s/(T_f s + 1)`), ``"acceleration-fb"``,
        ``"velocity-fb"``, ...
    inertia
        Keep the link's inertia (:attr:`ehsd.Link.inertia`, the real PD link's
        :math:`T_{in}`: a 7th-order denominator, not printed in the paper).  If false it is
        0, as the paper assumes for eq. (4).  Only for kinds that have one.

    Raises
    ------
    ParameterError
        If ``link`` is unknown, or ``inertia`` is set for a kind without an inertia.

    Examples
    --------
    >>> tf = symbolic_transfer_function("real-pd")
    >>> tf.coefficients()["a2"]
    (T_1a + 2*T_c*zeta_c + T_cw)/D_EHSD
    >>> len(symbolic_transfer_function("real-pd", inertia=True).denominator) - 1
    7
    """
    cls = link_class(link)
    if inertia and cls.inertia is None:
        has = [k for k, c in LINK_TYPES.items() if c.inertia is not None]
        raise ParameterError(
            "inertia",
            inertia,
            f"False for link {link!r}: only {', '.join(repr(k) for k in has)} have an inertia",
        )
    return _build(cls.kind, bool(inertia))


def _expand_coefficients(expr: Any, s: Any) -> list[Any]:
    return [sympy.expand(c) for c in sympy.Poly(sympy.expand(expr), s).all_coeffs()]


@functools.lru_cache(maxsize=64)  # (kind, inertia) pairs; arguments checked by the caller
def _build(link: str, inertia: bool) -> SymbolicTF:
    """Expand the closed loop (slow part of :func:`symbolic_transfer_function`, cached)."""
    S = _sym
    s = S("s")
    cls = link_class(link)
    p = SimpleNamespace(**{name: S(name) for name in cls.PARAMETERS})
    if cls.inertia is not None and not inertia:
        setattr(p, cls.inertia, sympy.Integer(0))
    d = SimpleNamespace(**{name: S(name) for name in _DRIVE})
    changes = cls.drive_change(d, p)
    for name, value in changes.items():
        setattr(d, name, value)
    num_c, den_c = (_polynomial(c, s) for c in cls.series(p))
    fb = cls.feedback(p, d)
    num_f, den_f = (
        (sympy.Integer(0), sympy.Integer(1))
        if fb is None
        else (_polynomial(fb[0], s), _polynomial(fb[1], s))
    )
    plant = (
        (d.T_cw * s + 1)
        * (d.T_2a**2 * s**2 + d.T_1a * s + 1)
        * (d.T_c**2 * s**2 + 2 * d.zeta_c * d.T_c * s + 1)
    )
    # the drive's gain: the symbol D_EHSD, or its definition when the link changes it
    gain = S("D_EHSD")
    if {"k_eb", "k_Qi", "k_fb", "F"} & set(changes):
        gain = d.k_eb * d.k_Qi * d.k_fb / d.F
    n_coeffs = _expand_coefficients(num_c * den_f, s)
    # where the additional feedback joins (ehsd.model.transfer.injection_polynomial)
    inject = {
        "input": num_c,
        "current": (d.T_cw * s + 1) * den_c,
        "flow": (d.T_cw * s + 1) * (d.T_2a**2 * s**2 + d.T_1a * s + 1) * den_c / (d.k_eb * d.k_Qi),
    }[cls.point]
    link_part = _expand_coefficients(num_c * den_f + inject * S("k_yu") * num_f, s)
    plant_part = _expand_coefficients(s * plant * den_c * den_f, s)
    degree = max(len(link_part), len(plant_part)) - 1
    n_full = [sympy.Integer(0)] * (degree + 1 - len(link_part)) + link_part
    p_full = [sympy.Integer(0)] * (degree + 1 - len(plant_part)) + plant_part
    # The link's part and the plant's part stay apart, so a1 prints as T + 1/D_EHSD and
    # the plant's part as one polynomial over D_EHSD, as in the paper.
    den = tuple(nc + pc / gain for nc, pc in zip(n_full, p_full, strict=True))
    return SymbolicTF(link=link, inertia=inertia, numerator=tuple(n_coeffs), denominator=den)


def _polynomial(coefficients: Any, s: Any) -> Any:
    """``c_n s^n + ... + c_0`` from coefficients, highest power first."""
    n = len(coefficients) - 1
    terms = [
        (sympy.Rational(c) if isinstance(c, float) else sympy.sympify(c)) * s ** (n - i)
        for i, c in enumerate(coefficients)
    ]  # a float constant of a kind's law (0.0, 1.0) as the exact number
    return sum(terms, sympy.Integer(0))
