"""Tuning beats a dense grid search on drives other than the paper's.

The issue asks that the optimiser beat a dense grid search (same bounds, same constraints)
on the paper's drive (``tests/test_tuning.py``) and on at least three other drives.  Here
every physical parameter of the paper's drive is scaled by a factor uniform in
[0.7, 1.3]; a draw whose uncorrected drive is not stable and settled is drawn again.  Each
drive comes from a fixed seed, so the drives, and therefore the tests, never change.

For each drive the real PD link is tuned for the fastest settling without overshoot or
velocity reversal, with the default bounds; a 250 × 250 grid of (k, T) over the same
bounds is scored in one batched call, and its fastest design meeting the same constraints
(written out from their definitions in ``conftest.meets``, not the tuner's own
``Constraints``) must not beat the tuned one.  The tuned design must also meet the
constraints on a 20× finer internal grid.

The grid skips, as the tuner does, the designs whose transient lasts longer than 50 times
the uncorrected drive's settling time (``max_span``): without it the grid costs 15–45 s
per drive, almost all of it in the row k = 1e-3 (the lower bound), whose designs settle
only after minutes.  On these drives the skip does not change the grid's best design (nor
that of a 300 × 300 grid, which the tuner beats as well but which costs 1.4 times as long).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
import pytest
from conftest import meets

import ehsd

# slow: tuning against dense grid searches on several drives
pytestmark = pytest.mark.slow

#: Seeds of the drawn drives (each its own test id).
SEEDS = (0, 1, 2, 3)
#: Each physical parameter is the paper's times a factor uniform in [1 - SPREAD, 1 + SPREAD].
SPREAD = 0.3
#: Points of the reference grid along k and along T.
GRID = 250
#: Redraws allowed per seed before the seed is declared unusable.
MAX_DRAWS = 20
#: The grid skips designs that last longer than this multiple of the baseline's settling.
SPAN_FACTOR = 50.0
CONSTRAINTS = ehsd.Constraints(max_overshoot=0, max_reversals=0)

PAPER_DRIVE = ehsd.preset("paper")
#: The drive's physical parameters (those with a unit); any other field is left alone.
PHYSICAL = tuple(
    f.name for f in dataclasses.fields(ehsd.DriveParameters) if f.name in ehsd.DRIVE_UNITS
)


@dataclass(frozen=True)
class Case:
    """A drawn drive, its tuned design and the best design of the reference grid."""

    seed: int
    draws: int
    factors: dict[str, float]
    drive: ehsd.DriveParameters
    result: ehsd.TuneResult
    grid_k: float
    grid_T: float
    grid_settling: float
    grid_feasible: int
    grid_skipped: int
    grid_seconds: float

    def describe(self) -> str:
        link = self.result.link.describe()
        q = self.result.quality
        poles = ehsd.poles(self.drive, ehsd.NoLink()).poles
        return (
            f"seed {self.seed} (draw {self.draws}), factors "
            + ", ".join(f"{n}×{f:.4f}" for n, f in self.factors.items())
            + f"; D_EHSD = {float(self.drive.D_EHSD):.4g} 1/s, baseline settles in "
            f"{float(self.result.baseline.settling_time):.6g} s, closed-loop poles at W_c = 1: "
            f"{np.array2string(poles, precision=4, max_line_width=10**4)}; "
            f"tuner k = {link['k']!r}, T = {link['T']!r} s: feasible {self.result.feasible}, "
            f"settling {float(q.settling_time)!r} s, overshoot {float(q.overshoot_percent)!r} %, "
            f"reversals {int(q.velocity_reversals)} ({self.result.evaluations} designs, "
            f"{self.result.seconds:.2f} s); bounds {self.result.bounds}; "
            f"grid {GRID}×{GRID} best k = {self.grid_k!r}, T = {self.grid_T!r} s: settling "
            f"{self.grid_settling!r} s ({self.grid_feasible} feasible, {self.grid_skipped} "
            f"stable but not settled within max_span, {self.grid_seconds:.2f} s)"
        )


def draw_drive(seed: int) -> tuple[int, dict[str, float], ehsd.DriveParameters]:
    """The first drive drawn from ``seed`` whose uncorrected step is stable and settled."""
    rng = np.random.default_rng(seed)
    for draw in range(1, MAX_DRAWS + 1):
        scale = rng.uniform(1.0 - SPREAD, 1.0 + SPREAD, len(PHYSICAL))
        factors = {n: float(f) for n, f in zip(PHYSICAL, scale, strict=True)}
        drive = PAPER_DRIVE.replace(
            **{n: float(getattr(PAPER_DRIVE, n)) * f for n, f in factors.items()}
        )
        base = ehsd.step_quality(drive, ehsd.NoLink())
        if bool(base.stable) and bool(base.settled):
            return draw, factors, drive
    raise AssertionError(f"seed {seed}: no stable, settled baseline in {MAX_DRAWS} draws")


@pytest.fixture(scope="module", params=SEEDS, ids=lambda s: f"seed{s}")
def case(request: pytest.FixtureRequest) -> Case:
    seed: int = request.param
    draws, factors, drive = draw_drive(seed)
    r = ehsd.tune(drive, "real-pd", constraints=CONSTRAINTS)
    (k_lo, k_hi), (T_lo, T_hi) = r.bounds["k"], r.bounds["T"]
    k = np.linspace(k_lo, k_hi, GRID)
    T = np.linspace(T_lo, T_hi, GRID)
    t0 = time.perf_counter()
    q = ehsd.step_quality(
        drive,
        ehsd.RealPD(k=k[:, None], T=T[None, :]),
        max_span=SPAN_FACTOR * float(r.baseline.settling_time),
    )
    seconds = time.perf_counter() - t0
    ok = meets(q)
    settling = np.where(ok, q.settling_time, np.inf)
    i, j = np.unravel_index(int(np.argmin(settling)), settling.shape)
    return Case(
        seed=seed,
        draws=draws,
        factors=factors,
        drive=drive,
        result=r,
        grid_k=float(k[i]),
        grid_T=float(T[j]),
        grid_settling=float(settling[i, j]),
        grid_feasible=int(ok.sum()),
        grid_skipped=int((q.stable & ~q.settled).sum()),
        grid_seconds=seconds,
    )


def test_drawn_drive_is_within_the_spread_and_stable(case: Case) -> None:
    assert set(case.factors) == set(ehsd.DRIVE_UNITS), case.describe()
    assert all(1 - SPREAD <= f <= 1 + SPREAD for f in case.factors.values()), case.describe()
    base = case.result.baseline
    assert bool(base.stable) and bool(base.settled), case.describe()


def test_tuned_design_beats_a_dense_grid(case: Case) -> None:
    info = case.describe()
    r = case.result
    assert r.feasible, info
    assert bool(meets(r.quality)), info
    assert np.isfinite(case.grid_settling), f"no grid design meets the constraints: {info}"
    assert float(r.quality.settling_time) <= case.grid_settling * (1 + 1e-9), info


def test_tuned_design_meets_constraints_on_a_finer_grid(case: Case) -> None:
    info = case.describe()
    fine = ehsd.step_quality(case.drive, case.result.link, refine=20)
    assert bool(meets(fine)), (
        f"refine=20: overshoot {float(fine.overshoot_percent)!r} %, reversals "
        f"{int(fine.velocity_reversals)}, settled {bool(fine.settled)}; {info}"
    )
    assert float(fine.settling_time) == pytest.approx(
        float(case.result.quality.settling_time), rel=1e-6
    ), info
