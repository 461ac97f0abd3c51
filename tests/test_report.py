"""The study and its report (``ehsd study``, :mod:`ehsd.report.study`): files, atomicity, a browser.

The study runs once per session on the paper's example (module fixture); the other tests
use small ``[study]`` grids.  Reference values, section 4 of V. Sokolov, O. Krol,
O. Stepanova, "Choice of Correcting Link for Electrohydraulic Servo Drive of Technological
Equipment": the real PD link k = 6, T = 0.04 s settles "about 7 times" faster than the
uncorrected drive (7.64 with the exact figures); raising k at T = 0 (Fig. 5) speeds the
drive up at the price of overshoot.  The stability limit is checked against the
closed-loop poles, not against itself.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import re
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import ehsd
from ehsd.cli import main
from ehsd.compute.metrics import METRIC
from ehsd.report import files as _io
from ehsd.report import study as _report
from ehsd.report.figures import rendering as _figures

REPO = Path(__file__).resolve().parents[1]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

#: A small study (seconds instead of the full grid) for the tests of the directory logic.
SMALL = """[study]
k_family = [1, 3, 6]
T_family = [0.01, 0.04, 0.2]
t_in_points = 9
map_k = [1, 6, 12]
map_T = [0, 0.2, 12]
samples = 301
"""


@pytest.fixture(scope="module")
def paper(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """``ehsd study`` on the paper's example, once: its directory and what it printed."""
    out = tmp_path_factory.mktemp("paper") / "ehsd-study"
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        status = main(["study", "-o", str(out)])
    assert status == 0, stderr.getvalue()
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    return {
        "dir": out,
        "stdout": stdout.getvalue(),
        "stderr": stderr.getvalue(),
        "summary": summary,
    }


