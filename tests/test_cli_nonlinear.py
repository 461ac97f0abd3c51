"""``ehsd simulate --nonlinear`` and the load profile of ``[load]`` (issue 10, sections 2-3).

* the JSON figures are those of :func:`ehsd.compute.nonlinear.nonlinear_step` and of
  :func:`ehsd.compute.quality.step_quality` called here on the same configuration;
* the paper's 27 V step on its physical drive (``examples/paper-physical.toml``) is
  rate-limited: the command is beyond I_max for more than 4 s and the piston's peak
  velocity is the closed-form plateau with leakage and friction to 1 %,
  A v + C_ip p_L = K_v sqrt((p_s - p_L)/2), p_L = b v / A (symmetric cylinder; as in
  ``tests/test_nonlinear.py``);
* with the current limit lifted, a small step (1e-4 of the paper's) settles within 0.5 %
  of the linear settling time;
* every wrong flag, file or value is one line and exit status 2;
* ``[load] step``/``step_time`` and ``table`` are read into ``Config.load`` and reach the
  simulation; their mistakes are one line naming the key;
* ``--plot`` writes a figure that passes :func:`test_figures.layout_problems`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
from conftest import assert_usage_error, run, run_json
from test_figures import layout_problems

from ehsd.compute.nonlinear import LoadForce, nonlinear_step
from ehsd.compute.quality import step_quality
from ehsd.config.document import Config, config_from_dict, load_config
from ehsd.errors import ConfigError, ParameterError
from ehsd.model.physical import physical_preset
from ehsd.report import figures as plots
from ehsd.report.text import fmt

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PAPER = str(EXAMPLES / "paper-physical.toml")


@pytest.fixture(scope="module")
def paper() -> dict[str, Any]:
    """The configured paper step through the API: config, nonlinear and linear figures."""
    config = load_config(PAPER)
    assert config.physical is not None
    figures, _ = nonlinear_step(config.physical, config.link, config.step, band=config.band)
    quality = step_quality(
        config.drive,
        config.link,
        step=config.step,
        band=config.band,
        reversal_tol=config.reversal_tol,
    )
    return {"config": config, "nonlinear": figures.item(), "linear": quality.record()}


def _plain(value: object) -> object:
    """A figure as the JSON writes it (NaN as null)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write(tmp_path: Path, text: str, name: str = "drive.toml") -> str:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


# ---------------------------------------------------------------- figures


def test_json_figures_are_those_of_the_api(capsys: pytest.CaptureFixture[str], paper: Any) -> None:
    d = run_json(capsys, "simulate", PAPER, "--nonlinear")
    nl = {k: v for k, v in d["nonlinear"].items() if k != "no_reversal"}
    assert nl == {k: _plain(v) for k, v in paper["nonlinear"].items()}
    lin = {k: v for k, v in d["linear"].items() if k != "no_reversal"}
    assert lin == paper["linear"]
    config = paper["config"]
    assert d["step"] == config.step and d["band"] == config.band
    assert d["travel"] == pytest.approx(config.step / float(config.physical.k_fb), rel=1e-15)
    assert d["I_max"] == float(config.physical.I_max)
    assert d["Q_max"] == float(config.physical.Q_max)
    assert d["limit_current"] is True and d["load"] is None
    # no reversal: back travel against the tolerance (1 µm by default), on each model
    assert d["nonlinear"]["no_reversal"] is (paper["nonlinear"]["back_travel"] <= 1e-6)
    assert d["linear"]["no_reversal"] is (paper["linear"]["max_back_travel"] <= 1e-6)


def test_the_saturated_paper_step_is_rate_limited_at_the_closed_form_plateau(
    capsys: pytest.CaptureFixture[str],
) -> None:
    d = run_json(capsys, "simulate", PAPER, "--nonlinear")
    nl = d["nonlinear"]
    assert nl["saturated_time"] > 4.0
    assert nl["peak_current"] == pytest.approx(d["I_max"], rel=1e-9)
    p = load_config(PAPER).physical
    assert p is not None
    A, b, C, K = float(p.A_A), float(p.b), float(p.C_ip), float(p.K_v)
    v = 0.05
    for _ in range(100):  # fixed point of the balance of flows at the plateau
        p_L = b * v / A
        v = (K * math.sqrt((float(p.p_s) - p_L) / 2) - C * p_L) / A
    assert nl["peak_velocity"] == pytest.approx(v, rel=0.01)
    assert not nl["cavitation"] and not nl["failed"]


