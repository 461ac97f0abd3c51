"""``ehsd serve``'s API (issue 12): the numbers equal the library's and the command line's,
bad input gets a 4xx with one line, the work is bounded, the page is served with a strict
Content-Security-Policy and nothing from outside.
"""

from __future__ import annotations

import json
import math
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import run
from conftest_serve import free_port, request, running

import ehsd
from ehsd.config.document import load_config
from ehsd.serve.api import MAX_BODY, Session

DRIVE = ehsd.preset("paper")
DESIGN = {"link": {"type": "real-pd", "k": 6.0, "T": 0.04, "T_in": 0.0}}


@pytest.fixture(scope="module")
def base() -> Iterator[str]:
    with running() as url:
        yield url


def test_setup_names_the_drive_and_every_kind(base: str) -> None:
    status, headers, setup = request(base, "/api/setup")
    assert status == 200
    assert setup["link"] == {"type": "real-pd", "k": 6.0, "T": 0.04, "T_in": 0.0}
    assert setup["drive"]["k_eb"]["value"] == 1.754 and setup["drive"]["k_eb"]["unit"] == "A/V"
    assert set(setup["kinds"]) == set(ehsd.LINK_TYPES)
    assert setup["kinds"]["real-pd"]["parameters"]["T"]["unit"] == "s"
    assert "default-src 'self'" in headers["content-security-policy"]


def test_a_design_is_the_librarys_and_the_command_lines(
    base: str, capsys: pytest.CaptureFixture[str]
) -> None:
    status, _, answer = request(base, "/api/design", DESIGN)
    assert status == 200, answer
    q = ehsd.step_quality(DRIVE, ehsd.RealPD(k=6.0, T=0.04))
    assert answer["figures"]["settling_time"] == pytest.approx(float(q.settling_time), rel=1e-12)
    _, out, _ = run(capsys, "simulate", "--json")
    assert answer["figures"]["settling_time"] == json.loads(out)["settling_time"]
    # overshoot 1.12 % and 6 reversals break machining's defaults: both marked
    assert answer["checks"] == {"max_overshoot": False, "max_reversals": False}
    assert answer["feasible"] is False
    assert len(answer["response"]["t"]) == len(answer["response"]["y"])
    assert answer["margins"]["phase_margin_deg"] == pytest.approx(
        float(ehsd.margins(DRIVE, ehsd.RealPD(k=6.0, T=0.04)).phase_margin_deg), rel=1e-9
    )
    assert answer["costs"]["noise_gain"] is None  # an ideal PD: unbounded (JSON null)
    status, _, ok = request(
        base,
        "/api/design",
        {"link": {"type": "real-pd", "k": 5.068, "T": 0.04758, "T_in": 1.17e-4}},
    )
    assert status == 200 and ok["checks"]["max_overshoot"] and ok["costs"]["noise_gain"] > 100


def test_an_unstable_design_is_a_result(base: str) -> None:
    status, _, answer = request(
        base, "/api/design", {"link": {"type": "real-pd", "k": 6, "T": 0.5}}
    )
    assert status == 200
    assert answer["figures"]["stable"] is False and answer["feasible"] is False
    assert answer["checks"] == {"max_overshoot": False, "max_reversals": False}
    assert any(re_ > 0 for re_, _ in answer["poles"])


@pytest.mark.parametrize(
    ("body", "status", "needle"),
    [
        ({"link": {"type": "pd"}}, 400, "link.type = 'pd': expected one of"),
        ({"link": {"type": "real-pd", "k": "6 V"}}, 400, "link.k = '6 V': expected a number"),
        ({"link": {"type": "real-pd", "k": -1}}, 400, "link.k = -1.0: expected a number >= 0"),
        ({"drive": {"T_cw": 1e9}}, 400, "drive.T_cw = 1000000000.0: expected a value from"),
        ({"drive": {"T_cv": 0.01}}, 400, "drive.T_cv: unknown drive parameter"),
        ({"step": 0}, 400, "step = 0: expected a voltage != 0"),
        ({"band": 2}, 400, "band = 2: expected a finite number in"),
        ({"nonlinear": True}, 400, "the configuration has no physical drive"),
        ({"constraints": {"max_wiggles": 1}}, 400, "constraints.max_wiggles: unknown"),
        ({"shape": "round"}, 400, "shape: unknown key"),
        ({"link": {"type": "bypass-leakage", "C_b": 1.0}}, 400, "link.C_b = 1.0: expected"),
        ([1, 2], 400, "body: expected an object"),
    ],
)
def test_bad_input_gets_a_4xx_with_one_line(
    base: str, body: object, status: int, needle: str
) -> None:
    got, _, answer = request(base, "/api/design", body)
    assert got == status, answer
    assert needle in answer["error"] and "\n" not in answer["error"], answer