@pytest.fixture
def small(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A working directory with ``small.toml`` (a quick study)."""
    (tmp_path / "small.toml").write_text(SMALL, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("EHSD_DEBUG", raising=False)
    return tmp_path


def leftovers(parent: Path) -> list[str]:
    """Temporary siblings a study may create (``DIR.tmp-*``, ``DIR.old-*``)."""
    return sorted(p.name for p in parent.iterdir() if ".tmp-" in p.name or ".old-" in p.name)


# --------------------------------------------------------------------------- the numbers


@pytest.mark.slow
def test_summary_reproduces_the_paper(paper: dict[str, Any]) -> None:
    s = paper["summary"]
    for key in (
        "baseline",
        "corrected",
        "speedup",
        "stability_limit_T",
        "t_in_threshold",
        "t_min",
        "families",
        "map",
        "frequency",
    ):
        assert key in s, key
    assert 6.5 <= s["speedup"] <= 8.5
    assert s["baseline"]["character"] == "monotonic"
    assert s["link"] == {"type": "real-pd", "k": 6.0, "T": 0.04, "T_in": 0.0}
    # Fig. 5: the overshoot never falls as k grows, and rises strictly once it is > 0
    overshoot = [m["overshoot_percent"] for m in s["families"]["k"]["members"]]
    assert overshoot[0] == 0.0
    for a, b in itertools.pairwise(overshoot):
        assert b >= a
        if a > 0:
            assert b > a
    assert overshoot[-1] > 0
    assert s["t_in_threshold"] < s["t_min"]
    assert s["map"]["fastest_monotonic"] is not None


def test_stability_limit_agrees_with_the_poles(paper: dict[str, Any]) -> None:
    s = paper["summary"]
    limit = s["stability_limit_T"]
    k = s["families"]["T"]["fixed"]["k"]
    drive = ehsd.preset("paper")
    assert bool(ehsd.poles(drive, ehsd.RealPD(k=k, T=0.999 * limit)).stable)
    assert not bool(ehsd.poles(drive, ehsd.RealPD(k=k, T=1.001 * limit)).stable)
    # the unstable members are listed with their poles, at least one in the right half-plane
    for member in s["families"]["T"]["members"]:
        if member["T"] > limit:
            assert member["stable"] is False
            assert any(re_ >= 0 for re_, _ in member["poles"])
        else:
            assert member["stable"] is True and "poles" not in member


def test_paragraph_on_stdout(paper: dict[str, Any]) -> None:
    assert paper["stderr"] == ""  # no terminal: no progress bar
    lines = paper["stdout"].splitlines()
    assert len(lines) == 1  # one paragraph (unwrapped when stdout is not a terminal)
    text = lines[0]
    s = paper["summary"]
    assert f"settles {s['speedup']:.3g} times faster than the uncorrected drive" in text
    assert f"stable only for T < {s['stability_limit_T']:.4g} s" in text
    fm = s["map"]["fastest_monotonic"]
    assert f"fastest monotonic design on the map is k = {fm['k']:#.3g}" in text
    assert f"T_in = {s['t_in_threshold'] * 1e3:#.3g} ms" in text
    assert text.endswith(f"Report: {paper['dir'] / 'report.html'}")


# --------------------------------------------------------------------------- the files


def test_figures_as_png_and_svg(paper: dict[str, Any]) -> None:
    from PIL import Image

    figures = paper["dir"] / "figures"
    # the paper's real PD link is a series link: the sampling figure after the inertia's
    names = (*_report.FIGURES[:4], *_report.SAMPLING_FIGURES, *_report.FIGURES[4:])
    assert sorted(p.name for p in figures.iterdir()) == sorted(
        f"{n}.{ext}" for n in names for ext in ("png", "svg")
    )
    for name in names:
        png = figures / f"{name}.png"
        blob = png.read_bytes()
        assert blob.startswith(PNG_SIGNATURE), name
        assert len(blob) > 10_000, name
        with Image.open(png) as image:
            dpi = image.info.get("dpi", (0, 0))
            assert min(dpi) >= 149.5, (name, dpi)
            assert image.size[0] >= 1000, (name, image.size)
        svg = (figures / f"{name}.svg").read_text(encoding="utf-8")
        assert "<svg" in svg[:1000], name
    # the map's coloured regions are a raster image inside the SVG (small, fast)
    assert "<image" in (figures / "map_kT.svg").read_text(encoding="utf-8")


def test_data_files_have_units_and_rows(paper: dict[str, Any]) -> None:
    data = paper["dir"] / "data"
    settings = ehsd.StudySettings()
    s = paper["summary"]

    def read(name: str) -> tuple[list[str], list[str]]:
        lines = (data / name).read_text(encoding="utf-8").splitlines()
        return lines[0].split(","), lines[1:]

    header, rows = read("step_baseline_corrected.csv")
    assert header == ["t [s]", "y baseline [m]", "y corrected [m]"]
    assert len(rows) == settings.samples
    header, rows = read("family_k.csv")
    assert header == ["t [s]", *(f"y k={v:g} [m]" for v in settings.k_family)]
    assert len(rows) == settings.samples
    header, rows = read("family_T.csv")
    assert header == ["t [s]", *(f"y T={v:g} [m]" for v in settings.T_family)]
    unstable = [i for i, m in enumerate(s["families"]["T"]["members"]) if not m["stable"]]
    assert unstable and all(row.split(",")[1 + unstable[0]] == "" for row in rows)
    header, rows = read("inertia_T_in.csv")
    assert header[:3] == ["T_in [s]", "stable", "character"]
    assert "settling_time [s]" in header and "overshoot_percent [%]" in header
    assert len(rows) == settings.t_in_points
    header, rows = read("map_kT.csv")
    assert header[:4] == ["k [-]", "T [s]", "stable", "character"]
    assert "settling_time [s]" in header and "itae [m*s^2]" in header
    assert len(header) == 2 + len(ehsd.METRICS)
    assert len(rows) == settings.map_k[2] * settings.map_T[2]
    counts = {c: sum(1 for r in rows if r.split(",")[3] == c) for c in ehsd.CHARACTERS}
    assert counts == s["map"]["counts"]
    header, rows = read("bode.csv")
    assert header[0] == "omega [rad/s]" and "phase corrected [deg]" in header
    assert len(rows) > 100
    header, rows = read("poles.csv")
    assert header == ["drive", "re [1/s]", "im [rad/s]", "natural_frequency [rad/s]", "damping [-]"]
    assert len(rows) == 12  # two 6th-order closed loops


def test_report_is_self_contained(paper: dict[str, Any]) -> None:
    page = (paper["dir"] / "report.html").read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>")
    assert "http://" not in page and "https://" not in page
    assert not re.search(r"""(?:src|href)\s*=\s*["']?\s*(?:[a-z]+:)?//""", page, re.I)
    assert "<script" not in page.lower() and "<link" not in page.lower()
    images = re.findall(r"<img\b[^>]*>", page)
    assert len(images) == len(_report.FIGURES) + len(_report.SAMPLING_FIGURES)
    for tag in images:
        assert re.search(r'src="data:image/png;base64,[A-Za-z0-9+/=]+"', tag), tag[:80]
    # every section, and the conclusions computed from the numbers
    for anchor in (
        "drive",
        "tf",
        "baseline",
        "family-k",
        "family-T",
        "inertia",
        "map",
        "frequency",
        "definitions",
    ):
        assert f'id="{anchor}"' in page, anchor
    s = paper["summary"]
    assert f"{s['speedup']:.3g} times faster" in page
    assert "which machining forbids" in page
    assert "holds with margin" in page
    for name in ehsd.METRICS:
        assert f"<code>{name}</code>" in page, name  # every metric is defined
    assert "a<sub>0</sub>" in page and "T + 1/D_EHSD" in page  # eq. (4), numbers and symbols


@pytest.mark.slow
def test_browser_renders_the_report(paper: dict[str, Any], tmp_path: Path) -> None:
    if not CHROMIUM.exists():
        pytest.fail(
            f"{CHROMIUM} is missing: install the Debian package 'chromium' "
            "(.ci/run does: apt-get install -y chromium)"
        )
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.fail("playwright is missing: pip install -e '.[test]'")
    url = (paper["dir"] / "report.html").resolve().as_uri()
    errors: list[str] = []
    requests: list[str] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1100, "height": 900})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("request", lambda r: requests.append(r.url))
            page.goto(url, wait_until="load")
            sizes = page.evaluate(
                "Array.from(document.images)"
                ".map(i => [i.complete, i.naturalWidth, i.naturalHeight])"
            )
            boxes = page.evaluate(
                "Array.from(document.querySelectorAll('svg')).map(s => {"
                " const b = s.getBoundingClientRect(); return [b.width, b.height]; })"
            )
            shot = tmp_path / "report.png"
            page.screenshot(path=str(shot), full_page=True)
        finally:
            browser.close()
    assert errors == []
    assert [u for u in requests if not u.startswith(("file:", "data:"))] == []
    assert len(sizes) + len(boxes) >= len(_report.FIGURES)
    for complete, width, height in sizes:
        assert complete and width > 0 and height > 0
    for width, height in boxes:
        assert width > 0 and height > 0
    assert shot.read_bytes().startswith(PNG_SIGNATURE)
    artifacts = REPO / "test-artifacts"
    artifacts.mkdir(exist_ok=True)
    shutil.copyfile(shot, artifacts / "report.png")


