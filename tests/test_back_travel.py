"""The machining figures of the step response: back travel, reverse speed and the strict
reversal count (issue 9), against a brute force.

The reference samples the exact solution densely (5·10⁴ samples over 40 slowest time
constants, far past ehsd's own span) with scipy's matrix exponential, and takes the
running maximum of the displacement, the largest retreat from it and the lowest velocity
on the samples.  A sampled extremum never exceeds the true one, so ehsd's exact figures
may exceed the reference only by the sampling error (bounded from the second difference
of the samples at the extremum), and may fall short of it only by rounding.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

import ehsd
from ehsd.compute.quality import Relative
from ehsd.model.scheme import closed_loop, structure_groups

#: Samples of the reference per design, in blocks of BLOCK.
BLOCK = 500
BLOCKS = 100


def dense_reference(drive: ehsd.DriveParameters, link: ehsd.Link, step: float = 27.0):
    """(back travel [m], reverse speed [m/s], y_ss [m], their sampling errors [m], [m/s])
    per design (flat), from dense samples of the exact solution."""
    shape, groups = structure_groups(drive, link)
    out = np.full((5, int(np.prod(shape, dtype=int))), np.nan)
    for idx, d, lk in groups:
        with np.errstate(all="ignore"):  # unstable designs overflow; they are masked
            out[:, idx] = _dense(closed_loop(d, lk), step)
    return tuple(out)


def _sampling_error(x: np.ndarray, at: np.ndarray) -> np.ndarray:
    """How far the samples x may miss an extremum near the sample ``at`` (per row): the
    second difference there over 8 ((h/2)²·|x''|/2), the largest of the three samples
    around it, twice for safety."""
    d2 = np.abs(np.diff(x, 2, axis=1))
    i = np.clip(at - 1, 0, d2.shape[1] - 1)
    rows = np.arange(x.shape[0])
    near = np.maximum.reduce([d2[rows, np.clip(i + o, 0, d2.shape[1] - 1)] for o in (-1, 0, 1)])
    return near / 4


def _dense(ss, step):
    """The brute force on one structure's realisation."""
    A, B = ss.A, ss.B * step
    cy, cv = ss.row("y"), ss.row("v")
    N, n = B.shape
    lam = np.linalg.eigvals(A)
    sigma = -lam.real.max(axis=1)
    h = 40.0 / np.where(sigma > 0, sigma, 1.0) / (BLOCK * BLOCKS)
    # resolved: stable, and sampled finely enough for the second-difference error bound
    resolved = (sigma > 0) & (np.abs(lam).max(axis=1) * h <= 0.3)
    xss = -np.linalg.solve(A, B[..., None])[..., 0]
    yss = np.einsum("ni,ni->n", cy, xss)
    phi = expm(A * h[:, None, None])
    # rows C Φ^j for the offsets j of a block, and Φ^BLOCK between blocks
    rows_y = np.empty((N, BLOCK, n))
    rows_v = np.empty((N, BLOCK, n))
    ry, rv = cy.copy(), cv.copy()
    for j in range(BLOCK):
        rows_y[:, j], rows_v[:, j] = ry, rv
        ry = np.einsum("ni,nij->nj", ry, phi)
        rv = np.einsum("ni,nij->nj", rv, phi)
    big = np.linalg.matrix_power(phi, BLOCK)
    d = -xss  # deviation from the steady state, from rest
    starts = np.empty((N, BLOCKS, n))
    for b in range(BLOCKS):
        starts[:, b] = d
        d = np.einsum("nij,nj->ni", big, d)
    e = np.einsum("nbi,nji->nbj", starts, rows_y).reshape(N, -1) / yss[:, None]  # y/y_ss - 1
    v = np.einsum("nbi,nji->nbj", starts, rows_v).reshape(N, -1) / yss[:, None]
    top = np.maximum.accumulate(e, axis=1)
    drop = top - e
    at = drop.argmax(axis=1)
    back = np.maximum(drop.max(axis=1), top[:, -1])  # the limit y_ss closes it
    peak = np.array([row[: i + 1].argmax() for row, i in zip(e, at, strict=True)])
    back_err = _sampling_error(e, at) + _sampling_error(e, peak)
    low = v.argmin(axis=1)
    reverse = np.maximum(0.0, -v.min(axis=1))
    travel = np.where(resolved, np.abs(yss), np.nan)
    return back * travel, reverse * travel, yss, back_err * travel, _sampling_error(v, low) * travel


def random_designs(rng: np.random.Generator, n: int):
    """A mixed batch: real PD (with inertia), lead-lag and PID links on the paper's drive."""
    paper = ehsd.preset("paper")
    m = n // 3
    yield (
        ehsd.RealPD(
            k=rng.uniform(0.3, 8.0, m),
            T=rng.uniform(0.0, 0.1, m),
            T_in=np.where(rng.random(m) < 0.5, 0.0, rng.uniform(1e-4, 2e-3, m)),
        ),
        paper,
    )
    yield (
        ehsd.LeadLag(
            k=rng.uniform(0.3, 8.0, m), T_1=rng.uniform(0.0, 0.1, m), T_2=rng.uniform(1e-3, 2e-2, m)
        ),
        paper,
    )
    yield (
        ehsd.PID(
            k_p=rng.uniform(0.3, 6.0, m),
            k_i=rng.uniform(0.0, 20.0, m),
            k_d=rng.uniform(0.0, 0.08, m),
            T_f=rng.uniform(1e-3, 1e-2, m),
        ),
        paper,
    )


