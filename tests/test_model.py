"""Unit tier: drive parameters, correcting links, the structural scheme and its transfer function.

Checks, with the paper's drive (section 4 of Sokolov, Krol, Stepanova, "Choice of
Correcting Link for Electrohydraulic Servo Drive of Technological Equipment") as the
running example:

* every drive parameter must be finite and > 0, and a ``ParameterError`` names the key;
* the derived quantities D_EHSD = k_eb k_Qi k_fb / F, k_yu = 1/k_fb and T_min;
* each link's ``polynomials()`` equal its documented formula, and its state-space
  realisation ``W_c(s) = C (sI - A)^{-1} B + D + E s`` equals the same formula;
* the closed-loop block realisation and ``transfer_function`` describe the same system,
  ``poles`` are the roots of its denominator, ``to_control`` keeps the poles;
* batch shapes broadcast, and a batch mixing link structures equals separate calls.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from conftest import PAPER, frequency_response, rel_err

import ehsd
from ehsd import (
    DRIVE_UNITS,
    PID,
    DriveParameters,
    EhsdError,
    IdealPD,
    LeadLag,
    NoLink,
    ParameterError,
    RealPD,
)

DRIVE = ehsd.preset("paper")

#: Complex test frequencies [1/s]: the imaginary axis over the drive's band and a few points
#: off it (left and right half-plane), away from any pole.
S_POINTS = np.concatenate(
    [
        1j * np.logspace(-1, 3.5, 12),
        np.array([-3 + 40j, 5 + 120j, -50 + 7j, 20 - 300j, 1 + 1j, -0.5 + 2000j, 0.3, 700 + 0j]),
    ]
)


# ---------------------------------------------------------------- drive parameters


class TestDriveParameters:
    def test_preset_is_the_papers_drive(self) -> None:
        values = DRIVE.as_dict()
        assert {k: values[k] for k in PAPER} == PAPER
        # the paper gives no mass: the preset assumes the physical preset's, which
        # reproduces T_c with its volumes and bulk modulus
        from ehsd.model.physical import physical_preset

        assert set(values) == {*PAPER, "m"}
        assert values["m"] == pytest.approx(physical_preset("paper").m, rel=1e-3)

    def test_hydraulics_reproduce_the_cylinder(self) -> None:
        # Merritt's cylinder with K_ce, C_h: m C_h/F² = T_c², m K_ce/F² = 2 ζ_c T_c
        K_ce, C_h = DRIVE.hydraulics()
        assert DRIVE.m * C_h / DRIVE.F**2 == pytest.approx(DRIVE.T_c**2, rel=1e-12)
        assert DRIVE.m * K_ce / DRIVE.F**2 == pytest.approx(2 * 0.25 * DRIVE.T_c, rel=1e-12)
        with pytest.raises(ParameterError, match=r"drive\.m"):
            DRIVE.replace(m=0.0).hydraulics()

    @pytest.mark.parametrize("name", list(DRIVE_UNITS))
    @pytest.mark.parametrize("bad", [0.0, -1.0, -1e-300, math.nan, math.inf, -math.inf])
    def test_each_field_must_be_finite_and_positive(self, name: str, bad: float) -> None:
        if name == "m" and bad == 0.0:
            return  # the mass may be 0: not given (test_hydraulics_reproduce_the_cylinder)
        good = {**PAPER, "m": 690.0}
        with pytest.raises(ParameterError) as info:
            DriveParameters(**{**good, name: bad})
        assert info.value.key == name
        assert str(info.value).startswith(f"{name} = ")
        # the same check on replace() and on one bad element of a batch
        with pytest.raises(ParameterError) as info:
            DRIVE.replace(**{name: [good[name], bad]})
        assert info.value.key == name

    @pytest.mark.parametrize("name", list(DRIVE_UNITS))
    @pytest.mark.parametrize("bad", [True, "fast", None, [1.0, "x"]])
    def test_each_field_must_be_a_number(self, name: str, bad: object) -> None:
        with pytest.raises(ParameterError) as info:
            DriveParameters(**{**PAPER, name: bad})
        assert info.value.key == name

    def test_parameter_error_is_a_value_error_and_an_ehsd_error(self) -> None:
        with pytest.raises(ValueError):
            DRIVE.replace(T_c=-1.0)
        with pytest.raises(EhsdError):
            DRIVE.replace(T_c=-1.0)

    def test_values_at_the_ends_of_the_physical_range_are_accepted(self) -> None:
        d = DRIVE.replace(T_cw=1e-5, zeta_c=1e-3)
        assert d.T_cw == 1e-5 and d.zeta_c == 1e-3
        with pytest.raises(ParameterError, match="expected a value from 1e-05 to 100 s"):
            DRIVE.replace(T_cw=1e-12)  # below the range: a number, not a drive

    def test_replace_rejects_unknown_key(self) -> None:
        with pytest.raises(ParameterError) as info:
            DRIVE.replace(T_x=1.0)
        assert info.value.key == "T_x"

    def test_fields_that_do_not_broadcast(self) -> None:
        with pytest.raises(ParameterError):
            DRIVE.replace(T_c=[1e-3, 2e-3], F=[1e-2, 2e-2, 3e-2])

    def test_unknown_preset(self) -> None:
        with pytest.raises(ParameterError) as info:
            ehsd.preset("nope")
        assert info.value.key == "preset"

    def test_records_are_frozen(self) -> None:
        with pytest.raises(AttributeError):
            DRIVE.k_eb = 2.0  # type: ignore[misc]

    def test_derived_quantities(self) -> None:
        p = PAPER
        assert DRIVE.D_EHSD == pytest.approx(p["k_eb"] * p["k_Qi"] * p["k_fb"] / p["F"], rel=1e-15)
        assert DRIVE.D_EHSD == pytest.approx(10.68, abs=0.005)
        assert DRIVE.k_yu == pytest.approx(1 / 108, rel=1e-15)
        assert DRIVE.T_min == 1.17e-3
        # 27 V of control voltage command 0.25 m (section 4)
        assert 27.0 * DRIVE.k_yu == pytest.approx(0.25, rel=1e-15)

    def test_t_min_is_the_smallest_time_constant_per_design(self) -> None:
        d = DRIVE.replace(T_c=[5e-4, 3e-3], T_cw=[0.01, 2e-4])
        np.testing.assert_array_equal(d.T_min, [5e-4, 2e-4])
        assert d.shape == (2,)
        np.testing.assert_allclose(d.D_EHSD, [DRIVE.D_EHSD] * 2, rtol=1e-15)


# ---------------------------------------------------------------- correcting links


def _link_formula(link: ehsd.Link, s: np.ndarray) -> np.ndarray:
    """The documented W_c(s) of each link class, written out from its docstring."""
    if isinstance(link, NoLink):
        return np.ones_like(s)
    if isinstance(link, IdealPD):
        return link.T * s + link.k  # eq. (1)
    if isinstance(link, RealPD):
        return (link.T * s + link.k) / (link.T_in * s + 1)  # eq. (2)
    if isinstance(link, LeadLag):
        return link.k * (link.T_1 * s + 1) / (link.T_2 * s + 1)
    if isinstance(link, PID):
        return link.k_p + link.k_i / s + link.k_d * s / (link.T_f * s + 1)
    raise AssertionError(type(link))


def _realisation_response(link: ehsd.Link, s: np.ndarray) -> np.ndarray:
    """``C (sI - A)^{-1} B + D + E s`` of the one design of a scalar link."""
    r = link.realise()
    A, B, C, D, E = (np.asarray(a)[0] for a in r)
    m = A.shape[0]
    out = np.empty(s.shape, dtype=complex)
    for j, sj in enumerate(s):
        x = np.linalg.solve(sj * np.eye(m) - A, B.astype(complex)) if m else np.zeros(0)
        out[j] = C @ x + D + E * sj
    return out


LINKS = [
    NoLink(),
    IdealPD(k=6, T=0.04),
    IdealPD(k=2.5, T=0.0),
    RealPD(k=6, T=0.04),
    RealPD(k=6, T=0.04, T_in=1e-4),
    RealPD(k=1, T=0.0, T_in=2e-3),
    LeadLag(k=2, T_1=0.05, T_2=0.005),
    LeadLag(k=0.7, T_1=0.0, T_2=0.02),
    PID(k_p=2),
    PID(k_p=2, k_i=10),
    PID(k_p=2, k_d=0.01),
    PID(k_p=2, k_d=0.01, T_f=0.001),
    PID(k_p=2, k_i=10, k_d=0.01),
    PID(k_p=2, k_i=10, k_d=0.01, T_f=0.001),
    PID(k_p=0.5, k_i=3, T_f=0.001),  # a filter without derivative gain is no filter
]


@pytest.mark.parametrize("link", LINKS, ids=lambda lk: f"{lk.kind}{lk.parameters()}")
class TestLinks:
    def test_polynomials_equal_the_formula(self, link: ehsd.Link) -> None:
        num, den = link.polynomials()
        w = np.polyval(num, S_POINTS) / np.polyval(den, S_POINTS)
        assert rel_err(w, _link_formula(link, S_POINTS)) < 1e-13

    def test_realisation_equals_the_formula(self, link: ehsd.Link) -> None:
        assert rel_err(_realisation_response(link, S_POINTS), _link_formula(link, S_POINTS)) < 1e-12

    def test_closed_loop_frequency_response_equals_transfer_function(self, link: ehsd.Link) -> None:
        s = S_POINTS
        W_ss = frequency_response(ehsd.closed_loop(DRIVE, link), s)[0]
        W_tf = ehsd.transfer_function(DRIVE, link)(s)
        assert W_tf.shape == s.shape
        assert rel_err(W_ss, W_tf) < 1e-10

    def test_closed_loop_is_the_block_formula(self, link: ehsd.Link) -> None:
        """Fig. 3: W = k_eb W_c G / (1 + k_fb k_eb W_c G), G the drive's blocks."""
        s = S_POINTS
        p = PAPER
        G = (
            1
            / (p["T_cw"] * s + 1)
            * p["k_Qi"]
            / (p["T_2a"] ** 2 * s**2 + p["T_1a"] * s + 1)
            / (p["F"] * s * (p["T_c"] ** 2 * s**2 + 2 * p["zeta_c"] * p["T_c"] * s + 1))
        )
        forward = p["k_eb"] * _link_formula(link, s) * G
        W = forward / (1 + p["k_fb"] * forward)
        assert rel_err(ehsd.transfer_function(DRIVE, link)(s), W) < 1e-10

    def test_poles_are_the_roots_of_the_denominator(self, link: ehsd.Link) -> None:
        den = ehsd.transfer_function(DRIVE, link).denominator
        roots = np.roots(den[np.flatnonzero(den)[0] :])
        lam = ehsd.poles(DRIVE, link).poles
        assert lam.shape == roots.shape
        _assert_same_roots(lam, roots, 1e-8)

    def test_to_control_keeps_the_poles(self, link: ehsd.Link) -> None:
        sys = ehsd.to_control(DRIVE, link)
        assert isinstance(sys, control.StateSpace)
        assert sys.ninputs == 1 and sys.noutputs == 1
        _assert_same_roots(ehsd.poles(DRIVE, link).poles, control.poles(sys), 1e-10)
        assert float(sys.dcgain()) == pytest.approx(DRIVE.k_yu, rel=1e-10)