def test_bad_bodies_and_paths(base: str) -> None:
    for raw, needle in (
        (b'{"step": NaN}', "NaN is not a number JSON allows"),
        (b'{"step": Infinity}', "Infinity is not a number"),
        (b"{not json", "body: not JSON"),
        (b"[" * 100_000 + b"]" * 100_000, "expected at most"),
    ):
        status, _, answer = request(base, "/api/design", raw=raw)
        assert status in (400, 413) and needle in answer["error"], answer
    status, _, answer = request(base, "/api/design", raw=b" " * (MAX_BODY + 1))
    assert status == 413
    status, _, answer = request(base, "/api/map", {"map_k": [0, 8, 200], "map_T": [0, 1, 200]})
    assert status == 400 and "expected at most 10000" in answer["error"]
    status, _, answer = request(base, "/api/map", {"map_k": [0, 8, 1e9]})
    assert status == 400 and "map_k" in answer["error"]
    status, _, answer = request(base, "/api/choose", {"kinds": ["real-pd", "magic"]})
    assert status == 400 and "kinds = " in answer["error"]
    assert request(base, "/nowhere")[0] == 404
    assert request(base, "/static/../../etc/passwd")[0] == 404
    assert request(base, "/api/design", method="GET")[0] == 405


def test_the_map_is_the_librarys_and_cached(base: str) -> None:
    body = {"map_k": [1.0, 6.0, 6], "map_T": [0.0, 0.2, 5]}
    status, _, first = request(base, "/api/map", body)
    assert status == 200 and first["cached"] is False
    grid = ehsd.RealPD(k=[[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]], T=[[0.0], [0.05], [0.1], [0.15], [0.2]])
    q = ehsd.step_quality(DRIVE, grid)
    codes = [[ehsd.CHARACTERS.index(c) for c in row] for row in q.character]
    assert first["character"] == codes
    limit = ehsd.stability_limit(DRIVE, "real-pd", "T", {"k": first["k"], "T_in": 0.0}, stop=0.2)
    got = [math.inf if v is None else v for v in first["boundary"]]
    assert got == pytest.approx([float(v) for v in limit.limit], rel=1e-9)
    status, _, again = request(base, "/api/map", body)
    assert again["cached"] is True and again["character"] == codes


@pytest.mark.slow
def test_tune_is_ehsd_tune(base: str) -> None:
    body = {"link": {"type": "real-pd", "k": 2.0, "T": 0.01, "T_in": 1.17e-4}}
    status, _, answer = request(base, "/api/tune", body)
    assert status == 200, answer
    direct = ehsd.tune(DRIVE, "real-pd", fixed={"T_in": 1.17e-4})
    assert answer["link"] == pytest.approx(direct.link.describe() | {"type": "real-pd"})  # type: ignore[operator]
    assert answer["feasible"] is True


def test_export_reloads_to_the_same_design(base: str, tmp_path: Path) -> None:
    body = {
        "link": {"type": "lead-lag", "k": 5.7, "T_1": 0.011, "T_2": 0.0046},
        "drive": {"T_cw": 0.012},
        "step": 10.0,
        "constraints": {"max_overshoot": 1.0},
    }
    status, _, files = request(base, "/api/export", body)
    assert status == 200, files
    path = tmp_path / "design.toml"
    path.write_text(files["toml"], encoding="utf-8")
    cfg = load_config(path)
    assert cfg.link.describe() == {"type": "lead-lag", "k": 5.7, "T_1": 0.011, "T_2": 0.0046}
    assert cfg.drive.T_cw == 0.012 and cfg.step == 10.0
    assert cfg.raw["tune"]["max_overshoot"] == 1.0
    figures = json.loads(files["json"])
    q = ehsd.step_quality(cfg.drive, cfg.link, step=10.0)
    assert figures["figures"]["settling_time"] == pytest.approx(float(q.settling_time), rel=1e-12)
    assert files["csv"].splitlines()[0] == "t [s],y [m],y_uncorrected [m]"


