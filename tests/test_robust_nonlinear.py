"""``check_robust`` on the physical drive (``ehsd check-robust --nonlinear``, issue 14).

* the percentiles, histograms and fractions are those computed here with numpy from
  :func:`ehsd.compute.nonlinear.nonlinear_step` on the drives of :func:`sample_drives`
  (the same draw), the constraints from their definitions: the overshoot beyond its
  limit, the back travel beyond the reversal tolerance (a length, or a fraction of each
  drive's own travel ``ΔU/k_fb``), a drive that does not settle violating every one;
* the result does not depend on the chunks the drives are simulated in (so a drive's
  figures do not depend on its batch), nor on where they run: on the session's 2-worker
  Dask cluster it is the in-process one bit for bit;
* the physical drive's names are refused on the linear check and the other way round, in
  the API and in ``[tolerances]`` (one line, exit status 2);
* ``check-robust --nonlinear`` prints the API's result, in µm, L/min, MPa; its plot passes
  :func:`test_figures.layout_problems` with every note inside its axes.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import assert_usage_error, run, run_json
from reference_helpers import same_robust_check
from test_figures import layout_problems

import ehsd
from ehsd.compute.cluster import ClusterSpec, runner
from ehsd.compute.nonlinear import LoadForce, nonlinear_step
from ehsd.compute.reversal import Relative
from ehsd.config.document import load_config
from ehsd.config.sections import tolerances as read_tolerances
from ehsd.design import robust
from ehsd.design.robust import (
    NONLINEAR_FIGURES,
    PERCENTILES,
    RobustCheck,
    Tolerances,
    check_robust,
    sample_drives,
)
from ehsd.errors import ParameterError
from ehsd.model.physical import physical_preset
from ehsd.report import figures as plots

# slow: Monte Carlo checks of the nonlinear physical drive
pytestmark = pytest.mark.slow

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "paper-physical-tolerances.toml"
PHYSICAL = physical_preset("paper")
#: The link ``tune --nonlinear`` finds on the nominal drive, rounded (the example's is not).
LINK = ehsd.RealPD(k=6.95, T=0.0674)
#: Wide tolerances: some drives overshoot, some travel back beyond 1 µm.
WIDE = Tolerances({"m": 0.3, "beta_e": 0.4, "Q_N": 0.3, "b": 0.9})
#: A load pulse against the motion and a span that cuts the slowest drives short: some
#: drives cavitate, some do not settle.
PULSE = LoadForce((1.0, 1.0, 1.1, 1.1), (0.0, -9e4, -9e4, 0.0))

CASES: dict[str, dict[str, Any]] = {
    "wide": {"tolerances": WIDE, "options": {}},
    "pulse": {
        "tolerances": Tolerances({**WIDE.relative, "p_s": 0.2}, "normal"),
        "options": {"load": PULSE, "t_end": 4.4},
    },
    "gauge": {  # every drive its own travel: "no reversal" is 0.1 % of each one's
        "tolerances": Tolerances({"m": 0.3, "b": 0.9, "k_fb": 0.05}),
        "options": {},
        "reversal_tol": Relative(1e-5),
        "constraints": ehsd.Constraints(max_overshoot=1e-4, max_back_travel=5e-7),
    },
}


def _check(case: str, samples: int, **more: Any) -> RobustCheck:
    c = CASES[case]
    return check_robust(
        PHYSICAL,
        LINK,
        c["tolerances"],
        samples=samples,
        seed=5,
        constraints=c.get("constraints"),
        reversal_tol=c.get("reversal_tol", 1e-6),
        **c["options"],
        **more,
    )


# --------------------------------------------------------------------------- the figures


@pytest.mark.parametrize("case", list(CASES))
def test_the_check_is_numpy_on_the_simulated_draw(case: str) -> None:
    samples = 160
    c = CASES[case]
    check = _check(case, samples)
    # the reference: the same drives simulated in one batch, reduced here
    drives = sample_drives(PHYSICAL, c["tolerances"], samples, seed=5)
    f, _ = nonlinear_step(drives, LINK, 27.0, band=0.02, **c["options"])
    settled = np.isfinite(f.settling_time) & ~f.failed
    assert check.model == "nonlinear"
    assert check.stable_fraction == np.mean(settled)
    assert check.violations["unsettled"] == 1.0 - np.mean(settled)
    assert list(check.percentiles) == list(NONLINEAR_FIGURES)
    for name in NONLINEAR_FIGURES:
        v = np.asarray(getattr(f, name))[settled]
        v = v[np.isfinite(v)]
        if not v.size:
            assert np.isnan(check.percentiles[name]).all()
            assert name not in check.histograms
            continue
        assert np.array_equal(check.percentiles[name], np.percentile(v, PERCENTILES)), name
        counts, edges = check.histograms[name]
        if np.ptp(v) > 1e-12 * abs(v).max():  # else one bin (values a few ulps apart)
            ref_counts, ref_edges = np.histogram(v, bins=40)
            assert np.array_equal(counts, ref_counts) and np.array_equal(edges, ref_edges)
        assert counts.sum() == v.size
    # the constraints, from their definitions
    cons = c.get("constraints", ehsd.Constraints())
    tol = c.get("reversal_tol", 1e-6)
    allowed = tol.fraction * 27.0 / drives.k_fb if isinstance(tol, Relative) else tol
    expected = {"max_overshoot": ~settled | (f.overshoot > cons.max_overshoot)}
    expected["max_reversals"] = ~settled | (f.back_travel > allowed)
    if cons.max_back_travel is not None:
        expected["max_back_travel"] = ~settled | (f.back_travel > cons.max_back_travel)
    assert set(check.violations) == {"unsettled", *expected}
    for key, bad in expected.items():
        assert check.violations[key] == np.mean(bad), key
    assert check.events == {"cavitation": np.mean(f.cavitation), "failed": np.mean(f.failed)}
    # each case shows what it is for: fractions strictly between 0 and 1
    shown = {
        "wide": ("max_overshoot", "max_reversals"),
        "pulse": ("unsettled", "max_overshoot"),
        "gauge": ("max_reversals", "max_back_travel"),
    }[case]
    for key in shown:
        assert 0 < check.violations[key] < 1, (key, check.violations)
    if case == "pulse":
        assert 0 < check.events["cavitation"] < 1
    if case == "gauge":  # the relative tolerance is not one length for all the drives
        assert np.ptp(allowed) > 0


@pytest.mark.parametrize("case", ["wide", "pulse"])
def test_the_check_does_not_depend_on_the_chunks(
    case: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Chunks of 7 drives, simulated apart, give the check of one batch: a drive's
    figures do not depend on the drives simulated beside it."""
    whole = _check(case, 150)
    monkeypatch.setattr(robust, "_CHUNK", 7)
    chunked = _check(case, 150)
    same_robust_check(chunked, whole)


