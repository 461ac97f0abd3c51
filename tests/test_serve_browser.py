"""``ehsd serve`` in a browser (issue 12): Debian's chromium driven by playwright, as the
report's test does.  The page's numbers are checked against the library (the settling time
``ehsd simulate --json`` prints, ``ehsd tune``'s optimum), the map moves the design, the
export reloads, and the console stays clean.  A screenshot goes to
``test-artifacts/serve.png``.
"""

from __future__ import annotations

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