@pytest.mark.slow
def test_back_travel_and_reverse_speed_match_a_dense_brute_force() -> None:
    rng = np.random.default_rng(9)
    checked = 0
    for link, drive in random_designs(rng, 900):
        q = ehsd.step_quality(drive, link)
        back_ref, rev_ref, yss, back_err, rev_err = dense_reference(drive, link)
        use = np.asarray(q.settled).ravel() & np.isfinite(back_ref)
        back = np.asarray(q.max_back_travel).ravel()[use]
        rev = np.asarray(q.max_reverse_speed).ravel()[use]
        tiny = 1e-11 * np.abs(yss[use])
        # exact >= sampled, up to rounding; exact - sampled <= the sampling error
        np.testing.assert_array_less(back_ref[use] - tiny, back + 1e-300)
        np.testing.assert_array_less(back, back_ref[use] + back_err[use] + tiny)
        np.testing.assert_array_less(rev_ref[use] - 100 * tiny, rev + 1e-300)
        np.testing.assert_array_less(rev, rev_ref[use] + rev_err[use] + 100 * tiny)
        checked += int(use.sum())
    assert checked >= 500


def test_no_reversal_means_back_travel_within_the_tolerance() -> None:
    rng = np.random.default_rng(10)
    k, T = rng.uniform(3.0, 7.0, 2000), rng.uniform(0.02, 0.08, 2000)
    for tol in (1e-6, 1e-5, Relative(1e-3)):
        q = ehsd.step_quality(ehsd.preset("paper"), ehsd.RealPD(k=k, T=T), reversal_tol=tol)
        bound = tol.of(0.25) if isinstance(tol, Relative) else tol
        back = np.asarray(q.max_back_travel)
        rev = np.asarray(q.velocity_reversals)
        assert np.array_equal(rev == 0, back <= bound)
        assert (rev == 0).any() and (rev > 0).any()


def test_no_figure_depends_on_the_tolerances_but_the_counts_they_define() -> None:
    link = ehsd.RealPD(k=np.linspace(2.0, 8.0, 40)[:, None], T=np.linspace(0.0, 0.1, 30))
    drive = ehsd.preset("paper")
    ref = ehsd.step_quality(drive, link)
    for opts in ({"reversal_tol": 1e-4}, {"reversal_tol": Relative(0.01)}, {"band": 0.05}):
        q = ehsd.step_quality(drive, link, **opts)  # type: ignore[arg-type]
        for name in ehsd.METRICS:
            if name in ("velocity_reversals", "character") or (
                name == "settling_time" and "band" in opts
            ):
                continue
            np.testing.assert_array_equal(q.metric(name), ref.metric(name), err_msg=name)
        np.testing.assert_array_equal(q.t_end, ref.t_end)


@pytest.mark.slow
def test_a_late_tiny_overshoot_is_not_cut_off() -> None:
    """The span reaches every event above 1e-10·|y_ss|: the overshoot equals the dense
    reference's wherever it is, however late."""
    k, T = np.linspace(4.6, 5.4, 60), np.linspace(0.042, 0.05, 60)
    link = ehsd.RealPD(k=k[:, None], T=T)
    q = ehsd.step_quality(ehsd.preset("paper"), link)
    lam = np.linalg.eigvals(closed_loop(ehsd.preset("paper"), link).A)
    t = np.linspace(0.0, 40.0 / -lam.real.max(axis=1).max(), 20001)
    y = ehsd.step_response(ehsd.preset("paper"), link, t=t).y
    over_ref = 100 * np.maximum(0.0, y.max(axis=-1) / 0.25 - 1.0)
    over = np.asarray(q.overshoot_percent)
    late = np.asarray(q.peak_time) > q.t_end.min() * 0.5
    assert late.any()  # some of these designs peak late
    np.testing.assert_array_less(over_ref - 1e-8, over)


def test_the_tuned_monotonic_optimum_moves_back_at_most_one_micrometre() -> None:
    drive = ehsd.preset("paper")
    r = ehsd.tune(drive, "real-pd", seed=1)
    assert r.feasible and str(r.quality.character) == "monotonic"
    back, _, _, err, _ = dense_reference(drive, r.link)
    # the limit is active at the optimum: up to the brute force's own sampling error
    assert back[0] <= 1e-6 and err[0] < 1e-4 * 1e-6
    # the expectation on the paper's drive: k ≈ 5.0, T ≈ 0.046 s, t_s ≈ 0.064 s
    assert abs(r.link.k - 5.0) < 0.3 and abs(r.link.T - 0.046) < 0.003
