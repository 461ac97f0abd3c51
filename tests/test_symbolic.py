"""Closed-form transfer function of the drive (:mod:`ehsd.model.symbolic`).

Reference tier: the coefficients a0..a6 of the paper, eq. (4), are typed in below
independently from the paper's text (V. Sokolov, O. Krol, O. Stepanova, "Choice of
Correcting Link for Electrohydraulic Servo Drive of Technological Equipment") and must equal
the symbolic expansion exactly; the numbers of the paper's section 4 are checked against
numpy products of the block transfer functions of Fig. 2/3; the other links against the
closed loop W = k_eb W_c G / (1 + k_fb k_eb W_c G) formed from the blocks with sympy.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from conftest import PAPER

from ehsd.errors import ParameterError
from ehsd.model.symbolic import SYMBOLS, SymbolicTF, symbolic_transfer_function

pytestmark = pytest.mark.reference

# Independent symbols: same names and assumptions, so sympy treats them as equal.
k_eb, T_cw, k_Qi, T_2a, T_1a, F, T_c, zeta_c, k_fb = sp.symbols(
    "k_eb T_cw k_Qi T_2a T_1a F T_c zeta_c k_fb", positive=True
)
k, T, T_in, D, k_yu, s = sp.symbols("k T T_in D_EHSD k_yu s", positive=True)
T_1, T_2, k_p, k_i, k_d, T_f = sp.symbols("T_1 T_2 k_p k_i k_d T_f", positive=True)

#: The paper, eq. (4), coefficients as printed.
PAPER_EQ4 = {
    "a0": k,
    "a1": T + 1 / D,
    "a2": (T_cw + T_1a + 2 * T_c * zeta_c) / D,
    "a3": (T_cw * T_1a + 2 * T_c * zeta_c * T_cw + T_2a**2 + 2 * T_c * zeta_c * T_1a + T_c**2) / D,
    "a4": (
        T_2a**2 * T_cw
        + 2 * T_c * zeta_c * T_cw * T_1a
        + T_c**2 * T_cw
        + 2 * T_c * zeta_c * T_2a**2
        + T_1a * T_c**2
    )
    / D,
    "a5": (2 * T_2a**2 * T_c * zeta_c * T_cw + T_c**2 * T_cw * T_1a + T_2a**2 * T_c**2) / D,
    "a6": T_2a**2 * T_c**2 * T_cw / D,
}

SECTION4 = PAPER  # section 4 of the paper, SI (tests/conftest.py)
PD = {"k": 6.0, "T": 0.04}


def _block_closed_loop(n_c: sp.Expr, d_c: sp.Expr) -> sp.Expr:
    """W = k_eb W_c G / (1 + k_fb k_eb W_c G) from the blocks of Fig. 2/3."""
    g = (
        k_Qi
        / (T_cw * s + 1)
        / (T_2a**2 * s**2 + T_1a * s + 1)
        / (F * s * (T_c**2 * s**2 + 2 * zeta_c * T_c * s + 1))
    )
    forward = k_eb * (n_c / d_c) * g
    return sp.cancel(forward / (1 + k_fb * forward))


def _numpy_closed_loop(
    p: dict[str, float], n_c: list[float], d_c: list[float]
) -> tuple[np.ndarray, np.ndarray]:
    """Closed loop (k_yu N_c, den) from numpy products of the blocks, scaled as eq. (4)."""
    den_plant = np.polymul(
        np.polymul([p["T_cw"], 1.0], [p["T_2a"] ** 2, p["T_1a"], 1.0]),
        [p["F"] * p["T_c"] ** 2, p["F"] * 2 * p["zeta_c"] * p["T_c"], p["F"], 0.0],
    )
    num = p["k_eb"] * p["k_Qi"] * np.asarray(n_c)
    den = np.polyadd(np.polymul(den_plant, d_c), p["k_fb"] * num)
    scale = p["k_fb"] * p["k_eb"] * p["k_Qi"]  # makes the constant term N_c(0), as eq. (4)
    return num / scale, den / scale


def _assert_rel(actual: list[float], expected: np.ndarray, rtol: float = 1e-12) -> None:
    assert len(actual) == len(expected)
    np.testing.assert_allclose(actual, expected, rtol=rtol, atol=0.0)


# ---------------------------------------------------------------- eq. (4), symbolic


def test_real_pd_coefficients_equal_paper_eq4() -> None:
    tf = symbolic_transfer_function("real-pd")
    coeffs = tf.coefficients()
    assert [n for n in coeffs if n.startswith("a")] == [f"a{i}" for i in range(6, -1, -1)]
    for name, paper in PAPER_EQ4.items():
        assert sp.simplify(coeffs[name] - paper) == 0, name
    assert coeffs["b1"] == T
    assert coeffs["b0"] == k


def test_denominator_has_no_s_and_uses_d_ehsd_symbol() -> None:
    tf = symbolic_transfer_function("real-pd")
    for c in tf.denominator:
        assert s not in c.free_symbols
        assert not {k_eb, k_Qi, F, k_fb} & c.free_symbols


def test_ideal_pd_is_real_pd_without_inertia() -> None:
    ideal = symbolic_transfer_function("ideal-pd")
    real = symbolic_transfer_function("real-pd", inertia=False)
    assert ideal.numerator == real.numerator
    assert ideal.denominator == real.denominator


def test_inertia_gives_seventh_order_that_reduces_at_t_in_zero() -> None:
    with_inertia = symbolic_transfer_function("real-pd", inertia=True)
    without = symbolic_transfer_function("real-pd")
    assert len(with_inertia.denominator) - 1 == 7
    assert sp.simplify(with_inertia.denominator[0] - T_2a**2 * T_c**2 * T_cw * T_in / D) == 0
    reduced = [c.subs(T_in, 0) for c in with_inertia.denominator]
    assert reduced[0] == 0
    for a, b in zip(reduced[1:], without.denominator, strict=True):
        assert sp.simplify(a - b) == 0


def test_expression_with_definitions_matches_blocks_for_pd_links() -> None:
    for tf, d_c in (
        (symbolic_transfer_function("real-pd"), sp.Integer(1)),
        (symbolic_transfer_function("real-pd", inertia=True), T_in * s + 1),
    ):
        expected = _block_closed_loop(T * s + k, d_c)
        assert sp.cancel(tf.expression(definitions=True) - expected) == 0


def test_expression_keeps_paper_symbols() -> None:
    w = symbolic_transfer_function("real-pd").expression()
    assert {D, k_yu, s, k, T} <= w.free_symbols
    assert sp.simplify(w.subs(s, 0) - k_yu) == 0  # static gain k_yu = 1/k_fb


# ---------------------------------------------------------------- other links


def test_lead_lag_matches_block_closed_loop() -> None:
    tf = symbolic_transfer_function("lead-lag")
    expected = _block_closed_loop(k * (T_1 * s + 1), T_2 * s + 1)
    assert sp.cancel(tf.expression(definitions=True) - expected) == 0
    assert tf.coefficients()["a0"] == k
    assert len(tf.denominator) - 1 == 7


def test_pid_matches_block_closed_loop() -> None:
    tf = symbolic_transfer_function("pid")
    w_c = k_p + k_i / s + k_d * s / (T_f * s + 1)
    n_c, d_c = sp.fraction(sp.cancel(sp.together(w_c)))
    expected = _block_closed_loop(n_c, d_c)
    assert sp.cancel(tf.expression(definitions=True) - expected) == 0
    c = tf.coefficients()
    assert c["a0"] == k_i
    assert len(tf.numerator) == 3
    assert len(tf.denominator) - 1 == 8


def test_no_link_matches_block_closed_loop() -> None:
    tf = symbolic_transfer_function("none")
    expected = _block_closed_loop(sp.Integer(1), sp.Integer(1))
    assert sp.cancel(tf.expression(definitions=True) - expected) == 0
    assert tf.coefficients()["a1"] == 1 / D


# ---------------------------------------------------------------- numbers, section 4


def test_substitute_section4_matches_numpy_blocks() -> None:
    tf = symbolic_transfer_function("real-pd")
    num, den = tf.substitute({**SECTION4, **PD})
    exp_num, exp_den = _numpy_closed_loop(SECTION4, [PD["T"], PD["k"]], [1.0])
    _assert_rel(num, exp_num)
    _assert_rel(den, exp_den)
    assert den[-1] == PD["k"]
    # the same values reach the same coefficients through D_EHSD and k_yu given directly
    d_ehsd = SECTION4["k_eb"] * SECTION4["k_Qi"] * SECTION4["k_fb"] / SECTION4["F"]
    direct = {key: SECTION4[key] for key in ("T_cw", "T_2a", "T_1a", "T_c", "zeta_c")}
    num2, den2 = tf.substitute({**direct, **PD, "D_EHSD": d_ehsd, "k_yu": 1 / 108.0})
    _assert_rel(num2, np.asarray(num))
    _assert_rel(den2, np.asarray(den))


def test_substitute_section4_static_gain_is_k_yu() -> None:
    num, den = symbolic_transfer_function("real-pd").substitute({**SECTION4, **PD})
    assert num[-1] / den[-1] == pytest.approx(1 / 108.0, rel=1e-15)


@pytest.mark.parametrize(
    ("link", "inertia", "params", "n_c", "d_c"),
    [
        ("real-pd", True, {**PD, "T_in": 1e-4}, [0.04, 6.0], [1e-4, 1.0]),
        ("none", False, {}, [1.0], [1.0]),
        ("lead-lag", False, {"k": 2.0, "T_1": 0.05, "T_2": 0.005}, [0.1, 2.0], [0.005, 1.0]),
        (
            "pid",
            False,
            {"k_p": 2.0, "k_i": 10.0, "k_d": 0.01, "T_f": 0.001},
            [2.0 * 0.001 + 0.01, 2.0 + 10.0 * 0.001, 10.0],
            [0.001, 1.0, 0.0],
        ),
    ],
)
def test_substitute_other_links_match_numpy_blocks(
    link: str, inertia: bool, params: dict[str, float], n_c: list[float], d_c: list[float]
) -> None:
    tf = symbolic_transfer_function(link, inertia=inertia)
    num, den = tf.substitute({**SECTION4, **params})
    exp_num, exp_den = _numpy_closed_loop(SECTION4, n_c, d_c)
    _assert_rel(num, exp_num)
    _assert_rel(den, exp_den)


def test_substitute_accepts_t_in_zero_without_inertia() -> None:
    tf = symbolic_transfer_function("real-pd")
    assert tf.substitute({**SECTION4, **PD, "T_in": 0.0}) == tf.substitute({**SECTION4, **PD})


@pytest.mark.parametrize(
    ("values", "key"),
    [
        ({**SECTION4}, "T"),  # link parameters missing
        ({**PD, "T_cw": 0.01}, "F"),  # drive parameters missing
        ({**SECTION4, **PD, "T_in": 1e-4}, "T_in"),  # inertia=False means T_in = 0
        ({**SECTION4, **PD, "k_p": 1.0}, "k_p"),  # another link's parameter
        ({**SECTION4, **PD, "K": 1.0}, "K"),  # unknown name
        ({**SECTION4, **PD, "T": -0.1}, "T"),
        ({**SECTION4, **PD, "F": 0.0}, "F"),
        ({**SECTION4, **PD, "k": float("nan")}, "k"),
        ({**SECTION4, **PD, "k": True}, "k"),
        ({**SECTION4, **PD, "k": "six"}, "k"),
    ],
)
def test_substitute_rejects_bad_values(values: dict[str, float], key: str) -> None:
    with pytest.raises(ParameterError) as info:
        symbolic_transfer_function("real-pd").substitute(values)
    assert info.value.key == key


def test_substitute_none_link_rejects_link_parameters() -> None:
    with pytest.raises(ParameterError, match="no link parameters"):
        symbolic_transfer_function("none").substitute({**SECTION4, "k": 1.0})


# ---------------------------------------------------------------- printing


def _balanced(tex: str) -> bool:
    depth = 0
    i = 0
    while i < len(tex):
        if tex[i] == "\\" and i + 1 < len(tex) and tex[i + 1] in "{}\\":
            i += 2
            continue
        depth += {"{": 1, "}": -1}.get(tex[i], 0)
        if depth < 0:
            return False
        i += 1
    return depth == 0 and tex.count(r"\left") == tex.count(r"\right")


def test_latex_in_paper_notation() -> None:
    tex = symbolic_transfer_function("real-pd").latex()
    assert "a_{6}" in tex or "a_6" in tex
    assert "D_{EHSD}" in tex
    assert "k_{yu}" in tex
    assert r"\zeta_{c}" in tex
    assert _balanced(tex)
    lines = tex.splitlines()
    assert lines[0].startswith(r"W(s) = \frac{\Delta y(s)}{\Delta U(s)} = \frac{k_{yu}")
    assert r"\left(T s + k\right)" in lines[0]
    assert "a_{6} s^{6} + a_{5} s^{5}" in lines[0]
    assert lines[0].endswith(r"a_{1} s + a_{0}}, \\")
    assert lines[1] == r"a_{0} = k, \\"
    assert lines[2] == r"a_{1} = T + \frac{1}{D_{EHSD}}, \\"
    assert lines[3] == r"a_{2} = \frac{T_{1a} + 2 T_{c} \zeta_{c} + T_{cw}}{D_{EHSD}}, \\"
    assert lines[-2] == r"D_{EHSD} = \frac{k_{eb} k_{Qi} k_{fb}}{F}, \\"
    assert lines[-1] == r"k_{yu} = \frac{1}{k_{fb}}"
    assert len(lines) == 1 + 7 + 2


@pytest.mark.parametrize(
    ("link", "inertia"),
    [("none", False), ("real-pd", True), ("lead-lag", False), ("pid", False)],
)
def test_latex_balanced_for_every_link(link: str, inertia: bool) -> None:
    tf = symbolic_transfer_function(link, inertia=inertia)
    tex = tf.latex()
    assert _balanced(tex)
    n = len(tf.denominator) - 1
    assert f"a_{{{n}}} s^{{{n}}}" in tex.splitlines()[0]


def test_plain_text_forms() -> None:
    tf = symbolic_transfer_function("real-pd")
    text = str(tf)
    assert text.isascii()
    lines = text.splitlines()
    assert lines[0] == (
        "W(s) = dy(s)/dU(s) = k_yu*(T*s + k)/"
        "(a6*s**6 + a5*s**5 + a4*s**4 + a3*s**3 + a2*s**2 + a1*s + a0)"
    )
    assert "a1 = T + 1/D_EHSD" in lines
    assert "D_EHSD = k_eb*k_Qi*k_fb/F" in lines
    pretty = tf.pretty()
    assert pretty.isascii()
    assert "D_EHSD" in pretty
    assert "k_yu = 1/k_fb" in pretty
    assert all(line == line.rstrip() for line in pretty.splitlines())


# ---------------------------------------------------------------- API


def test_symbols_are_positive_with_paper_names() -> None:
    for name in ("k_eb", "T_cw", "T_2a", "T_1a", "F", "T_c", "zeta_c", "k_fb", "k", "T"):
        assert SYMBOLS[name].is_positive
        assert SYMBOLS[name] == sp.Symbol(name, positive=True)
    assert sp.latex(SYMBOLS["D_EHSD"]) == "D_{EHSD}"
    with pytest.raises(TypeError):
        SYMBOLS["k"] = sp.Symbol("x")  # type: ignore[index]


def test_result_is_cached_and_frozen() -> None:
    a = symbolic_transfer_function("real-pd", inertia=True)
    assert symbolic_transfer_function("real-pd", inertia=True) is a
    assert symbolic_transfer_function("real-pd") is symbolic_transfer_function(
        "real-pd", inertia=False
    )
    assert isinstance(a, SymbolicTF)
    with pytest.raises(AttributeError):
        a.link = "pid"  # type: ignore[misc]


def test_unknown_link_and_misplaced_inertia_raise() -> None:
    with pytest.raises(ParameterError, match="one of none, ideal-pd"):
        symbolic_transfer_function("lead")
    with pytest.raises(ParameterError, match="only 'real-pd', 'velocity-fb' have an inertia"):
        symbolic_transfer_function("pid", inertia=True)