# --------------------------------------------------------------------------- reproducible


@pytest.mark.slow
def test_rerun_gives_identical_summary(
    paper: dict[str, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    again = tmp_path / "again"
    status = main(["study", "-o", str(again), "--json"])
    out, err = capsys.readouterr()
    assert status == 0, err
    first = (paper["dir"] / "summary.json").read_bytes()
    assert (again / "summary.json").read_bytes() == first
    assert out.encode("utf-8") == first  # --json prints summary.json itself
    assert "NaN" not in out and "Infinity" not in out
    assert list(json.loads(out)) == list(paper["summary"])  # the summary's own order


# --------------------------------------------------------------------------- the directory


@pytest.mark.slow
def test_non_empty_directory_needs_force(small: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = small / "out"
    target.mkdir()
    (target / "notes.txt").write_text("mine\n", encoding="utf-8")
    status = main(["study", "small.toml", "-o", "out"])
    out, err = capsys.readouterr()
    assert status == 2 and out == ""
    assert err == "ehsd: error: -o out: directory is not empty; use --force to replace it\n"
    assert sorted(p.name for p in target.iterdir()) == ["notes.txt"]
    assert leftovers(small) == []

    status = main(["study", "small.toml", "-o", "out", "--force", "--quiet"])
    out, err = capsys.readouterr()
    assert (status, out, err) == (0, "", "")
    assert sorted(p.name for p in target.iterdir()) == [
        ".ehsd-output",
        "data",
        "figures",
        "report.html",
        "summary.json",
    ]
    assert leftovers(small) == []
    summary = json.loads((target / "summary.json").read_text(encoding="utf-8"))
    assert summary["map"]["k"] == [1.0, 6.0, 12]


@pytest.mark.slow
def test_empty_or_missing_directory_needs_no_force(
    small: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (small / "empty").mkdir()
    assert main(["study", "small.toml", "-o", "empty", "--quiet"]) == 0
    assert (small / "empty" / "report.html").is_file()
    assert main(["study", "small.toml", "-o", "missing/deeper"]) == 2
    _, err = capsys.readouterr()
    assert err.startswith("ehsd: error: -o missing/deeper:") and "does not exist" in err
    (small / "file").write_text("x", encoding="utf-8")
    assert main(["study", "small.toml", "-o", "file", "--force"]) == 2
    assert "is a file" in capsys.readouterr().err
    assert leftovers(small) == []


def test_current_directory_is_never_replaced(
    small: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["study", "small.toml", "-o", ".", "--force"]) == 2
    assert "current directory" in capsys.readouterr().err
    assert (small / "small.toml").is_file()


def _old_study(small: Path) -> tuple[Path, dict[str, bytes]]:
    target = small / "out"
    target.mkdir()
    (target / "report.html").write_text("old report\n", encoding="utf-8")
    (target / "figures").mkdir()
    (target / "figures" / "old.png").write_bytes(b"old")
    return target, {
        str(p.relative_to(target)): p.read_bytes() for p in target.rglob("*") if p.is_file()
    }


def _content(target: Path) -> dict[str, bytes]:
    return {str(p.relative_to(target)): p.read_bytes() for p in target.rglob("*") if p.is_file()}


@pytest.mark.slow
def test_failure_midway_leaves_the_old_directory(
    small: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    target, before = _old_study(small)
    real = _figures.render_formats
    calls: list[int] = []

    def fail_on_the_third(*args: Any, **kwargs: Any) -> dict[str, bytes]:
        calls.append(1)
        if len(calls) == 3:
            raise RuntimeError("disk on fire")
        return real(*args, **kwargs)

    monkeypatch.setattr(_figures, "render_formats", fail_on_the_third)
    status = main(["study", "small.toml", "-o", "out", "--force"])
    out, err = capsys.readouterr()
    assert status == 1 and out == ""
    assert err == "ehsd: internal error: RuntimeError: disk on fire\n"
    assert len(calls) == 3
    assert _content(target) == before
    assert leftovers(small) == []


@pytest.mark.slow
@pytest.mark.parametrize("exchange", ["fails", "unsupported"])
def test_swap_failure_or_fallback(
    small: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    exchange: str,
) -> None:
    target, before = _old_study(small)

    def refuse(a: Path, b: Path) -> bool:
        if exchange == "fails":
            raise PermissionError(13, "Permission denied")
        return False  # no atomic exchange here: rename aside, then move in

    monkeypatch.setattr(_io, "_exchange", refuse)
    status = main(["study", "small.toml", "-o", "out", "--force", "--quiet"])
    out, err = capsys.readouterr()
    if exchange == "fails":
        assert status == 2
        assert err == "ehsd: error: -o out: cannot put the study in place (Permission denied)\n"
        assert _content(target) == before
    else:
        assert (status, out, err) == (0, "", "")
        assert (target / "summary.json").is_file() and not (target / "figures/old.png").exists()
    assert leftovers(small) == []


BAD_STUDY = {
    "empty-family": "[study]\nk_family = []\n",
    "reversed-range": '[study]\nmap_T = ["0.6 s", "0 s", 50]\n',
    "grid-too-large": "[study]\nmap_k = [1, 6, 5000]\nmap_T = [0, 0.6, 5000]\n",
}


@pytest.mark.parametrize("name", list(BAD_STUDY))
def test_bad_study_section_is_one_error_line(
    small: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    (small / "bad.toml").write_text(BAD_STUDY[name], encoding="utf-8")
    status = main(["study", "bad.toml", "-o", "out"])
    out, err = capsys.readouterr()
    assert status == 2 and out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("ehsd: error: bad.toml: study.")
    assert not (small / "out").exists() and leftovers(small) == []


# --------------------------------------------------------------------------- other cases


def _small_result(link: ehsd.Link, **settings: Any) -> ehsd.StudyResult:
    options: dict[str, Any] = {
        "k_family": (1.0, 3.0, 6.0),
        "T_family": (0.01, 0.04, 0.1),
        "t_in_points": 9,
        "map_k": (1.0, 6.0, 10),
        "map_T": (0.0, 0.2, 10),
        "samples": 301,
        **settings,
    }
    return ehsd.run_study(ehsd.preset("paper"), link, settings=ehsd.StudySettings(**options))


def test_conclusions_follow_the_numbers() -> None:
    # a family range below the limit: stable throughout, said so
    r = _small_result(ehsd.RealPD(k=6, T=0.04))
    c = _report.conclusions(r)
    assert "which is stable throughout" in c.T_family[0]
    assert "0.01…0.1 s" in c.T_family[0]
    # a slower design without overshoot: "slower", and no machining complaint
    r = _small_result(ehsd.RealPD(k=0.5, T=0.0))
    first = _report.conclusions(r).baseline[0]
    assert "times slower than the uncorrected drive" in first
    assert "does not overshoot" in first and "forbids" not in first


@pytest.mark.slow
def test_unstable_design_is_reported_not_failed(tmp_path: Path) -> None:
    r = _small_result(ehsd.RealPD(k=6, T=0.3))
    assert not bool(r.corrected.stable)
    c = _report.conclusions(r)
    assert c.baseline[0].startswith("The real PD link k = 6, T = 0.3 s makes the drive unstable")
    assert "Report:" in _report.summary_paragraph(r, tmp_path / "x" / "report.html")
    target = _report.write_study(r, tmp_path / "unstable")
    summary = json.loads((target / "summary.json").read_text(encoding="utf-8"))
    assert summary["corrected"]["stable"] is False and summary["speedup"] is None
    assert "makes the drive unstable" in (target / "report.html").read_text(encoding="utf-8")
    text = (target / "data" / "step_baseline_corrected.csv").read_text(encoding="utf-8")
    assert text.splitlines()[1].endswith(",")  # no corrected transient: empty cells


def test_metrics_csv_cells() -> None:
    q = ehsd.step_quality(ehsd.preset("paper"), ehsd.RealPD(k=1.0, T=np.array([0.0, 0.4])))
    text, rows = _report.metrics_csv({"T": ([0.0, 0.4], "s")}, q)
    assert rows == 2
    stable, unstable = (line.split(",") for line in text.splitlines()[1:])
    assert stable[:3] == ["0.0", "true", "monotonic"]
    assert stable[ehsd.METRICS.index("velocity_reversals") + 1] == "0"
    assert stable[ehsd.METRICS.index("peak_time") + 1] == ""  # no overshoot: never attained
    assert unstable[:3] == ["0.4", "false", "unstable"]
    assert unstable[3:] == [""] * (len(ehsd.METRICS) - 2)  # no figures, no reversal count


def test_report_reads_right(paper: dict[str, Any]) -> None:
    """What a reader stumbled on: no internal names in the definitions, no empty header
    row, the link placed after the electronic block (Fig. 3), no "listed below" for a
    table above the sentence."""
    page = (paper["dir"] / "report.html").read_text(encoding="utf-8")
    assert "<th></th>" not in page
    assert "follows the electronic block" in page and "precede" not in page
    assert "listed below" not in page
    definitions = page[page.index('id="definitions"') : page.index('id="run"')]
    for leak in (":data:", ":func:", ":attr:", "MAX_INTERVALS", "max_span", "limit_rtol"):
        assert leak not in definitions, leak
    assert "1/√2" in definitions  # the bandwidth's one definition


def test_definitions_name_no_internals() -> None:
    """Every figure's definition is written for a reader: no Sphinx roles, no names of
    constants or keyword arguments of the code."""
    for m in METRIC.values():
        for leak in (":data:", ":func:", ":attr:", "MAX_INTERVALS", "max_span", "_rtol"):
            assert leak not in m.definition, (m.name, leak)


def test_slower_is_said_so() -> None:
    """ "0.617 times faster" is "1.62 times slower"."""
    from ehsd.report.text import times_text

    assert times_text(0.617, "the drive") == "1.62 times slower than the drive"
    assert times_text(9.84, "the drive") == "9.84 times faster than the drive"
    assert times_text(1.001, "the drive") == "about as fast as the drive"


@pytest.mark.parametrize(
    ("link", "said"),
    [
        (ehsd.PID(k_p=5.3, k_i=0.0, k_d=3e-9, T_f=1e-4), "it is the proportional link k_p"),
        (ehsd.PID(k_p=5.3, k_i=2.0, k_d=3e-9, T_f=1e-4), "it is a PI link"),
        (ehsd.VelocityFeedback(k_v=2.5e-6, k=5.0), "tuned to zero (k_v = 2.5e-06 V·s/m ≈ 0)"),
        (ehsd.AccelerationFeedback(k_a=1e-12, T_a=0.01, k=2.0), "tuned to zero"),
        (ehsd.LeadLag(k=5.0, T_1=1e-6, T_2=0.004), "the pure lag k/(T_2·s + 1)"),
    ],
)
def test_effectively_zero_gains_are_reported_as_zero(link: ehsd.Link, said: str) -> None:
    """A tuned time scale below 1 % of the drive's smallest time constant (k_d/k_p,
    k_v/k_fb, √(k_a/k_fb), T_1) is zero in effect, and the remark says so."""
    remark = link.tuned_remark(ehsd.preset("paper"))
    assert remark is not None and said in remark, remark


@pytest.mark.parametrize(
    "link",
    [
        ehsd.PID(k_p=5.3, k_i=0.0, k_d=0.049, T_f=1e-4),
        ehsd.VelocityFeedback(k_v=1.06, k=6.0),
        ehsd.LeadLag(k=5.9, T_1=0.011, T_2=0.0043),
    ],
)
def test_working_gains_get_no_zero_remark(link: ehsd.Link) -> None:
    remark = link.tuned_remark(ehsd.preset("paper")) or ""
    assert "derivative gain is tuned" not in remark and "tuned to zero (" not in remark
    assert "T_1 → 0" not in remark


def test_choice_report_writes_units() -> None:
    """The ranking and the recommendation give every parameter its unit, as a reader
    writes it (V·s/m, not V*s/m)."""
    from ehsd.report.tuning import choice_html

    choice = ehsd.choose(ehsd.preset("paper"), kinds=("none", "velocity-fb", "lead-lag"))
    page = choice_html(choice, b"")
    assert "V*s" not in page and "^2" not in page
    assert "V·s/m" in page
    assert re.search(r"T_1 = [0-9.e−-]+ s", page), page[:2000]