def test_the_page_is_served_whole_with_a_strict_policy(base: str) -> None:
    status, headers, page = request(base, "/")
    assert status == 200 and isinstance(page, str)
    csp = headers["content-security-policy"]
    directives = dict(d.strip().split(" ", 1) for d in csp.split(";"))
    assert directives["script-src"] == "'self'" and directives["default-src"] == "'self'"
    # the one relaxation: inline styles, which plotly.js injects at run time (app.CSP)
    assert [d for d, v in directives.items() if "unsafe" in v] == ["style-src"]
    assert headers["x-content-type-options"] == "nosniff"
    # no inline script or style, nothing from outside
    assert not re.search(r"<script(?![^>]*\bsrc=)[^>]*>", page)
    assert " style=" not in page and " on" + "click=" not in page
    assert "http://" not in page and "https://" not in page
    for src in re.findall(r'(?:src|href)="([^"]+)"', page):
        if src == "data:,":  # the empty favicon: no request at all
            continue
        assert src.startswith("/"), src
        assert request(base, src)[0] == 200, src
    status, headers, js = request(base, "/static/plotly.min.js")
    assert status == 200 and len(js) > 1_000_000 and "javascript" in headers["content-type"]


def test_a_newer_request_of_the_same_page_supersedes_a_waiting_one() -> None:
    session = Session(ehsd.Config())
    first = session.ticket("page-1")
    other = session.ticket("page-2")
    second = session.ticket("page-1")
    assert session.superseded("page-1", first) and not session.superseded("page-1", second)
    assert not session.superseded("page-2", other)
    assert not session.superseded(None, session.ticket(None))  # no page: never