def test_the_cluster_gives_the_in_process_check(dask_cluster: ClusterSpec) -> None:
    here = {case: _check(case, 600) for case in CASES}
    with runner(dask_cluster) as where:
        assert not where.in_process
        there = {case: _check(case, 600, runner=where) for case in CASES}
    for case in CASES:
        same_robust_check(here[case], there[case])


def test_a_static_friction_drawn_below_the_coulomb_friction_is_that() -> None:
    """F_s >= F_c: where the draws cross, F_s is the drawn F_c; elsewhere each parameter
    is its own draw (which does not depend on the other being toleranced)."""
    drive = PHYSICAL.replace(F_c=200.0, F_s=260.0)
    both = sample_drives(drive, Tolerances({"F_c": 0.5, "F_s": 0.5}), 400, seed=2)
    f_c = sample_drives(drive, Tolerances({"F_c": 0.5}), 400, seed=2).F_c
    raw = sample_drives(drive.replace(F_c=0.0), Tolerances({"F_s": 0.5}), 400, seed=2).F_s
    assert np.array_equal(both.F_c, f_c)
    assert np.array_equal(both.F_s, np.maximum(raw, f_c))
    assert 0 < np.mean(raw < f_c) < 1
    check = check_robust(drive, LINK, Tolerances({"F_c": 0.5, "F_s": 0.5}), samples=40)
    assert check.samples == 40


