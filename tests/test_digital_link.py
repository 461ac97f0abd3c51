"""The digital link from the configuration to the report (issue 11, part 3): ``[link]
sample_time``, ``--sample-time`` on simulate, tune and choose, and the study's section
"sampling".  The numbers are checked against :func:`ehsd.compute.sampled.sampled_step_quality`
called directly (itself tested against python-control in ``tests/test_sampled.py``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from conftest import run

import ehsd
from ehsd.compute.sampled import sampled_step_quality
from ehsd.config.document import config_from_dict
from ehsd.design.sampling import Sampling, sampling_study
from ehsd.design.study import StudySettings
from ehsd.report.study import write_study

DRIVE = ehsd.preset("paper")
LINK = ehsd.RealPD(k=6.0, T=0.04, T_in=1.17e-4)


def test_the_link_section_makes_the_link_digital() -> None:
    cfg = config_from_dict(
        {
            "link": {
                "type": "real-pd",
                "k": 6,
                "T": "40 ms",
                "T_in": "0.117 ms",
                "sample_time": "100 us",
                "discretisation": "backward-euler",
                "delay": True,
            }
        }
    )
    assert cfg.sampling == Sampling(1e-4, "backward-euler", True)
    assert config_from_dict({}).sampling is None
    assert config_from_dict({"link": {"type": "real-pd", "k": 6, "T": 0.04}}).sampling is None


@pytest.mark.parametrize(
    ("table", "needle"),
    [
        ({"sample_time": "0 s"}, "link.sample_time = '0 s': expected a finite sample time > 0"),
        ({"sample_time": "1 V"}, "link.sample_time"),
        ({"sample_time": "1 ms", "discretisation": "euler"}, "link.discretisation = 'euler'"),
        ({"discretisation": "zoh"}, "link.discretisation: needs link.sample_time"),
        ({"sample_time": "1 ms", "delay": "yes"}, "link.delay = 'yes': expected true or false"),
    ],
)
def test_bad_sampling_keys_name_the_key(
    table: dict[str, object], needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lines = ["[link]", 'type = "real-pd"', "k = 6", 'T = "40 ms"']
    for key, value in table.items():
        lines.append(f"{key} = {json.dumps(value)}")
    path = tmp_path / "c.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    status, out, err = run(capsys, "simulate", str(path))
    assert status == 2 and out == ""
    assert needle in err and err.count("\n") == 1, err


def test_simulate_reports_the_sampled_loops_figures(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(
        capsys, "simulate", "--T-in", "0.117 ms", "--sample-time", "0.4 ms", "--json"
    )
    assert status == 0
    record = json.loads(out)
    expected = sampled_step_quality(DRIVE, LINK, sample_time=4e-4)
    assert record["settling_time"] == pytest.approx(float(expected.settling_time), rel=1e-12)
    assert record["sampling"] == {"sample_time": 4e-4, "discretisation": "tustin", "delay": False}
    continuous = ehsd.step_quality(DRIVE, LINK)
    assert record["settling_time"] != pytest.approx(float(continuous.settling_time), rel=1e-6)
    # flags without a sample time are refused
    status, _, err = run(capsys, "simulate", "--delay")
    assert status == 2 and "--delay needs a sample time" in err


@pytest.mark.slow
def test_tune_tunes_the_digital_link(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(
        capsys, "tune", "--T-in", "0.117 ms", "--sample-time", "0.3 ms", "--delay", "--json"
    )
    assert status == 0
    record = json.loads(out)
    assert record["sampling"] == {"sample_time": 3e-4, "discretisation": "tustin", "delay": True}
    link = ehsd.make_link("real-pd", **{k: v for k, v in record["link"].items() if k != "type"})
    again = sampled_step_quality(DRIVE, link, sample_time=3e-4, delay=True)
    assert record["metrics"]["settling_time"] == pytest.approx(
        float(again.settling_time), rel=1e-12
    )
    assert record["metrics"]["overshoot_percent"] == 0.0
    # tuned on the sampled loop: the same link's continuous figures are others
    continuous = ehsd.step_quality(DRIVE, link)
    assert float(continuous.settling_time) != pytest.approx(
        record["metrics"]["settling_time"], rel=1e-3
    )


@pytest.mark.slow
def test_choose_ranks_only_the_series_kinds_as_digital(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status, out, _ = run(
        capsys,
        "choose",
        "--kinds",
        "none,real-pd,lead-lag,acceleration-fb",
        "--sample-time",
        "100 us",
        "--json",
        "-o",
        str(tmp_path / "choice"),
    )
    assert status == 0
    record = json.loads(out)
    kinds = [row["kind"] for row in record["ranking"]]
    assert sorted(kinds) == ["lead-lag", "none", "real-pd"]
    assert "acceleration-fb" in record["skipped"]
    assert "as a digital: T_s = 0.1 ms" in record["recommendation"]


@pytest.mark.slow
def test_the_study_has_the_sampling_section(tmp_path: Path) -> None:
    small = StudySettings(map_k=(1.0, 6.0, 8), map_T=(0.0, 0.2, 8), t_in_points=5, sample_points=7)
    r = ehsd.run_study(DRIVE, ehsd.RealPD(k=6, T=0.04), settings=small)
    assert r.sampling is not None
    # the ideal link of the config is studied as built: T_in = T_min/10
    assert r.sampling.link is not None
    assert float(r.sampling.link.T_in) == pytest.approx(DRIVE.T_min / 10, rel=1e-12)
    direct = sampling_study(DRIVE, r.sampling.link, r.sampling.sample_times)
    assert r.sampling.threshold == pytest.approx(direct.threshold, rel=1e-12)
    assert 0 < r.sampling.ratio < 2 and math.isfinite(r.sampling.threshold)
    summary = r.summary()["sampling"]
    assert summary["threshold"] == r.sampling.threshold
    # the study also says what the configured link costs (compute.costs, called directly)
    from ehsd.compute.costs import correction_costs

    costs = r.summary()["costs"]["corrected"]
    direct = correction_costs(DRIVE, ehsd.RealPD(k=6, T=0.04)).record()
    assert costs["static_stiffness"] == pytest.approx(direct["static_stiffness"], rel=1e-12)
    path = write_study(r, tmp_path / "study")
    html = (path / "report.html").read_text(encoding="utf-8")
    assert 'id="sampling"' in html and "The digital link: its sample time" in html
    # both limits: within 5 % of the settling time, and stable at all (issue 22)
    assert "the largest stable sample time" in html
    assert summary["stable_limit"] > summary["threshold"] > 0
    assert "what it costs" in html and "static stiffness [N/µm]" in html
    assert (path / "data" / "sampling_T_s.csv").is_file()
    assert (path / "figures" / "sampling_T_s.png").is_file()
    # a feedback kind has no digital form: no section
    fb = ehsd.run_study(DRIVE, ehsd.AccelerationFeedback(k_a=0.01, T_a=0.002), settings=small)
    assert fb.sampling is None