def test_requests_race_without_failing(base: str) -> None:
    # concurrent requests of different pages all get their answer; of one page, the
    # waiting older ones may be superseded (409), the newest never
    results: list[int] = []

    def client(name: str, k: float) -> None:
        body = {"link": {"type": "real-pd", "k": k, "T": 0.04, "T_in": 1.17e-4}}
        results.append(request(base, "/api/design", body, headers={"X-Ehsd-Client": name})[0])

    threads = [threading.Thread(target=client, args=(f"p{i}", 1.0 + i / 4)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == [200] * 8


@pytest.mark.slow
def test_the_command_serves_warns_and_stops_cleanly_on_ctrl_c() -> None:
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "ehsd", "serve", "--port", str(port), "--host", "0.0.0.0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline() if proc.stdout else ""
        assert f":{port}/" in line, line
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                if request(f"http://127.0.0.1:{port}", "/api/setup")[0] == 200:
                    break
            except OSError:
                time.sleep(0.1)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    # uvicorn shuts down gracefully, then the signal ends ehsd as any command: 130
    assert proc.returncode == 130, err
    assert "warning: listening on 0.0.0.0" in err and "Traceback" not in err
    assert err.strip().endswith("ehsd: interrupted")
    with socket.socket() as s:  # the port is free again (no listener; TIME_WAIT aside)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", port))


def test_a_port_in_use_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        status, _, err = run(capsys, "serve", "--port", str(port))
    assert status == 2 and f"--port {port} on 127.0.0.1: cannot listen" in err


def test_a_physical_drive_is_its_physical_values() -> None:
    from ehsd.model.physical import derive

    root = Path(__file__).resolve().parents[1]
    cfg = load_config(root / "examples" / "paper-physical.toml")
    assert cfg.physical is not None
    with running(cfg) as url:
        status, _, setup = request(url, "/api/setup")
        assert setup["physical"] is True and setup["physical_parameters"]["m"]["unit"] == "kg"
        body = {"physical": {"m": 1380.0}, "link": {"type": "real-pd", "k": 6, "T": 0.04}}
        status, _, answer = request(url, "/api/design", body)
        assert status == 200, answer
        q = ehsd.step_quality(derive(cfg.physical.replace(m=1380.0)).drive, cfg.link)
        assert answer["figures"]["settling_time"] == pytest.approx(float(q.settling_time))
        for bad, needle in (
            ({"physical": {"m": 1.0}, "drive": {"T_cw": 0.01}}, "drive: derived from the physical"),
            ({"physical": {"mass": 1.0}}, "physical.mass: unknown physical parameter"),
            ({"physical": {"m": -1.0}}, "physical.m = -1.0"),
        ):
            status, _, answer = request(url, "/api/design", bad)
            assert status == 400 and needle in answer["error"], answer
    with running() as url:
        status, _, answer = request(url, "/api/design", {"physical": {"m": 1.0}})
        assert status == 400 and "no physical drive" in answer["error"]


def _listening(port: int) -> list[str]:
    """The local addresses of the TCP sockets listening on ``port`` (Linux: /proc/net)."""
    found = []
    for table, family in (("/proc/net/tcp", socket.AF_INET), ("/proc/net/tcp6", socket.AF_INET6)):
        path = Path(table)
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.split(":")
            if state != "0A" or int(hex_port, 16) != port:  # 0A: LISTEN
                continue
            raw = bytes.fromhex(address)
            # the kernel writes each 32-bit word in host order (little-endian here)
            raw = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
            found.append(socket.inet_ntop(family, raw))
    return found


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads the sockets of /proc/net")
def test_a_plain_serve_listens_on_this_machine_only_without_a_warning() -> None:
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "ehsd", "serve", "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline() if proc.stdout else ""
        assert line.startswith(f"ehsd serve: http://127.0.0.1:{port}/"), line
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not _listening(port):
            time.sleep(0.1)
        # bound to the loopback address only: no other interface, no IPv6 wildcard
        assert _listening(port) == ["127.0.0.1"]
        assert request(f"http://127.0.0.1:{port}", "/api/setup")[0] == 200
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert "warning" not in err.lower() and "Traceback" not in err, err
    assert err.strip() == "ehsd: interrupted"


def test_quantities_are_shown_in_the_files_units_and_read_with_units() -> None:
    root = Path(__file__).resolve().parents[1]
    cfg = load_config(root / "examples" / "paper-physical.toml")
    with running(cfg) as url:
        _, _, setup = request(url, "/api/setup")
        shown = setup["units"]["physical"]
        # the file's units (p_s = "16 MPa", V_dA = "0.2 L"), else an engineering one
        assert shown["p_s"] == {"unit": "MPa", "factor": 1e6}
        assert shown["V_dA"] == {"unit": "L", "factor": 1e-3}
        assert shown["p_atm"]["unit"] == "MPa"
        assert shown["Q_N"]["unit"] == "L/min"
        assert shown["Q_N"]["factor"] == pytest.approx(1e-3 / 60, rel=1e-14)
        for key, text, si in (
            ("physical.p_s", "21 MPa", 21e6),
            ("physical.p_s", "210 bar", 21e6),
            ("physical.Q_N", "40 L/min", 40e-3 / 60),
            ("physical.V_dA", "200 cm^3", 2e-4),
        ):
            status, _, answer = request(url, "/api/quantity", {"key": key, "value": text})
            assert status == 200 and answer["value"] == pytest.approx(si, rel=1e-14), answer
        status, _, answer = request(url, "/api/quantity", {"key": "physical.p_s", "value": "2 kg"})
        assert status == 400 and answer["key"] == "physical.p_s"
        assert answer["error"].startswith("physical.p_s = '2 kg': expected a quantity in Pa")
        body = {"key": "link.T", "kind": "real-pd", "value": "40 ms"}
        assert request(url, "/api/quantity", body)[2]["value"] == pytest.approx(0.04)


def test_an_error_names_the_field_it_is_about(base: str) -> None:
    for body, key in (
        ({"link": {"type": "real-pd", "k": -3, "T": 0.04}}, "link.k"),
        ({"drive": {"T_c": -1.0}}, "drive.T_c"),
        ({"step": 0}, "step"),
        ({"band": 2.0}, "band"),
    ):
        status, _, answer = request(base, "/api/design", body)
        assert status == 400 and answer["key"] == key, answer
