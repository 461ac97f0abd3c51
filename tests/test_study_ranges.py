"""The study's ranges follow from the drive (``ehsd.design.ranges.study_ranges``), and
values of ``[study]`` that cannot make a family are one line.

The press (``examples/press.toml``: 690 kg, 10 cm², 21 MPa, a 40 L/min valve at 70 bar
with its 90° phase at 100 Hz, 40 mm stroke) is stable only for k < k* ≈ 3.3 at T = 0 and
T < T* ≈ 0.01 s: on the paper's map (k 0.5 … 8, T 0 … 0.6 s) 99 % of the points are
unstable, and its T family (0.01 … 0.6 s) entirely.  Stability is checked here by the
closed loop's eigenvalues (``ehsd.poles``), not by the step figures the study computes;
the paper's own ranges are the paper's (section 4, Figs. 5 and 6).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import run, write_files

import ehsd
from ehsd.config.document import config_from_dict
from ehsd.config.sections import study_settings
from ehsd.report.figures import transient_figure

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PRESS = EXAMPLES / "press.toml"


def _stable(drive: ehsd.DriveParameters, k: float, T: float) -> bool:
    return bool(ehsd.poles(drive, ehsd.RealPD(k=k, T=T)).stable)


def _k_limit(drive: ehsd.DriveParameters) -> float:
    """k* at T = 0 by bisection on the eigenvalues."""
    lo, hi = 1e-3, 1e3
    assert _stable(drive, lo, 0.0) and not _stable(drive, hi, 0.0)
    for _ in range(60):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if _stable(drive, mid, 0.0) else (lo, mid)
    return float(lo)


@pytest.fixture(scope="module")
def press() -> ehsd.Config:
    return ehsd.load_config(PRESS)


def test_the_press_map_and_families_follow_its_stability_limits(press: ehsd.Config) -> None:
    s = study_settings(press)
    drive, k_link = press.drive, float(press.link.k)  # type: ignore[attr-defined]
    k_star = _k_limit(drive)
    assert 2.0 < k_star < 5.0  # the press: far below the paper's 27
    # the map reaches beyond the limit, and a sensible share of it is stable
    assert s.map_k[0] < k_star < s.map_k[1] <= 2 * k_star
    ks = np.linspace(s.map_k[0], s.map_k[1], 25)
    Ts = np.linspace(s.map_T[0], s.map_T[1], 25)
    share = np.mean([[_stable(drive, k, T) for T in Ts] for k in ks])
    assert 0.1 < share < 0.9, share
    # the T family at the press's k: stable members and unstable ones (across T*)
    members = [_stable(drive, k_link, T) for T in s.T_family]
    assert 2 <= sum(members) <= len(members) - 2, (s.T_family, members)
    # the k family at T = 0: every member stable, the last within a factor 2 of k*
    assert all(_stable(drive, k, 0.0) for k in s.k_family)
    assert max(s.k_family) > k_star / 2
    assert "k* = 3.3" in s.ranges  # the report says where they came from


@pytest.mark.parametrize("config", [None, "paper.toml", "paper-physical.toml"])
def test_the_papers_drive_keeps_the_papers_ranges(config: str | None) -> None:
    cfg = ehsd.Config() if config is None else ehsd.load_config(EXAMPLES / config)
    s = study_settings(cfg)
    # section 4 of the paper: Fig. 5 at k = 1 … 6, Fig. 6 at T = 0.01 … 0.6 s; the map
    assert s.k_family == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    assert s.T_family == (0.01, 0.02, 0.04, 0.06, 0.1, 0.2, 0.4, 0.6)
    assert (s.map_k, s.map_T) == ((0.5, 8.0, 200), (0.0, 0.6, 200))
    assert (s.t_in_range, s.sample_range, s.T_family_k) == ((1e-3, 10.0), (0.01, 2.0), None)


def test_ranges_given_in_the_study_section_are_kept(press: ehsd.Config) -> None:
    raw = {**press.raw, "study": {"map_k": [1, 2, 10], "T_family": ["1 ms", "2 ms"]}}
    s = study_settings(config_from_dict(raw))
    assert s.map_k == (1.0, 2.0, 10) and s.T_family == (0.001, 0.002)
    derived = study_settings(press)
    assert s.k_family == derived.k_family and s.map_T == derived.map_T
    assert s.k_family != (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)  # not the paper's
    assert "[study] sets T_family, map_k" in s.ranges


def test_the_web_tuner_spans_the_studys_ranges(press: ehsd.Config) -> None:
    from ehsd.design.ranges import study_ranges
    from ehsd.serve.api import Session

    session = Session(press)
    r = study_ranges(press.drive)
    for kind in ("real-pd", "ideal-pd"):
        bounds = session.setup()["kinds"][kind]["bounds"]
        assert tuple(bounds["k"]) == r.map_k and tuple(bounds["T"]) == r.map_T
    assert r.map_k[1] > _k_limit(press.drive)  # a margin beyond the limit
    answer = session.map(session.parse({}), {})
    assert (answer["k"][0], answer["k"][-1]) == pytest.approx(r.map_k)
    assert (answer["T"][0], answer["T"][-1]) == pytest.approx(r.map_T)


# --------------------------------------------------------------------------- families


def test_a_family_with_no_member_drawn_is_a_figure() -> None:
    t = np.linspace(0.0, 1.0, 11)
    for colormap in (None, "viridis"):
        fig = transient_figure(
            t, [("k = 0", np.full(11, np.nan))], title="k", colormap=colormap, note="none"
        )
        assert fig.axes[0].get_lines() == []


SMALL = 'map_k = [1, 6, 4]\nmap_T = ["0 s", "0.2 s", 4]\nt_in_points = 3\nsample_points = 3\n'


@pytest.mark.parametrize(
    ("line", "key"),
    [
        ("k_family = [0]", "study.k_family"),
        ("k_family = [0, 1]", "study.k_family"),
        ("k_family = [-1]", "study.k_family"),
        ("k_family = []", "study.k_family"),
        ("k_family = [nan]", "study.k_family"),
        ("T_family = [nan]", "study.T_family"),
        ('T_family = ["-1 s"]', "study.T_family"),
        ('T_family = ["200 s"]', "study.T_family"),
        ("T_family_k = -1", "study.T_family_k"),
        ("t_in_range = [1e3, 1e6]", "study.t_in_range"),
        ("t_in_range = []", "study.t_in_range"),
        ("sample_range = [0.1, nan]", "study.sample_range"),
        ("map_k = [nan, 6, 4]", "study.map_k"),
    ],
)
def test_family_and_range_values_that_cannot_be_studied_are_one_line(
    line: str,
    key: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    small = "\n".join(x for x in SMALL.splitlines() if not x.startswith(line.split()[0]))
    write_files(tmp_path, monkeypatch, {"c.toml": f"[study]\n{small}\n{line}\n"})
    status, out, err = run(capsys, "study", "c.toml", "-o", "out", "-q")
    assert (status, out) == (2, ""), err
    assert err.startswith("ehsd: error: ") and err.count("\n") == 1, err
    assert key in err and "internal" not in err
