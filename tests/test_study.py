"""The study core (`ehsd.run_study`) and its `[study]` settings.

Reference tier: the paper's claims (section 4: "about 7 times faster"; Fig. 5: k raises
the oscillation; condition (3)) and consistency with the exact poles.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import ehsd
from ehsd.config.document import config_from_dict
from ehsd.config.sections import study_settings
from ehsd.design.study import StudySettings, run_study

DRIVE = ehsd.preset("paper")
LINK = ehsd.RealPD(k=6.0, T=0.04)


@pytest.fixture(scope="module")
def study() -> ehsd.design.study.StudyResult:
    return run_study(DRIVE, LINK)


@pytest.mark.slow
def test_speedup_is_the_papers_seven_times(study: ehsd.design.study.StudyResult) -> None:
    """Section 4: k = 6, T = 0.04 s makes the drive about 7 times faster."""
    assert 6.5 <= study.speedup <= 8.5
    assert study.speedup == pytest.approx(
        float(study.baseline.settling_time) / float(study.corrected.settling_time)
    )
    assert str(study.baseline.character) == "monotonic"


def test_k_family_overshoot_rises_with_k(study: ehsd.design.study.StudyResult) -> None:
    """Fig. 5: at T = 0, raising k raises the oscillation."""
    os_ = np.asarray(study.k_family.quality.overshoot_percent)
    assert np.all(np.diff(os_) >= 0)
    positive = os_ > 0
    assert np.all(np.diff(os_[positive]) > 0)
    assert np.all(study.k_family.quality.stable)


def test_T_limit_is_consistent_with_the_poles(study: ehsd.design.study.StudyResult) -> None:
    """The stability limit T* at k = 6: stable just below, unstable just above (eig)."""
    t_star = float(study.T_limit.limit)
    assert 0.14 < t_star < 0.16
    below = ehsd.poles(DRIVE, ehsd.RealPD(k=6.0, T=0.999 * t_star)).stable
    above = ehsd.poles(DRIVE, ehsd.RealPD(k=6.0, T=1.001 * t_star)).stable
    assert bool(below) and not bool(above)
    # the T family: members beyond T* are listed as unstable, with their poles
    members = study.T_family.members()
    for m in members:
        assert m["stable"] == (m["T"] < t_star)
        if not m["stable"]:
            assert any(re > 0 for re, _ in m["poles"])
            assert m["settling_time"] is None


def test_inertia_threshold_below_t_min(study: ehsd.design.study.StudyResult) -> None:
    """Condition (3): T_in well below T_min leaves the settling time unchanged."""
    inertia = study.inertia
    assert inertia.within_range
    assert 0 < inertia.threshold < inertia.t_min
    ts0 = float(inertia.reference.settling_time)
    ts = np.asarray(inertia.quality.settling_time)
    inside = inertia.t_in < inertia.threshold
    assert np.all(np.abs(ts[inside] / ts0 - 1) < 0.05)
    just_above = ehsd.step_quality(DRIVE, ehsd.RealPD(k=6.0, T=0.04, T_in=inertia.threshold * 1.01))
    assert abs(float(just_above.settling_time) / ts0 - 1) >= 0.05


def test_map_boundary_and_fastest_monotonic(study: ehsd.design.study.StudyResult) -> None:
    m = study.map
    assert m.quality.shape == (m.k.size, m.T.size) == (200, 200)
    for i in range(0, m.k.size, 37):
        t_star = float(m.limit.limit[i])
        if np.isfinite(t_star):
            k = float(m.k[i])
            assert bool(ehsd.poles(DRIVE, ehsd.RealPD(k=k, T=t_star * (1 - 2e-4))).stable)
            assert not bool(ehsd.poles(DRIVE, ehsd.RealPD(k=k, T=t_star * (1 + 2e-4))).stable)
            # the grid agrees with the refined boundary
            col = np.asarray(m.quality.stable[i])
            assert np.all(col[m.T < t_star * (1 - 1e-3)])
    fm = m.fastest_monotonic
    assert fm is not None
    mono = np.asarray(m.quality.character == "monotonic") & (m.quality.overshoot_percent == 0)
    assert fm["settling_time"] == pytest.approx(np.min(m.quality.settling_time[mono]))
    q = ehsd.step_quality(DRIVE, ehsd.RealPD(k=fm["k"], T=fm["T"]))
    assert str(q.character) == "monotonic"
    assert float(q.overshoot_percent) == 0


def test_frequency_study_matches_margins(study: ehsd.design.study.StudyResult) -> None:
    direct = ehsd.margins(DRIVE, LINK)
    assert study.frequency.margins.phase_margin_deg[1] == pytest.approx(
        float(direct.phase_margin_deg), rel=1e-12
    )
    baseline_bw = float(ehsd.bandwidth(DRIVE, ehsd.NoLink()))
    assert study.frequency.bandwidth[0] == pytest.approx(baseline_bw)
    assert study.frequency.magnitude_db.shape == (2, study.frequency.omega.size)


def test_summary_is_json_and_deterministic(study: ehsd.design.study.StudyResult) -> None:
    small = StudySettings(map_k=(1.0, 6.0, 20), map_T=(0.0, 0.2, 20), t_in_points=9)
    a = json.dumps(run_study(DRIVE, LINK, settings=small).summary(), allow_nan=False)
    b = json.dumps(run_study(DRIVE, LINK, settings=small).summary(), allow_nan=False)
    assert a == b
    s = study.summary()
    for key in ("baseline", "corrected", "speedup", "stability_limit_T", "t_in_threshold", "t_min"):
        assert key in s
    json.dumps(s, allow_nan=False)


def test_unstable_configured_link_is_a_result() -> None:
    small = StudySettings(map_k=(1.0, 6.0, 8), map_T=(0.0, 0.2, 8), t_in_points=5)
    r = run_study(DRIVE, ehsd.RealPD(k=6.0, T=0.3), settings=small)
    assert not bool(r.corrected.stable)
    assert r.summary()["speedup"] is None


@pytest.mark.parametrize(
    ("study_table", "needle"),
    [
        ({"k_family": []}, "study.k_family = []: expected a non-empty list"),
        ({"map_T": ["0.6 s", "0 s", 50]}, "study.map_T = ['0.6 s', '0 s', 50]: expected start"),
        ({"map_k": [1, 6, 5000], "map_T": [0, 0.6, 5000]}, "study.map = '5000 x 5000 points'"),
        ({"k_famly": [1]}, "study.k_famly: unknown key; did you mean 'k_family'?"),
        ({"T_family": ["1 V"]}, "study.T_family = '1 V': expected a quantity in s"),
        ({"map_k": [1, 6]}, "study.map_k = [1, 6]: expected [start, stop, points]"),
        ({"t_in_points": 2.5}, "study.t_in_points = 2.5: expected a whole number"),
        ({"t_in_range": [10, 1]}, "study.t_in_range = [10, 1]: expected [lo, hi]"),
        ({"t_in_tolerance": "150 %"}, "study.t_in_tolerance = '150 %'"),
        ({"T_family": "10 ms"}, "study.T_family = '10 ms': expected a list of values"),
    ],
)
def test_bad_study_sections_are_one_line_errors(
    study_table: dict[str, object], needle: str
) -> None:
    cfg = config_from_dict({"study": study_table}, "study.toml")
    with pytest.raises(ehsd.ConfigError) as info:
        study_settings(cfg)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("study.toml: ")
    assert needle in message


def test_study_settings_with_units() -> None:
    cfg = config_from_dict(
        {"study": {"T_family": ["10 ms", 0.02], "T_family_k": 5, "t_in_tolerance": "2 %"}}
    )
    s = study_settings(cfg)
    assert s.T_family == (0.01, 0.02)
    assert s.T_family_k == 5.0
    assert s.t_in_tolerance == pytest.approx(0.02)
    assert study_settings(config_from_dict({})) == StudySettings()