# --------------------------------------------------------------------------- refusals


def test_each_model_refuses_the_other_models_names() -> None:
    with pytest.raises(ParameterError, match=r"^tolerances.T_c = 0.2: expected a parameter "):
        check_robust(PHYSICAL, LINK, Tolerances({"T_c": 0.2}), samples=4)
    with pytest.raises(ParameterError, match="beta_e is the physical drive's"):
        check_robust(ehsd.preset("paper"), LINK, Tolerances({"beta_e": 0.2}), samples=4)
    with pytest.raises(ParameterError, match="beta_e is the physical drive's"):
        sample_drives(ehsd.preset("paper"), Tolerances({"beta_e": 0.2}), 4)
    # the names both models have are the drive's own on either
    shared = Tolerances({"k_eb": 0.1, "T_cw": 0.1})
    assert np.shape(sample_drives(PHYSICAL, shared, 4).k_eb) == (4,)
    assert np.shape(sample_drives(ehsd.preset("paper"), shared, 4).k_eb) == (4,)
    with pytest.raises(ParameterError, match=r"tolerances\.x_y"):
        Tolerances({"x_y": 0.1})


@pytest.mark.parametrize(
    ("constraints", "needle"),
    [
        (ehsd.Constraints(min_phase_margin=60.0), "min_phase_margin = 60.0: expected no limit"),
        (ehsd.Constraints(max_reverse_speed=0.01), "max_reverse_speed"),
        (ehsd.Constraints(max_reversals=2), "max_reversals = 2: expected 0 on the physical"),
    ],
)
def test_a_limit_the_nonlinear_figures_do_not_measure_is_refused(
    constraints: ehsd.Constraints, needle: str
) -> None:
    with pytest.raises(ParameterError, match=needle):
        check_robust(PHYSICAL, LINK, WIDE, samples=4, constraints=constraints)


def test_the_physical_options_are_refused_on_the_linear_drive() -> None:
    for options in ({"load": PULSE}, {"t_end": 2.0}, {"limit_current": False}):
        with pytest.raises(ParameterError, match="an option of the physical drive"):
            check_robust(ehsd.preset("paper"), LINK, Tolerances({"T_c": 0.1}), samples=4, **options)


# --------------------------------------------------------------------------- command line


def test_check_robust_nonlinear_prints_the_api_check(capsys: pytest.CaptureFixture[str]) -> None:
    document = run_json(capsys, "check-robust", str(EXAMPLE), "--nonlinear", "--samples", "64")
    config = load_config(EXAMPLE)
    assert config.physical is not None
    tol = read_tolerances(config, physical=True)
    assert tol is not None
    assert tol.relative == {"m": 0.1, "beta_e": 0.2, "Q_N": 0.1, "b": 0.5}
    api = check_robust(config.physical, config.link, tol, samples=64, load=config.load)
    assert document == {
        **json.loads(json.dumps(api.to_dict())),
        "constraints": document["constraints"],
    }
    assert document["model"] == "nonlinear"
    assert set(document["events"]) == {"cavitation", "failed"}
    status, out, err = run(capsys, "check-robust", str(EXAMPLE), "--nonlinear", "--samples", "64")
    assert status == 0, err
    for needle in (
        "(physical, nonlinear model)",
        "Percentiles over the settled drives",
        "back travel ",
        " µm ",
        " L/min ",
        " MPa ",
        "settled: 100 % of the drives",
        "no reversal (back travel > 1 µm)",
        "current limit ±1 A",
    ):
        assert needle in out, needle
    # the current limit lifted: the block's current is no longer held at I_max
    lifted = run_json(
        capsys, "check-robust", str(EXAMPLE), "--nonlinear", "--samples", "8", "--no-current-limit"
    )
    assert lifted["percentiles"]["peak_current"][0] > 10.0


