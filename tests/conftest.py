"""Shared values, helpers and hypothesis strategies of the model, reference and property tests.

``PAPER`` holds the drive of section 4 of the paper (V. Sokolov, O. Krol, O. Stepanova,
"Choice of Correcting Link for Electrohydraulic Servo Drive of Technological Equipment"),
typed in from its text, with ``k_eb = 1.754 A/V`` (the paper prints "1754 Ω⁻¹"; see
``tests/test_reference.py`` for why the literal value cannot be meant).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, settings
from hypothesis import strategies as st

import ehsd


def pytest_configure(config: pytest.Config) -> None:
    # When a hypothesis test fails, hypothesis imports libcst to write its patch file, and
    # libcst subclasses mypy_extensions.TypedDict, which warns; under the project's
    # filterwarnings = error that warning becomes an INTERNALERROR that hides the
    # falsifying example.  Ignore exactly that message.
    config.addinivalue_line(
        "filterwarnings", "ignore:mypy_extensions.TypedDict is deprecated:DeprecationWarning"
    )


# Hypothesis draws the same examples on every run ("ci": derandomised, no example
# database), so a red run in CI is reproducible; HYPOTHESIS_PROFILE=explore searches afresh.
settings.register_profile("ci", derandomize=True, database=None, print_blob=True, deadline=None)
settings.register_profile(
    "explore", max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(
    os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "default")
)

#: Section 4 of the paper, SI units (k_eb read as 1754 mA/V).
PAPER: dict[str, float] = {
    "k_eb": 1.754,
    "T_cw": 0.01,
    "k_Qi": 5.16e-4,
    "T_2a": 1.27e-3,
    "T_1a": 1.17e-3,
    "F": 9.15e-3,
    "T_c": 2.62e-3,
    "zeta_c": 0.25,
    "k_fb": 108.0,
}

#: The step of the control voltage of section 4 [V] and the displacement it commands [m].
STEP_U = 27.0
STEP_Y = 0.25


def rel_err(a: object, b: object) -> float:
    """Largest ``|a - b| / |b|`` over the arrays (``|b| = 0`` compares absolutely)."""
    a_ = np.asarray(a)
    b_ = np.asarray(b)
    scale = np.where(np.abs(b_) > 0, np.abs(b_), 1.0)
    return float(np.max(np.abs(a_ - b_) / scale))


def random_drive(
    rng: np.random.Generator, factor: float, size: int | None = None
) -> ehsd.DriveParameters:
    """Drive parameters each log-uniform within ``factor`` of the paper's values."""
    lo, hi = -math.log(factor), math.log(factor)
    values = {k: v * np.exp(rng.uniform(lo, hi, size)) for k, v in PAPER.items()}
    if size is None:
        values = {k: float(v) for k, v in values.items()}
    return ehsd.DriveParameters(**values)


def frequency_response(ss: ehsd.StateSpace, s: np.ndarray) -> np.ndarray:
    """``C (sI - A)^{-1} B + D`` of every system of a flat batch at the points ``s``.

    Returns shape ``(N, len(s))``.
    """
    N, n = ss.A.shape[0], ss.order
    out = np.empty((N, s.size), dtype=complex)
    eye = np.eye(n)
    for j, sj in enumerate(s):
        x = np.linalg.solve(sj * eye - ss.A, ss.B[..., None].astype(complex))[..., 0]
        out[:, j] = np.einsum("ni,ni->n", ss.C, x) + ss.D
    return out


def meets(
    q: ehsd.StepQuality,
    *,
    max_overshoot: float = 0.0,
    max_reversals: int = 0,
    min_phase_margin: float | None = None,
    phase_margin_deg: object = None,
    min_gain_margin: float | None = None,
    gain_margin_db: object = None,
) -> np.ndarray:
    """Where designs meet machining's constraints, written out from their definitions
    (a stable, settled transient whose overshoot [%] and velocity reversals are at most the
    limits, margins at least theirs) — independent of :class:`ehsd.Constraints`, so a grid
    "reference" does not share a bug with the tuner."""
    with np.errstate(invalid="ignore"):
        ok = np.asarray(q.stable) & np.asarray(q.settled)
        ok = ok & (np.asarray(q.overshoot_percent, dtype=float) <= max_overshoot)
        ok = ok & (np.asarray(q.velocity_reversals) <= max_reversals)
        if min_phase_margin is not None:
            ok = ok & (np.asarray(phase_margin_deg, dtype=float) >= min_phase_margin)
        if min_gain_margin is not None:
            ok = ok & (np.asarray(gain_margin_db, dtype=float) >= min_gain_margin)
    return ok


# ---------------------------------------------------------------- hypothesis strategies


def _scaled(value: float, factor: float) -> st.SearchStrategy[float]:
    lim = math.log(factor)
    return st.floats(-lim, lim, allow_nan=False).map(lambda x: value * math.exp(x))


