"""``ehsd serve`` in a browser (issue 12): Debian's chromium driven by playwright, as the
report's test does.  The page's numbers are checked against the library (the settling time
``ehsd simulate --json`` prints, ``ehsd tune``'s optimum), the map moves the design, the
export reloads, and the console stays clean.  A screenshot goes to
``test-artifacts/serve.png``.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from conftest_serve import running

import ehsd
from ehsd.config.document import load_config

# slow: a server and a headless chromium for each test
pytestmark = pytest.mark.slow

CHROMIUM = Path("/usr/bin/chromium")
ARTIFACTS = Path(__file__).resolve().parents[1] / "test-artifacts"
DRIVE = ehsd.preset("paper")


def _value(page: Any, selector: str) -> float:
    return float(page.input_value(selector))


def _settling(page: Any) -> float:
    text = page.inner_text("#fig-settling_time")
    return float(text.split()[0])


def _wait_settling(page: Any, expected: float) -> None:
    page.wait_for_function(
        """e => { const c = document.getElementById('fig-settling_time');
                  const v = c ? parseFloat(c.textContent) : NaN;
                  return isFinite(v) && Math.abs(v / e - 1) < 1e-3; }""",
        arg=expected,
        timeout=30_000,
    )


def test_the_tuner_in_the_browser(tmp_path: Path) -> None:
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: install the Debian package 'chromium'")
    from playwright.sync_api import sync_playwright

    errors: list[str] = []
    outside: list[str] = []
    with running() as base, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=["--no-sandbox"])
        try:
            page = browser.new_page(viewport={"width": 1500, "height": 1300}, accept_downloads=True)
            page.on(
                "console",
                lambda m: errors.append(m.text) if m.type in ("error", "warning") else None,
            )
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on(
                "request",
                lambda r: None if r.url.startswith((base, "data:")) else outside.append(r.url),
            )
            page.goto(base + "/")
            # the configured design, as `ehsd simulate --json` reports it
            q = ehsd.step_quality(DRIVE, ehsd.RealPD(k=6.0, T=0.04))
            _wait_settling(page, float(q.settling_time))
            # move k (typed entry): the settling time follows the library's
            page.fill("#param-k-value", "4")
            page.dispatch_event("#param-k-value", "change")
            q4 = ehsd.step_quality(DRIVE, ehsd.RealPD(k=4.0, T=0.04))
            _wait_settling(page, float(q4.settling_time))
            assert _settling(page) == pytest.approx(float(q4.settling_time), rel=1e-3)
            # move the k slider itself: its entry and the figures follow
            page.eval_on_selector(
                "#param-k",
                """s => { s.value = String(Number(s.min) + 0.3 * (Number(s.max) - Number(s.min)));
                          s.dispatchEvent(new Event('input', {bubbles: true}));
                          s.dispatchEvent(new Event('change', {bubbles: true})); }""",
            )
            page.wait_for_function(
                "() => Math.abs(parseFloat(document.getElementById('param-k-value').value) - 4)"
                " > 1e-6"
            )
            k_slider = _value(page, "#param-k-value")
            q_slider = ehsd.step_quality(DRIVE, ehsd.RealPD(k=k_slider, T=0.04))
            _wait_settling(page, float(q_slider.settling_time))
            # a click on the map moves the design there
            page.click("#tab-map")
            page.wait_for_selector("#plot-map .nsewdrag", timeout=60_000)
            box = page.locator("#plot-map .nsewdrag").first.bounding_box()
            assert box is not None
            before = (_value(page, "#param-k-value"), _value(page, "#param-T-value"))
            page.mouse.click(box["x"] + 0.25 * box["width"], box["y"] + 0.9 * box["height"])
            page.wait_for_function(
                "k => Math.abs(parseFloat(document.getElementById('param-k-value').value) - k)"
                " > 1e-6",
                arg=before[0],
                timeout=30_000,
            )
            k_map, T_map = _value(page, "#param-k-value"), _value(page, "#param-T-value")
            assert (k_map, T_map) != before and 0.5 <= k_map <= 8.0 and 0.0 <= T_map <= 0.3
            q_map = ehsd.step_quality(DRIVE, ehsd.RealPD(k=k_map, T=T_map))
            _wait_settling(page, float(q_map.settling_time))
            # drag the design's marker (an editable shape) to another place
            marker = page.locator("#plot-map .shapelayer path").last
            mb = marker.bounding_box()
            assert mb is not None
            cx, cy = mb["x"] + mb["width"] / 2, mb["y"] + mb["height"] / 2
            page.mouse.move(cx, cy)
            page.mouse.down()
            page.mouse.move(cx + 0.2 * box["width"], cy - 0.05 * box["height"], steps=8)
            page.mouse.up()
            page.wait_for_function(
                "k => Math.abs(parseFloat(document.getElementById('param-k-value').value) - k)"
                " > 1e-6",
                arg=k_map,
                timeout=30_000,
            )
            k_drag = _value(page, "#param-k-value")
            assert k_drag > k_map  # dragged to the right: a larger k
            q_drag = ehsd.step_quality(
                DRIVE, ehsd.RealPD(k=k_drag, T=_value(page, "#param-T-value"))
            )
            _wait_settling(page, float(q_drag.settling_time))
            # Tune: the controls land on ehsd tune's optimum (T_in held at the shown 0)
            page.click("#tune")
            page.wait_for_function(
                "() => document.getElementById('progress').classList.contains('hidden')"
                " && !document.getElementById('tune').disabled",
                timeout=120_000,
            )
            tuned = ehsd.tune(DRIVE, "real-pd", fixed={"T_in": 0.0})
            assert _value(page, "#param-k-value") == pytest.approx(float(tuned.link.k), rel=1e-4)  # type: ignore[attr-defined]
            assert _value(page, "#param-T-value") == pytest.approx(float(tuned.link.T), rel=1e-4)  # type: ignore[attr-defined]
            _wait_settling(page, float(tuned.quality.settling_time))
            # Export: three downloads; the TOML reloads to the shown design
            downloads: list[Any] = []
            page.on("download", downloads.append)
            page.click("#export")
            page.wait_for_function("() => true")
            for _ in range(100):
                if len(downloads) >= 3:
                    break
                page.wait_for_timeout(100)
            names = sorted(d.suggested_filename for d in downloads)
            assert names == ["design.toml", "figures.json", "response.csv"]
            toml = next(d for d in downloads if d.suggested_filename == "design.toml")
            path = tmp_path / "design.toml"
            toml.save_as(path)
            cfg = load_config(path)
            assert cfg.link.kind == "real-pd"
            assert float(cfg.link.k) == pytest.approx(float(tuned.link.k), rel=1e-4)  # type: ignore[attr-defined]
            again = ehsd.step_quality(cfg.drive, cfg.link)
            assert float(again.settling_time) == pytest.approx(_settling(page), rel=1e-3)
            ARTIFACTS.mkdir(exist_ok=True)
            page.screenshot(path=str(ARTIFACTS / "serve.png"), full_page=True)
        finally:
            browser.close()
    assert errors == []
    assert outside == []


def test_the_physical_drive_beside_the_linear_model(tmp_path: Path) -> None:
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: install the Debian package 'chromium'")
    from playwright.sync_api import sync_playwright

    from ehsd.compute.nonlinear import nonlinear_step
    from ehsd.model.physical import derive

    root = Path(__file__).resolve().parents[1]
    cfg = load_config(root / "examples" / "paper-physical.toml")
    assert cfg.physical is not None
    figures, _ = nonlinear_step(cfg.physical, cfg.link, cfg.step, band=cfg.band)
    expected = float(figures.settling_time)
    errors: list[str] = []
    with running(cfg) as base, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=["--no-sandbox"])
        try:
            page = browser.new_page(viewport={"width": 1500, "height": 1300})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(base + "/")
            page.wait_for_selector("#fig-settling_time", timeout=30_000)
            page.check("#nonlinear")
            page.wait_for_function(
                """e => { const c = document.getElementById('fig-nonlinear-settling_time');
                          const v = c ? parseFloat(c.textContent) : NaN;
                          return isFinite(v) && Math.abs(v / e - 1) < 1e-3; }""",
                arg=expected,
                timeout=60_000,
            )
            # a physical value changes the derived drive and the nonlinear response
            page.click("#physical summary")
            page.fill("#physical-m-value", "1380")
            page.dispatch_event("#physical-m-value", "change")
            heavy = cfg.physical.replace(m=1380.0)
            # the linear model follows the physical drive (T_c grows with the mass) ...
            linear = ehsd.step_quality(derive(heavy).drive, cfg.link, step=cfg.step)
            _wait_settling(page, float(linear.settling_time))
            # ... and the nonlinear response is of the heavier drive (rate-limited: nearly
            # the same settling time)
            slower, _ = nonlinear_step(heavy, cfg.link, cfg.step, band=cfg.band)
            shown = float(page.inner_text("#fig-nonlinear-settling_time").split()[0])
            assert shown == pytest.approx(float(slower.settling_time), rel=1e-3)
            ARTIFACTS.mkdir(exist_ok=True)
            page.screenshot(path=str(ARTIFACTS / "serve-physical.png"), full_page=True)
        finally:
            browser.close()
    assert errors == []


# ---------------------------------------------------------------- issue 22, the web tuner


@contextmanager
def _page(config: Any = None) -> Iterator[tuple[Any, list[str]]]:
    """A page of the tuner served with ``config``, and the console's errors (a 400 the
    page asked for aside: the browser logs every 4xx)."""
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: install the Debian package 'chromium'")
    from playwright.sync_api import sync_playwright

    errors: list[str] = []

    def console(m: Any) -> None:
        if m.type == "error" and "status of 400" not in m.text:
            errors.append(m.text)

    with running(config) as base, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=["--no-sandbox"])
        try:
            page = browser.new_page(viewport={"width": 1500, "height": 1300})
            page.set_default_timeout(120_000)  # 2 cores shared: plotly.js loads slowly
            page.on("console", console)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(base + "/")
            page.wait_for_selector("#fig-settling_time", timeout=30_000)
            yield page, errors
        finally:
            browser.close()


def _type(page: Any, selector: str, text: str) -> None:
    page.fill(selector, text)
    page.dispatch_event(selector, "change")


def _written(text: str) -> tuple[float, str]:
    """A quantity as a configuration file writes it: ``"16 MPa"`` -> (16.0, "MPa")."""
    number, unit = text.split(maxsplit=1)
    return float(number), unit


def test_the_physical_drive_is_shown_in_the_units_of_the_file_and_typed_with_units() -> None:
    import tomllib

    from ehsd.model.physical import derive

    root = Path(__file__).resolve().parents[1]
    path = root / "examples" / "paper-physical.toml"
    written = tomllib.loads(path.read_text(encoding="utf-8"))
    cfg = load_config(path)
    assert cfg.physical is not None
    with _page(cfg) as (page, errors):
        page.click("#physical summary")
        # each value in the unit the file wrote it in, not in SI (16 MPa, not 1.6e+7 Pa)
        for section, name in (("supply", "p_s"), ("valve", "Q_N"), ("cylinder", "V_dA")):
            number, unit = _written(written[section][name])
            assert _value(page, f"#physical-{name}-value") == pytest.approx(number, rel=1e-6)
            assert page.get_attribute(f"#physical-{name}-unit", "title") == unit
        # a value the file does not write: an engineering unit (101325 Pa = 0.101325 MPa)
        assert _value(page, "#physical-p_atm-value") == pytest.approx(0.101325, rel=1e-6)
        assert page.inner_text("#physical-p_atm-unit") == "MPa"
        assert page.inner_text("#physical-V_dA-unit") == "L"
        # typed with a unit: read as a configuration file reads it (21 MPa = 2.1e7 Pa)
        _type(page, "#physical-p_s-value", "21 MPa")
        harder = cfg.physical.replace(p_s=21e6)
        expected = ehsd.step_quality(derive(harder).drive, cfg.link, step=cfg.step)
        _wait_settling(page, float(expected.settling_time))
        assert _value(page, "#physical-p_s-value") == pytest.approx(21.0)
        # 40 L/min = 40e-3 m^3 / 60 s
        _type(page, "#physical-Q_N-value", "40 L/min")
        more = harder.replace(Q_N=40e-3 / 60)
        expected = ehsd.step_quality(derive(more).drive, cfg.link, step=cfg.step)
        _wait_settling(page, float(expected.settling_time))
        assert _value(page, "#physical-Q_N-value") == pytest.approx(40.0)
        # a plain number is in the unit shown: 18 (MPa)
        _type(page, "#physical-p_s-value", "18")
        expected = ehsd.step_quality(derive(more.replace(p_s=18e6)).drive, cfg.link, step=cfg.step)
        _wait_settling(page, float(expected.settling_time))
        # a unit of another dimension: the field says so, with the key and the value
        _type(page, "#physical-p_s-value", "21 kg")
        page.wait_for_selector("#physical-p_s-value[aria-invalid=true]", timeout=30_000)
        note = page.inner_text("#physical-p_s-value-error")
        assert "physical.p_s = '21 kg'" in note and "Pa" in note
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "serve-units.png"), full_page=True)
    assert errors == []


def test_a_bad_value_is_marked_at_its_field_and_the_old_design_greyed() -> None:
    with _page() as (page, errors):
        q = ehsd.step_quality(DRIVE, ehsd.RealPD(k=6.0, T=0.04))
        _wait_settling(page, float(q.settling_time))
        assert page.get_attribute("#param-k-value", "aria-invalid") is None
        _type(page, "#param-k-value", "-3")
        page.wait_for_selector("#param-k-value[aria-invalid=true]", timeout=30_000)
        # the message next to the field, tied to it, naming the key and the value
        note = page.locator("#param-k-value-error")
        assert note.is_visible()
        assert page.get_attribute("#param-k-value", "aria-describedby") == "param-k-value-error"
        assert "k = -3" in note.inner_text()
        field, below = page.locator("#param-k-value").bounding_box(), note.bounding_box()
        assert field is not None and below is not None
        assert 0 <= below["y"] - (field["y"] + field["height"]) < 40  # right under it
        # a visible style: not the border of a valid field
        valid = page.eval_on_selector("#param-T-value", "e => getComputedStyle(e).borderColor")
        invalid = page.eval_on_selector("#param-k-value", "e => getComputedStyle(e).borderColor")
        assert invalid != valid
        # the plots and figures still show k = 6: greyed, and said so
        assert page.locator("#stale-note").is_visible()
        # the grey fades in over 0.2 s (a CSS transition): wait for where it ends, not a frame of it
        for panel in (".step-panel", ".figures-panel", ".tabs-panel"):
            page.wait_for_function(
                "s => Number(getComputedStyle(document.querySelector(s)).opacity) < 0.6",
                arg=panel,
                timeout=5_000,
            )
        # a valid value again: the mark and the grey go, the figures are of k = 4
        _type(page, "#param-k-value", "4")
        q4 = ehsd.step_quality(DRIVE, ehsd.RealPD(k=4.0, T=0.04))
        _wait_settling(page, float(q4.settling_time))
        page.wait_for_selector("#stale-note", state="hidden", timeout=30_000)
        assert page.get_attribute("#param-k-value", "aria-invalid") is None
        assert page.locator("#param-k-value-error").count() == 0
        page.wait_for_function(
            "() => Number(getComputedStyle(document.querySelector('.step-panel')).opacity) === 1",
            timeout=5_000,
        )
    assert errors == []


def _cell(page: Any, name: str) -> str:
    return str(page.inner_text(f'#figures tr[data-name="{name}"] td.r')).strip()


def test_an_unstable_design_reads_its_margins_as_the_command_line() -> None:
    import json
    import subprocess
    import sys

    link = ehsd.RealPD(k=6.0, T=0.15)
    # the command line: `ehsd simulate --json` says the loop is unstable, with its poles
    out = subprocess.run(
        [sys.executable, "-m", "ehsd", "simulate", "--k", "6", "--T", "0.15", "--json"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    record = json.loads(out)
    assert record["stable"] is False
    right = sum(1 for re_, _ in record["poles"] if re_ >= 0)
    assert right > 0
    mg = ehsd.margins(DRIVE, link)
    with _page() as (page, errors):
        _type(page, "#param-T-value", "0.15")
        page.wait_for_function(
            "() => /unstable/.test(document.getElementById('verdict').textContent)",
            timeout=30_000,
        )
        # the costs of an unstable design are not defined: a dash, not ∞
        for name in ("static_stiffness", "noise_gain", "valve_peak_current"):
            assert _cell(page, name) == "—", name
        assert "∞" not in page.inner_text("#figures")
        # ehsd study's table: the margins, and "closed loop stable: no"
        assert _cell(page, "closed_loop_stable") == f"no ({right} RHP poles)"
        pm = float(_cell(page, "phase_margin_deg").rstrip("°"))
        gm = float(_cell(page, "gain_margin_db").removesuffix(" dB"))
        assert pm == pytest.approx(float(mg.phase_margin_deg), rel=5e-3)
        assert gm == pytest.approx(float(mg.gain_margin_db), rel=5e-3)
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "serve-unstable.png"), full_page=True)
    assert errors == []