def test_check_robust_nonlinear_errors(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    linear = tmp_path / "linear.toml"
    linear.write_text('[tolerances]\nT_c = "±20 %"\n', encoding="utf-8")
    text = EXAMPLE.read_text(encoding="utf-8")
    physical = text[: text.rindex("\n[tolerances]") + 1]
    crossed = tmp_path / "crossed.toml"
    crossed.write_text(physical + '[tolerances]\nm = "±10 %"\nT_c = "±20 %"\n', encoding="utf-8")
    bare = tmp_path / "bare.toml"
    bare.write_text(physical, encoding="utf-8")
    cases = [
        ((str(linear), "--nonlinear"), ("check-robust --nonlinear needs a physical drive",)),
        (
            (str(EXAMPLE),),
            (
                "tolerances.beta_e = '±20 %': a parameter of the physical drive",
                "check-robust --nonlinear scatters it",
            ),
        ),
        (
            (str(crossed), "--nonlinear"),
            ("crossed.toml: tolerances.T_c = '±20 %': a parameter of the linear model",),
        ),
        ((str(bare), "--nonlinear"), ("needs the scatter of the physical drive's parameters",)),
        (
            (str(linear), "--no-current-limit"),
            ("--no-current-limit applies only with --nonlinear",),
        ),
        ((str(linear), "--t-end", "2 s"), ("--t-end applies only with --nonlinear",)),
        ((str(EXAMPLE), "--nonlinear", "--t-end", "0 s"), ("--t-end = '0 s': expected a time",)),
        (
            (str(EXAMPLE), "--nonlinear", "--min-phase-margin", "60"),
            ("min_phase_margin = 60.0: expected no limit on the physical drive",),
        ),
    ]
    for args, needles in cases:
        status, out, err = run(capsys, "check-robust", *args, "--samples", "4")
        assert_usage_error(status, out, err, *needles)


def test_the_nonlinear_histograms_are_clean(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    png = tmp_path / "robust.png"
    status, _, err = run(
        capsys, "check-robust", str(EXAMPLE), "--nonlinear", "--samples", "64", "--plot", str(png)
    )
    assert status == 0, err
    assert png.read_bytes().startswith(b"\x89PNG")
    check = _check("pulse", 200)
    fig: Any = plots.robust_histograms_figure(check)
    assert layout_problems(fig) == []
    fig.draw_without_rendering()
    renderer = fig.canvas.get_renderer()
    labels = {ax.get_xlabel() for ax in fig.axes}
    assert "back travel $\\Delta y_{back}$ [µm]" in labels
    assert {"peak flow $Q_{max}$ [L/min]", "lowest chamber pressure $p_{min}$ [MPa]"} <= labels
    for ax in fig.axes:  # the notes and legends inside their panel
        frame = ax.get_window_extent(renderer)
        legend = ax.get_legend()
        for artist in [*ax.texts, *([legend] if legend is not None else [])]:
            box = artist.get_window_extent(renderer)
            assert frame.x0 <= box.x0 and box.x1 <= frame.x1, ax.get_xlabel()
            assert frame.y0 <= box.y0 and box.y1 <= frame.y1, ax.get_xlabel()
    # the medians in the units shown: the back travel in µm, the pressure in MPa
    medians = {
        ax.get_xlabel(): lg.get_texts()[0].get_text()
        for ax in fig.axes
        if (lg := ax.get_legend()) is not None
    }
    p_min = check.percentiles["p_min"][PERCENTILES.index(50.0)]
    assert medians["lowest chamber pressure $p_{min}$ [MPa]"] == f"median {p_min / 1e6:.4g} MPa"
    assert "settled" in fig._suptitle.get_text()