def _assert_same_roots(a: np.ndarray, b: np.ndarray, rtol: float) -> None:
    """Same multiset of complex numbers (greedy nearest matching), to ``rtol·|λ|``."""
    a = list(np.asarray(a).ravel())
    b = list(np.asarray(b).ravel())
    assert len(a) == len(b)
    for x in a:
        j = int(np.argmin([abs(x - y) for y in b]))
        assert abs(x - b[j]) <= rtol * max(abs(x), 1.0), (x, b[j])
        b.pop(j)


class TestLinkDetails:
    def test_ideal_pd_realisation_is_a_feedthrough(self) -> None:
        r = IdealPD(k=6, T=0.04).realise()
        assert r.A.shape == (1, 0, 0)
        assert (r.D[0], r.E[0]) == (6.0, 0.04)

    def test_real_pd_without_inertia_is_the_ideal_pd(self) -> None:
        real, ideal = RealPD(k=6, T=0.04), IdealPD(k=6, T=0.04)
        for a, b in zip(real.realise(), ideal.realise(), strict=True):
            np.testing.assert_array_equal(a, b)
        tf_r = ehsd.transfer_function(DRIVE, real)
        tf_i = ehsd.transfer_function(DRIVE, ideal)
        np.testing.assert_array_equal(tf_r.denominator, tf_i.denominator)
        np.testing.assert_array_equal(tf_r.numerator, tf_i.numerator)

    def test_documented_polynomials(self) -> None:
        num, den = RealPD(k=6, T=0.04, T_in=1e-4).polynomials()
        np.testing.assert_array_equal(num, [0.04, 6.0])
        np.testing.assert_array_equal(den, [1e-4, 1.0])
        num, den = LeadLag(k=2, T_1=0.05, T_2=0.005).polynomials()
        np.testing.assert_allclose(num, [0.1, 2.0], rtol=1e-15)
        np.testing.assert_array_equal(den, [0.005, 1.0])
        num, den = PID(k_p=2, k_i=10, k_d=0.01, T_f=0.001).polynomials()
        np.testing.assert_allclose(num, [0.002 + 0.01, 2 + 0.01, 10], rtol=1e-15)
        np.testing.assert_array_equal(den, [0.001, 1.0, 0.0])

    def test_batch_polynomials_have_the_batch_shape(self) -> None:
        link = RealPD(k=np.array([[1.0], [2.0]]), T=np.array([[0.0, 0.01, 0.02]]), T_in=1e-4)
        num, den = link.polynomials()
        assert num.shape == (2, 3, 2) and den.shape == (2, 3, 2)
        assert num[1, 2].tolist() == [0.02, 2.0]

    def test_pid_structure_codes(self) -> None:
        link = PID(k_p=1, k_i=np.array([0.0, 1.0, 0.0, 1.0]), k_d=0.01, T_f=[0, 0, 1e-3, 1e-3])
        np.testing.assert_array_equal(link.structure(), [0, 1, 2, 3])
        with pytest.raises(ValueError):
            link.realise()

    @pytest.mark.parametrize(
        ("cls", "kwargs", "key"),
        [
            (RealPD, {"k": -1.0}, "link.k"),
            (RealPD, {"k": 1.0, "T": math.nan}, "link.T"),
            (RealPD, {"k": 1.0, "T_in": -1e-3}, "link.T_in"),
            (IdealPD, {"k": 1.0, "T": -0.1}, "link.T"),
            (LeadLag, {"k": 0.0, "T_1": 0.1, "T_2": 0.01}, "link.k"),
            (LeadLag, {"k": 1.0, "T_1": 0.1, "T_2": 0.0}, "link.T_2"),
            (PID, {"k_p": 1.0, "k_i": -1.0}, "link.k_i"),
            (PID, {"k_p": 1.0, "k_d": math.inf}, "link.k_d"),
        ],
    )
    def test_link_validation_names_the_key(
        self, cls: type[ehsd.Link], kwargs: dict[str, float], key: str
    ) -> None:
        with pytest.raises(ParameterError) as info:
            cls(**kwargs)
        assert info.value.key == key

    def test_make_link(self) -> None:
        assert ehsd.make_link("real-pd", k=6, T=0.04).describe() == {
            "type": "real-pd",
            "k": 6.0,
            "T": 0.04,
            "T_in": 0.0,
        }
        with pytest.raises(ParameterError) as info:
            ehsd.make_link("real-pd", k=6, T_x=1)
        assert info.value.key == "link.T_x"
        with pytest.raises(ParameterError) as info:
            ehsd.make_link("lead-lag", k=6)
        assert info.value.key == "link.T_1"