def test_text_shows_both_columns_the_limits_and_the_verdict(
    capsys: pytest.CaptureFixture[str], paper: Any
) -> None:
    status, out, err = run(capsys, "simulate", PAPER, "--nonlinear")
    assert status == 0, err
    assert err == ""
    nl, lin = paper["nonlinear"], paper["linear"]
    lines = out.splitlines()
    row = next(line for line in lines if "settling time (±2 %)" in line)
    # the columns' width follows their widest cell: compare the cells, not the padding
    assert [c.strip() for c in row.split("│")[2:4]] == [
        fmt(lin["settling_time"]),
        fmt(nl["settling_time"]),
    ]
    for label, value, unit in (
        ("peak current asked by the block", fmt(nl["peak_command"]), "A"),
        ("peak flow", fmt(60e3 * nl["peak_flow"]), "L/min"),
        ("peak velocity", fmt(1e3 * nl["peak_velocity"]), "mm/s"),
        ("lowest chamber pressure (gauge)", fmt(nl["p_min"] / 1e6), "MPa"),
        ("highest chamber pressure (gauge)", fmt(nl["p_max"] / 1e6), "MPa"),
    ):
        line = next(x for x in lines if f"│ {label} " in x)
        assert [c.strip() for c in line.split("│")[1:4]] == [label, value, unit]
    q_max = float(paper["config"].physical.Q_max) / float(paper["config"].physical.A_A)
    assert lines[-1] == (
        f"verdict: the current saturates for {fmt(nl['saturated_time'], 3)} s: the step is "
        f"rate-limited near Q_max/A = {fmt(1e3 * q_max, 3)} mm/s (peak velocity "
        f"{fmt(1e3 * nl['peak_velocity'], 3)} mm/s); the linear settling time "
        f"{fmt(lin['settling_time'], 3)} s becomes {fmt(nl['settling_time'], 3)} s "
        f"({fmt(nl['settling_time'] / lin['settling_time'], 3)}×)"
    )
    assert "rate-limited near Q_max/A = 60.2 mm/s" in lines[-1]


def test_a_small_step_without_the_current_limit_settles_as_the_linear_model(
    capsys: pytest.CaptureFixture[str],
) -> None:
    d = run_json(capsys, "simulate", PAPER, "--nonlinear", "--no-current-limit", "--step", "2.7 mV")
    config = load_config(PAPER)
    t_lin = float(step_quality(config.drive, config.link, step=2.7e-3).settling_time)
    assert d["limit_current"] is False and d["step"] == 2.7e-3
    assert abs(d["nonlinear"]["settling_time"] - t_lin) <= 5e-3 * t_lin
    assert d["verdict"].startswith("without the current limit the block asks for up to ")
    assert "the linear settling time holds" in d["verdict"]


def test_t_end_sets_the_span(capsys: pytest.CaptureFixture[str]) -> None:
    d = run_json(capsys, "simulate", PAPER, "--nonlinear", "--t-end", "2 s")
    assert d["nonlinear"]["t_end"] == 2.0
    assert d["nonlinear"]["settling_time"] is None  # the slew takes 4.4 s
    assert "does not settle within t_end = 2 s" in d["verdict"]


def test_without_config_the_physical_preset_is_simulated(
    capsys: pytest.CaptureFixture[str],
) -> None:
    d = run_json(capsys, "simulate", "--nonlinear", "--step", "2.7 V")
    p = physical_preset("paper")
    f, _ = nonlinear_step(p, Config().link, 2.7)
    assert d["source"] == "physical preset paper"
    assert d["nonlinear"]["settling_time"] == float(f.settling_time)