@st.composite
def drives(draw: st.DrawFn, factor: float = 2.0) -> ehsd.DriveParameters:
    """A single drive, every parameter within ``factor`` of the paper's."""
    return ehsd.DriveParameters(**{k: draw(_scaled(v, factor)) for k, v in PAPER.items()})


@st.composite
def pd_links(
    draw: st.DrawFn, k: tuple[float, float] = (1.0, 6.0), T: tuple[float, float] = (0.0, 0.08)
) -> ehsd.RealPD:
    """A real PD link; in about a third of the draws with an inertia ``T_in <= 0.3 ms``."""
    kk = draw(st.floats(*k))
    TT = draw(st.floats(*T))
    T_in = draw(st.one_of(st.just(0.0), st.floats(1e-6, 3e-4)))
    return ehsd.RealPD(k=kk, T=TT, T_in=T_in)


@st.composite
def stable_designs(draw: st.DrawFn) -> tuple[ehsd.DriveParameters, ehsd.RealPD]:
    """A (drive, link) pair whose closed loop is stable with a clear margin.

    Designs whose slowest pole lies within 1e-6·|λ| of the imaginary axis are rejected, so
    a borderline Routh–Hurwitz/eigenvalue disagreement cannot decide a property.
    """
    drive = draw(drives())
    link = draw(pd_links())
    lam = ehsd.poles(drive, link).poles
    assume(bool(np.all(lam.real < -1e-6 * np.abs(lam))))
    return drive, link


# ---------------------------------------------------------------- CLI helpers


def write_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, files: dict[str, str]) -> Path:
    """Write ``files`` (name → text) into a fresh working directory and enter it."""
    for name, text in files.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("EHSD_DEBUG", raising=False)
    return tmp_path


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    """``ehsd *args`` in this process: (exit status, stdout, stderr)."""
    from ehsd.cli import main

    status = main(list(args))
    out, err = capsys.readouterr()
    return status, out, err


def run_json(capsys: pytest.CaptureFixture[str], *args: str) -> dict[str, Any]:
    """``ehsd *args --json``: it must succeed quietly and print one JSON object."""
    status, out, err = run(capsys, *args, "--json")
    assert status == 0, err
    assert err == ""
    document: dict[str, Any] = json.loads(out)
    return document


def assert_usage_error(status: int, out: str, err: str, *needles: str) -> None:
    """A usage or input error: exit 2, nothing on stdout, one ``ehsd: error:`` line on
    stderr (no traceback) containing every needle."""
    assert status == 2
    assert out == ""
    assert err.startswith("ehsd: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, err


@pytest.fixture(scope="session")
def dask_cluster() -> Any:
    """A local Dask cluster of 2 worker processes (one thread each), shared by the
    session's cluster tests; yields its :class:`ehsd.compute.cluster.ClusterSpec`
    (the scheduler's address, as a user's ``--scheduler`` gives it)."""
    import logging

    from distributed import LocalCluster

    from ehsd.compute.cluster import ClusterSpec

    cluster = LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",  # no fixed port: any free one (8787 may be taken)
        silence_logs=logging.ERROR,
        env={"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
    )
    try:
        yield ClusterSpec(scheduler=cluster.scheduler_address)
    finally:
        cluster.close()


def ct_blocks(drive: ehsd.DriveParameters, link: ehsd.Link) -> dict[str, Any]:
    """The blocks of Fig. 2/3 as python-control transfer functions, written from the
    paper's structural scheme (not from ehsd's realisation): ``W_c`` (the link), ``W_cw``
    (the control winding), ``W_amp`` (the amplifier, with ``k_Qi``), ``W_cyl`` (the
    cylinder, with ``1/F``), and the gains ``k_eb``, ``k_fb`` as floats."""
    import control as ct

    d = {k: float(v) for k, v in drive.as_dict().items()}
    num, den = link.polynomials()
    s = ct.tf("s")
    return {
        "W_c": ct.tf(np.ravel(num).astype(float).tolist(), np.ravel(den).astype(float).tolist()),
        "W_cw": 1 / (d["T_cw"] * s + 1),
        "W_amp": d["k_Qi"] / (d["T_2a"] ** 2 * s**2 + d["T_1a"] * s + 1),
        "W_cyl": 1 / (d["F"] * s * (d["T_c"] ** 2 * s**2 + 2 * d["zeta_c"] * d["T_c"] * s + 1)),
        "k_eb": d["k_eb"],
        "k_fb": d["k_fb"],
    }


def ct_forward_path(drive: ehsd.DriveParameters, link: ehsd.Link) -> Any:
    """The forward path ``G = k_eb·W_c·W_cw·W_amp·W_cyl`` of Fig. 3 (:func:`ct_blocks`);
    the loop is ``L = G·k_fb`` and the closed loop ``feedback(G, k_fb)``."""
    b = ct_blocks(drive, link)
    return b["k_eb"] * b["W_c"] * b["W_cw"] * b["W_amp"] * b["W_cyl"]