# ---------------------------------------------------------------- the closed loop


class TestClosedLoop:
    def test_state_names_and_order(self) -> None:
        ss = ehsd.closed_loop(DRIVE, RealPD(k=6, T=0.04, T_in=1e-4))
        assert ss.states == ("link0", "i", "q", "q_d", "v", "v_d", "y")
        assert ss.A.shape == (1, 7, 7)
        assert ehsd.closed_loop(DRIVE, RealPD(k=6, T=0.04)).order == 6

    def test_transfer_function_at_twenty_points(self) -> None:
        s = np.concatenate(
            [
                1j * np.logspace(0, 3.3, 14),
                [-10 + 80j, 4 - 30j, -200 + 500j, 2 + 0j, -1 + 0.5j, 60 + 60j],
            ]
        )
        assert s.size == 20
        for link in (RealPD(k=6, T=0.04), RealPD(k=1), RealPD(k=3, T=0.02, T_in=2e-4)):
            W_ss = frequency_response(ehsd.closed_loop(DRIVE, link), s)[0]
            assert rel_err(W_ss, ehsd.transfer_function(DRIVE, link)(s)) < 1e-10

    def test_transfer_function_record(self) -> None:
        tf = ehsd.transfer_function(DRIVE, RealPD(k=6, T=0.04))
        assert tf.numerator.tolist() == [0.04, 6.0]
        assert tf.denominator.shape == (7,)
        assert tf.denominator[-1] == 6.0
        assert tf.denominator[-2] == pytest.approx(0.04 + 1 / DRIVE.D_EHSD, rel=1e-14)
        assert tf.k_yu == DRIVE.k_yu and tf.D_EHSD == DRIVE.D_EHSD
        assert complex(tf(0.0)) == pytest.approx(DRIVE.k_yu, rel=1e-14)

    def test_pole_table(self) -> None:
        pt = ehsd.poles(DRIVE, RealPD(k=6, T=0.04))
        lam = pt.poles
        assert lam.shape == (6,)
        assert np.all(np.diff(np.abs(lam)) >= 0)  # sorted by natural frequency
        np.testing.assert_allclose(pt.natural_frequency, np.abs(lam))
        np.testing.assert_allclose(pt.damping, -lam.real / np.abs(lam))
        assert bool(pt.stable)

    def test_to_control_rejects_a_batch(self) -> None:
        with pytest.raises(ParameterError):
            ehsd.to_control(DRIVE, RealPD(k=[1.0, 2.0]))

    def test_closed_loop_rejects_mixed_structures(self) -> None:
        # documented: closed_loop needs one structure (poles/step_quality split the batch)
        with pytest.raises(ValueError, match="structure"):
            ehsd.closed_loop(DRIVE, RealPD(k=6, T=0.04, T_in=[0.0, 1e-4]))