def test_output_file_and_quiet(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    target = tmp_path / "nl.json"
    status, out, err = run(capsys, "simulate", PAPER, "--nonlinear", "--json", "-o", str(target))
    assert (status, out, err) == (0, "", f"ehsd: wrote {target}\n")
    assert json.loads(target.read_text(encoding="utf-8"))["verdict"].startswith("the current")
    assert run(capsys, "simulate", PAPER, "--nonlinear", "--quiet") == (0, "", "")


# ---------------------------------------------------------------- errors


@pytest.mark.parametrize(
    ("args", "line"),
    [
        (
            [str(EXAMPLES / "paper.toml"), "--nonlinear"],
            f"--nonlinear needs a physical drive: {EXAMPLES / 'paper.toml'} has no physical "
            "sections; add [supply], [fluid], [valve], [cylinder], [load], [gauge] and "
            '[amplifier], or [physical] preset = "paper" (see examples/paper-physical.toml)',
        ),
        ([PAPER, "--t-end", "5 s"], "--t-end applies only with --nonlinear"),
        ([PAPER, "--no-current-limit"], "--no-current-limit applies only with --nonlinear"),
        (
            [PAPER, "--nonlinear", "--ramp", "1"],
            "--ramp applies only without --nonlinear (a linear figure)",
        ),
        (
            [PAPER, "--nonlinear", "--t-end", "-1 s"],
            "--t-end = '-1 s': expected a time > 0, e.g. '5 s'",
        ),
        ([PAPER, "--nonlinear", "--t-end", "0"], "--t-end = '0': expected a time > 0, e.g. '5 s'"),
        (
            [PAPER, "--nonlinear", "--t-end", "5 kg"],
            "--t-end = '5 kg': expected a quantity in s (got a mass, [mass])",
        ),
        ([PAPER, "--nonlinear", "--t-end", "inf"], "--t-end = 'inf': expected a finite number"),
        (
            [PAPER, "--nonlinear", "--step", "60 V"],
            "--step = '60 V': expected a step whose travel ΔU/k_fb = 0.5556 m fits in the "
            "stroke 0.5 m",
        ),
        (
            [PAPER, "--nonlinear", "--band", "2"],
            "--band = '2': expected a fraction with 0 < band < 1, e.g. 0.02 or '2 %'",
        ),
        (
            [PAPER, "--nonlinear", "--plot", "x.pdf"],
            "--plot x.pdf: unsupported file type '.pdf'; expected .png or .svg",
        ),
    ],
)
def test_a_wrong_flag_is_one_line(
    capsys: pytest.CaptureFixture[str], args: list[str], line: str
) -> None:
    status, out, err = run(capsys, "simulate", *args)
    assert_usage_error(status, out, err)
    assert err == f"ehsd: error: {line}\n"


def test_a_step_beyond_the_stroke_in_the_file_names_the_key(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = write(tmp_path, '[physical]\npreset = "paper"\n[input]\nstep = "60 V"\n')
    status, out, err = run(capsys, "simulate", path, "--nonlinear")
    assert_usage_error(status, out, err)
    assert err == (
        f"ehsd: error: {path}: input.step = '60 V': expected a step whose travel "
        "ΔU/k_fb = 0.5556 m fits in the stroke 0.5 m\n"
    )


# ---------------------------------------------------------------- the load profile

PRESET = {"physical": {"preset": "paper"}}


def test_a_load_step_and_a_table_are_read_in_si() -> None:
    c = config_from_dict({**PRESET, "load": {"step": "2 kN", "step_time": "500 ms"}})
    assert c.load == LoadForce.step(2000.0, at=0.5)
    table = [["0 s", "0 N"], ["1 s", "2 kN"], ["1 s", "-0.5 kN"], ["2.5 s", 0]]
    c = config_from_dict({**PRESET, "load": {"table": table, "m": "700 kg"}})
    assert c.load == LoadForce((0.0, 1.0, 1.0, 2.5), (0.0, 2000.0, -500.0, 0.0))
    assert c.physical is not None and float(c.physical.m) == 700.0
    assert config_from_dict(PRESET).load is None


@pytest.mark.parametrize(
    ("load", "line"),
    [
        (
            {"step": "1 kN", "step_time": "-1 s"},
            "load.step_time = '-1 s': expected a time >= 0, e.g. '0.5 s'",
        ),
        (
            {"step": "1 kN", "step_time": "1 m"},
            "load.step_time = '1 m': expected a quantity in s (got a length, [length])",
        ),
        (
            {"step": "1 kg", "step_time": "1 s"},
            "load.step = '1 kg': expected a quantity in N (got a mass, [mass])",
        ),
        (
            {"step": "1e9 N", "step_time": "1 s"},
            "load.step = '1e9 N': expected a force within ±1e+08 N, e.g. '2 kN'",
        ),
        (
            {"step": "1 kN"},
            "load.step_time: missing; expected a quantity in s (when load.step acts)",
        ),
        (
            {"step_time": "1 s"},
            "load.step: missing; expected a quantity in N (the change of the load force at "
            "load.step_time)",
        ),
        (
            {"step": "1 kN", "step_time": "1 s", "table": [["0 s", "1 kN"]]},
            "load.step and load.table: a load change is a step or a table; remove one",
        ),
        (
            {"step_time": "1 s", "table": [["0 s", "1 kN"]]},
            "load.step_time and load.table: a load change is a step or a table; remove one",
        ),
        (
            {"table": "2 kN"},
            "load.table = '2 kN': expected a list of [time, force] rows, e.g. "
            '[["0 s", "0 N"], ["1 s", "2 kN"]]',
        ),
        (
            {"table": []},
            "load.table = []: expected a list of [time, force] rows, e.g. "
            '[["0 s", "0 N"], ["1 s", "2 kN"]]',
        ),
        (
            {"table": [["0 s", "0 N"], ["1 s"]]},
            'load.table row 2 = [\'1 s\']: expected a pair [time, force], e.g. ["1 s", "2 kN"]',
        ),
        (
            {"table": [["1 s", "0 N"], ["0.5 s", "1 kN"]]},
            "load.table row 2 time = '0.5 s': expected a time >= the one of row 1 (1 s)",
        ),
        (
            {"table": [["1 s", "0 N"], ["1 s", "1 kN"], ["1 s", "2 kN"]]},
            "load.table row 3 time = '1 s': expected at most two rows at one time (a jump)",
        ),
        (
            {"table": [["-1 s", "0 N"]]},
            "load.table row 1 time = '-1 s': expected a time >= 0, e.g. '0.5 s'",
        ),
        (
            {"table": [["0 s", "2 m"]]},
            "load.table row 1 force = '2 m': expected a quantity in N (got a length, [length])",
        ),
        (
            {"table": [["0 s", "0 N"]] * 1001},
            "load.table = '1001 rows': expected at most 1000 rows",
        ),
        ({"steps": "1 kN"}, "load.steps: unknown key; did you mean 'step'?"),
    ],
)
def test_a_wrong_load_profile_is_one_line(load: dict[str, object], line: str) -> None:
    with pytest.raises(ConfigError) as info:
        config_from_dict({**PRESET, "load": load}, "f.toml")
    assert str(info.value) == f"f.toml: {line}"


def test_a_load_key_at_the_top_level_says_where_it_goes() -> None:
    with pytest.raises(ConfigError, match=r"^f\.toml: step_time: unknown top-level key; put it "):
        config_from_dict({**PRESET, "step_time": "1 s"}, "f.toml")


def test_a_load_profile_needs_a_physical_drive() -> None:
    with pytest.raises(ParameterError, match="expected a physical drive for it to act on"):
        Config(load=LoadForce.step(1.0, at=0.0))


def test_the_load_reaches_the_simulation_and_the_span_covers_it(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = write(
        tmp_path,
        '[physical]\npreset = "paper"\n[load]\ntable = [["0 s", "0 N"], ["0.2 s", "20 kN"]]\n'
        '[input]\nstep = "2.7 V"\n',
    )
    d = run_json(capsys, "simulate", path, "--nonlinear")
    config = load_config(path)
    assert config.physical is not None and config.load is not None
    unloaded, _ = nonlinear_step(config.physical, config.link, config.step)
    span = float(unloaded.t_end) + 0.2  # the default span, after the last change of the load
    figures, _ = nonlinear_step(
        config.physical, config.link, config.step, load=config.load, t_end=span
    )
    assert d["load"] == {"times": [0.0, 0.2], "forces": [0.0, 20000.0]}
    assert d["nonlinear"]["t_end"] == span
    assert {k: v for k, v in d["nonlinear"].items() if k != "no_reversal"} == {
        k: _plain(v) for k, v in figures.item().items()
    }
    # the load pushes the piston back: the integral action is missing, a static error stays
    assert d["nonlinear"]["final_error"] < 0
    assert d["nonlinear"]["p_max"] > float(unloaded.p_max)


def test_a_load_after_the_given_span_is_noted(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = write(
        tmp_path,
        '[physical]\npreset = "paper"\n[load]\nstep = "1 kN"\nstep_time = "3 s"\n'
        '[input]\nstep = "2.7 V"\n',
    )
    status, out, err = run(capsys, "simulate", path, "--nonlinear", "--t-end", "1 s", "--json")
    assert status == 0
    assert (
        err == "ehsd: note: the load changes until 3 s, beyond the simulated span 1 s (--t-end)\n"
    )
    assert json.loads(out)["nonlinear"]["t_end"] == 1.0


# ---------------------------------------------------------------- the plot


def _keep_figures(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """The figures ``save_figure`` writes from now on (it still writes them)."""
    drawn: list[Any] = []
    save = plots.save_figure

    def keep(fig: Any, path: Any, **kwargs: Any) -> Path:
        drawn.append(fig)
        return save(fig, path, **kwargs)

    monkeypatch.setattr(plots, "save_figure", keep)
    return drawn


@pytest.mark.slow
@pytest.mark.parametrize(
    ("args", "columns"),
    [
        ([PAPER], 2),  # 0.043 s against 4.4 s: the linear transient beside the whole one
        ([PAPER, "--no-current-limit", "--step", "2.7 mV"], 1),
    ],
)
def test_the_plot_is_written_and_reads_cleanly(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    args: list[str],
    columns: int,
) -> None:
    drawn = _keep_figures(monkeypatch)
    target = tmp_path / "step.png"
    status, _, err = run(capsys, "simulate", *args, "--nonlinear", "--plot", str(target))
    assert status == 0, err
    assert f"ehsd: wrote {target}\n" in err
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    (fig,) = drawn
    assert layout_problems(fig) == []
    assert len(fig.axes) == 3 * columns
    labels = [ax.get_ylabel() for ax in fig.axes[::columns]]
    assert labels == [
        r"displacement $\Delta y$ [m]",
        r"coil current $i$ [A]",
        "chamber pressure [MPa]",
    ]
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert legend[:2] == ["nonlinear (physical drive)", "linear model"]
    limited = "--no-current-limit" not in args
    current = [t.get_text() for t in fig.axes[columns].get_legend().get_texts()]
    assert (r"$\pm I_{max}$" in current) is limited


@pytest.mark.slow
def test_the_plot_marks_the_load_change(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    path = write(
        tmp_path,
        '[physical]\npreset = "paper"\n[load]\nstep = "20 kN"\nstep_time = "0.3 s"\n'
        '[input]\nstep = "2.7 V"\n',
    )
    drawn = _keep_figures(monkeypatch)
    status, _, err = run(capsys, "simulate", path, "--nonlinear", "--plot", str(tmp_path / "l.svg"))
    assert status == 0, err
    (fig,) = drawn
    assert layout_problems(fig) == []
    assert "load change" in [t.get_text() for t in fig.axes[0].get_legend().get_texts()]


# ---------------------------------------------------------------- the verdict


def _record(paper: Any, **changes: Any) -> dict[str, Any]:
    """The paper's record of ``simulate --nonlinear`` with figures changed by hand
    (``nonlinear__p_min``: the nonlinear figure ``p_min``)."""
    from ehsd.cli.simulate import nonlinear_record

    config = paper["config"]
    figures, _ = nonlinear_step(config.physical, config.link, config.step, band=config.band)
    quality = step_quality(
        config.drive, config.link, step=config.step, band=config.band, reversal_tol=1e-6
    )
    record = nonlinear_record(config, figures, quality, limit_current=True)
    for key, value in changes.items():
        part, name = key.split("__")
        record[part][name] = value
    return record


def test_the_verdict_of_a_step_within_the_limits(paper: Any) -> None:
    from ehsd.cli.simulate import verdict

    ts = paper["linear"]["settling_time"]
    record = _record(
        paper,
        nonlinear__saturated_time=0.0,
        nonlinear__peak_current=0.25,
        nonlinear__settling_time=1.03 * ts,
    )
    tail = (
        "; the linear settling time "
        f"holds: {fmt(ts, 3)} s linear, {fmt(1.03 * ts, 3)} s nonlinear (+3 %)"
    )
    assert verdict({**record, "impulse_clipped": False}) == (
        "the current stays within ±I_max = 1 A (peak 0.25 A)" + tail
    )
    # the paper's link is an ideal PD (T_in = 0): the limit clipped its impulse
    assert verdict(record).startswith(
        "the current limit clips the ideal derivative's impulse at the step to nothing"
    )
    assert verdict(record).endswith(tail)


def test_the_verdict_names_a_failed_run_cavitation_a_reversal_and_an_unstable_model(
    paper: Any,
) -> None:
    from ehsd.cli.simulate import verdict

    record = _record(
        paper,
        nonlinear__failed=True,
        nonlinear__steps=2_000_000.0,
        nonlinear__cavitation=True,
        nonlinear__p_min=-0.09e6,
        linear__stable=False,
        linear__settling_time=None,
        linear__no_reversal=True,
    )
    clauses = verdict(record).split("; ")
    assert clauses[0] == (
        "the integrator stopped at its step limit (2000000 steps) before t_end = 12.6 s: "
        "the figures cover the part simulated"
    )
    assert clauses[1].startswith("the current saturates for 4.48 s: the step is rate-limited")
    assert clauses[2:] == [
        "the linear model is unstable",
        "the physical drive settles in 4.41 s",
        "no reversal holds on the linear model but not on the physical drive "
        "(back travel 11.04 µm > 1 µm)",
        "a chamber cavitates (lowest pressure -0.09 MPa)",
    ]


def test_a_relative_reversal_tolerance_is_a_fraction_of_the_travel(
    capsys: pytest.CaptureFixture[str], paper: Any
) -> None:
    d = run_json(capsys, "simulate", PAPER, "--nonlinear", "--reversal-tol", "0.1 %")
    assert d["reversal_tol"] == pytest.approx(0.001 * 0.25, rel=1e-12)
    back = paper["nonlinear"]["back_travel"]
    assert 1e-6 < back <= 0.001 * 0.25  # fails at 1 µm, holds at 0.1 % of Δy
    assert d["nonlinear"]["no_reversal"] is True
    assert d["linear"]["no_reversal"] is False
    assert d["verdict"].endswith(
        "no reversal fails on the linear model but holds on the physical drive "
        "(back travel 11.04 µm ≤ 250 µm)"
    )


def test_the_linear_simulate_writes_its_output_file_and_json_even_when_quiet(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    target = tmp_path / "lin.txt"
    status, out, err = run(capsys, "simulate", "-o", str(target))
    assert (status, out, err) == (0, "", f"ehsd: wrote {target}\n")
    assert target.read_text(encoding="utf-8").startswith("link: real-pd k = 6, T = 0.04 s")
    status, out, err = run(capsys, "simulate", "--json", "--quiet")
    assert status == 0 and err == "" and json.loads(out)["stable"] is True


def test_a_wound_up_integral_action_gets_a_longer_span_and_its_overshoot_named(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """A PID link in the saturation winds up: it settles after the default span, which
    is then taken 4 times (once), and overshoots far beyond its linear overshoot."""
    path = write(
        tmp_path,
        '[physical]\npreset = "paper"\n[link]\ntype = "pid"\nk_p = 1.5\nk_i = 0.5\n'
        'k_d = 0.01\nT_f = "1 ms"\n[input]\nstep = "2.7 V"\n',
    )
    config = load_config(path)
    assert config.physical is not None
    short, _ = nonlinear_step(config.physical, config.link, config.step)
    assert math.isnan(float(short.settling_time))
    longer, _ = nonlinear_step(
        config.physical, config.link, config.step, t_end=4 * float(short.t_end)
    )
    d = run_json(capsys, "simulate", path, "--nonlinear")
    nl = {k: v for k, v in d["nonlinear"].items() if k != "no_reversal"}
    assert nl == {k: _plain(v) for k, v in longer.item().items()}
    over_l, over_n = d["linear"]["overshoot_percent"], d["nonlinear"]["overshoot"]
    assert over_n > over_l + 1
    assert d["verdict"].endswith(f"; the overshoot {fmt(over_l, 3)} % becomes {fmt(over_n, 3)} %")