# ---------------------------------------------------------------- batches


class TestBatches:
    k = np.array([[1.0], [3.5], [6.0]])  # (n, 1)
    T = np.array([[0.0, 0.02, 0.04, 0.08]])  # (1, m)

    def test_broadcast_shapes(self) -> None:
        link = RealPD(k=self.k, T=self.T)
        tf = ehsd.transfer_function(DRIVE, link)
        assert tf.numerator.shape == (3, 4, 2)
        assert tf.denominator.shape == (3, 4, 7)
        assert np.shape(tf.k_yu) == (3, 4)
        assert ehsd.poles(DRIVE, link).poles.shape == (3, 4, 6)
        assert ehsd.poles(DRIVE, link).stable.shape == (3, 4)
        assert ehsd.closed_loop(DRIVE, link).A.shape == (12, 6, 6)
        q = ehsd.step_quality(DRIVE, link)
        assert q.shape == (3, 4)
        for name in ehsd.METRICS:
            assert q.metric(name).shape == (3, 4), name
        t = np.linspace(0, 0.2, 51)
        r = ehsd.step_response(DRIVE, link, t=t)
        assert r.y.shape == (3, 4, 51) and r.v.shape == (3, 4, 51)
        assert np.shape(ehsd.following_error(DRIVE, link)) == (3, 4)

    def test_batched_drive_times_batched_link(self) -> None:
        drive = DRIVE.replace(T_c=np.array([[2.62e-3], [1.5e-3], [4e-3]]))
        link = RealPD(k=6, T=self.T)
        q = ehsd.step_quality(drive, link)
        assert q.shape == (3, 4)
        single = ehsd.step_quality(drive.item(4, (3, 4)), link.item(4, (3, 4)))
        assert q.settling_time[1, 0] == single.settling_time

    def test_entries_equal_single_designs(self) -> None:
        link = RealPD(k=self.k, T=self.T)
        tf = ehsd.transfer_function(DRIVE, link)
        lam = ehsd.poles(DRIVE, link).poles
        q = ehsd.step_quality(DRIVE, link)
        t = np.linspace(0, 0.2, 51)
        r = ehsd.step_response(DRIVE, link, t=t)
        for i in range(3):
            for j in range(4):
                one = RealPD(k=float(self.k[i, 0]), T=float(self.T[0, j]))
                tf1 = ehsd.transfer_function(DRIVE, one)
                np.testing.assert_array_equal(tf.denominator[i, j], tf1.denominator)
                # a batch keeps leading zeros that a single design trims (documented)
                np.testing.assert_array_equal(
                    np.trim_zeros(tf.numerator[i, j], "f"), np.trim_zeros(tf1.numerator, "f")
                )
                np.testing.assert_allclose(lam[i, j], ehsd.poles(DRIVE, one).poles, rtol=1e-12)
                q1 = ehsd.step_quality(DRIVE, one)
                for name in ehsd.METRICS:
                    np.testing.assert_array_equal(q.metric(name)[i, j], q1.metric(name))
                np.testing.assert_array_equal(r.y[i, j], ehsd.step_response(DRIVE, one, t=t).y)

    def test_mixed_inertia_batch_equals_separate_calls(self) -> None:
        T_in = np.array([0.0, 1e-4, 0.0, 2e-3, 1.17e-5])
        link = RealPD(k=6, T=0.04, T_in=T_in)
        lam = ehsd.poles(DRIVE, link).poles
        assert lam.shape == (5, 7)  # orders 6 and 7, padded with NaN
        assert np.all(np.isnan(lam[T_in == 0, -1]))
        assert np.all(ehsd.poles(DRIVE, link).stable)
        q = ehsd.step_quality(DRIVE, link)
        t = np.linspace(0, 0.3, 301)
        r = ehsd.step_response(DRIVE, link, t=t)
        eps = ehsd.following_error(DRIVE, link, rate=10.0)
        tf = ehsd.transfer_function(DRIVE, link)
        s = S_POINTS
        for i, ti in enumerate(T_in):
            one = RealPD(k=6, T=0.04, T_in=float(ti))
            q1 = ehsd.step_quality(DRIVE, one)
            for name in ehsd.METRICS:
                np.testing.assert_array_equal(q.metric(name)[i], q1.metric(name), err_msg=name)
            np.testing.assert_array_equal(r.y[i], ehsd.step_response(DRIVE, one, t=t).y)
            assert eps[i] == pytest.approx(ehsd.following_error(DRIVE, one, rate=10.0), rel=1e-12)
            lam1 = ehsd.poles(DRIVE, one).poles
            np.testing.assert_allclose(lam[i, : lam1.size], lam1, rtol=1e-12)
            W = tf(s[:, None])[:, i]
            assert rel_err(W, ehsd.transfer_function(DRIVE, one)(s)) < 1e-12

    def test_mixed_pid_batch_equals_separate_calls(self) -> None:
        link = PID(k_p=2.0, k_i=[0.0, 5.0, 0.0, 5.0], k_d=0.002, T_f=[0.0, 0.0, 1e-3, 1e-3])
        q = ehsd.step_quality(DRIVE, link)
        for i in range(4):
            one = link.item(i)
            q1 = ehsd.step_quality(DRIVE, one)
            for name in ehsd.METRICS:
                np.testing.assert_array_equal(q.metric(name)[i], q1.metric(name), err_msg=name)

    def test_mixed_pid_batch_transfer_function_equals_separate_calls(self) -> None:
        """A batch mixing PID links with and without integral action.

        ``loop_polynomials`` documents that a factor s common to the link's numerator and
        denominator (a PID without integral action) is cancelled; in a mixed batch it is
        kept for the k_i = 0 design, whose W(0) then evaluates to 0/0 = nan instead of
        k_yu (and whose denominator gains a root s = 0 that is not a pole).
        """
        link = PID(k_p=2.0, k_i=[0.0, 5.0])
        tf = ehsd.transfer_function(DRIVE, link)
        s = np.array([0.0, 1e-3j, 10j, -20 + 300j])
        with np.errstate(invalid="ignore"):  # show the value, not numpy's 0/0 warning
            W = tf(s[:, None])
        for i in range(2):
            W1 = ehsd.transfer_function(DRIVE, link.item(i))(s)
            np.testing.assert_allclose(W[:, i], W1, rtol=1e-12, err_msg=f"design {i}")
