"""Fuzzing the command line in-process (issue 9, "Done when"): random and extreme
configuration files and flags fed to :func:`ehsd.cli.main` end with exit status 0, 2 or 3
only, never a traceback, an internal error or a warning on stderr, and an error is one
line.

The documents are TOML text built from the real sections and keys (and wrong ones),
values of every TOML type (huge, tiny, subnormal, infinite and NaN numbers, strings with
units, wrong units, tolerances, arrays, nested tables, deep nesting) and broken syntax.
The commands are the cheap ones (``simulate``, ``tf``, a small ``sweep``), with random
flags.  The "ci" profile draws the same 150 examples on every run.
"""

from __future__ import annotations

import contextlib
import io
import json
import tomllib
import warnings
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import ehsd
from ehsd.cli import main

#: The sections of a configuration and the keys each knows (some wrong ones too).
SECTIONS: dict[str, list[str]] = {
    "drive": ["preset", *ehsd.DRIVE_UNITS, "T_cv"],
    "link": ["type", *sorted({n for c in ehsd.LINK_TYPES.values() for n in c.UNITS}), "kk"],
    "input": ["step", "ramp", "stp"],
    "quality": ["band", "reversal_tol"],
    "study": ["k_family", "T_family", "map_k", "map_T", "samples", "t_in_points"],
    "tolerances": ["T_c", "zeta_c", "k_Qi", "distribution", "F"],
    "criterion": ["settling_time", "overshoot", "min_phase_margin"],
    "tune": ["objective", "seed", "max_overshoot", "T_in"],
    "drv": ["k_eb"],
}

#: Numbers at and beyond the ends of float64 and of the parameters' ranges.
EXTREME_NUMBERS = [
    "0",
    "-0.0",
    "1",
    "-1",
    "5e-324",
    "1e-308",
    "2.2250738585072014e-308",
    "1e-12",
    "1e-6",
    "1e-5",
    "1e6",
    "1e12",
    "1e300",
    "1.7976931348623157e308",
    "inf",
    "-inf",
    "nan",
    "9" * 400,
    "0x7fffffffffffffff",
    "1_000",
]
UNITS = ["", " s", " ms", " us", " ns", " V", " m", " %", " A/V", " mA/V", " cm^2",
         " m^3/(s*A)", " V/m", " deg", " kg", " parsec", " 1/s", " V*s/m"]  # fmt: skip


def _number() -> st.SearchStrategy[str]:
    return st.one_of(
        st.sampled_from(EXTREME_NUMBERS),
        st.floats(allow_nan=False, allow_infinity=False).map(repr),
        st.integers(-(10**30), 10**30).map(str),
    )


def _string() -> st.SearchStrategy[str]:
    quantity = st.tuples(_number(), st.sampled_from(UNITS)).map(lambda p: p[0] + p[1])
    words = st.sampled_from(
        ["paper", "real-pd", "lead-lag", "pid", "none", "lag", "velocity-fb", "uniform",
         "normal", "±20 %", "+-5 %", "abc", "", "settling_time", "criterion"]
    )  # fmt: skip
    return st.one_of(quantity, words, st.text(max_size=20)).map(json.dumps)


def _value(depth: int = 0) -> st.SearchStrategy[str]:
    scalar = st.one_of(_number(), _string(), st.sampled_from(["true", "false"]))
    if depth >= 2:
        return scalar
    return st.one_of(
        scalar,
        st.lists(_value(depth + 1), max_size=4).map(lambda xs: "[" + ", ".join(xs) + "]"),
        st.dictionaries(st.sampled_from(["a", "k", "T"]), _value(depth + 1), max_size=2).map(
            lambda d: "{" + ", ".join(f"{k} = {v}" for k, v in d.items()) + "}"
        ),
    )


@st.composite
def documents(draw: st.DrawFn) -> str:
    """A TOML text: sections with keys and values, sometimes broken or deeply nested."""
    lines: list[str] = []
    for section in draw(st.lists(st.sampled_from(list(SECTIONS)), max_size=4, unique=True)):
        lines.append(f"[{section}]")
        keys = draw(st.lists(st.sampled_from(SECTIONS[section]), max_size=6, unique=True))
        for key in keys:
            lines.append(f"{key} = {draw(_value())}")
    extra = draw(
        st.sampled_from(["", "", "", "[drive", "x = ", "a = " + "[" * 3000 + "]" * 3000,
                         "[link]\ntype = 'real-pd'\nk = 6\nT = '40 ms'\nT_in = '0.1 us'",
                         "k_eb = 1"])
    )  # fmt: skip
    lines.append(extra)
    return "\n".join(lines) + "\n"


#: The shipped examples as {section: {key: TOML text of the value}}.
EXAMPLES = {
    name: {
        section: {key: json.dumps(value) for key, value in table.items()}
        for section, table in tomllib.loads(
            (Path(__file__).resolve().parents[1] / "examples" / f"{name}.toml").read_text("utf-8")
        ).items()
    }
    for name in ("paper", "drive")
}


@st.composite
def mutated_examples(draw: st.DrawFn) -> str:
    """A shipped example with one to three values replaced: deep into the computation."""
    base = {s: dict(t) for s, t in EXAMPLES[draw(st.sampled_from(list(EXAMPLES)))].items()}
    for _ in range(draw(st.integers(1, 3))):
        section = draw(st.sampled_from(list(base)))
        key = draw(st.sampled_from([*base[section], *SECTIONS.get(section, [])]))
        base[section][key] = draw(_value())
    return "".join(
        f"[{section}]\n" + "".join(f"{k} = {v}\n" for k, v in table.items())
        for section, table in base.items()
    )


_FLAG_VALUES = st.one_of(
    _number(), st.tuples(_number(), st.sampled_from(UNITS)).map(lambda p: p[0] + p[1])
)


@st.composite
def command_lines(draw: st.DrawFn) -> list[str]:
    """A cheap command with random flags (the config file is added by the test)."""
    command = draw(st.sampled_from(["simulate", "simulate", "tf", "sweep"]))
    args = [command]
    if command == "sweep":
        for flag in draw(st.lists(st.sampled_from(["--k", "--T", "--T-in"]), min_size=1,
                                  max_size=2, unique=True)):  # fmt: skip
            a, b = draw(_FLAG_VALUES), draw(_FLAG_VALUES)
            n = draw(st.sampled_from(["1", "2", "3", "0", "x", "99999999"]))
            args += [flag, draw(st.sampled_from([f"{a}:{b}:{n}", f"{a},{b}", a]))]
        if draw(st.booleans()):
            args.append("--json")
        return args
    flags = ["--k", "--T", "--T-in", "--step", "--band", "--reversal-tol", "--ramp"]
    if command == "tf":
        flags = ["--k", "--T", "--T-in"]
    for flag in draw(st.lists(st.sampled_from(flags), max_size=3, unique=True)):
        args += [flag, draw(_FLAG_VALUES)]
    args += draw(st.sampled_from([[], ["--json"], ["-q"]]))
    return args


@contextlib.contextmanager
def captured() -> Iterator[tuple[io.StringIO, io.StringIO]]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        yield out, err


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@pytest.mark.slow
@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
# cases the random draw once found: a step and a ramp at the end of float64 (the input
# vector overflowed), and the ramp error of an open loop (its A is singular)
@example(text="\n", args=["simulate", "--step", "1.7976931348623157e308"], with_file=False)
@example(text="\n", args=["simulate", "--ramp", "1e300", "--k", "0"], with_file=False)
@example(text="\n", args=["simulate", "--ramp", "1", "--k", "0", "--T", "0"], with_file=False)
@given(
    text=st.one_of(documents(), mutated_examples()),
    args=command_lines(),
    with_file=st.booleans(),
)
def test_random_configs_and_flags_end_cleanly(
    workdir: Path, text: str, args: list[str], with_file: bool
) -> None:
    path = workdir / "fuzz.toml"
    path.write_text(text, encoding="utf-8")
    argv = [args[0], *([str(path)] if with_file else []), *args[1:]]
    with warnings.catch_warnings(record=True) as caught, captured() as (out, err):
        warnings.simplefilter("always")
        status = main(argv)
    stderr = err.getvalue()
    assert not caught, [str(w.message) for w in caught]
    assert status in (0, 2, 3), (argv, text, stderr)
    assert "Traceback" not in stderr and "internal error" not in stderr, stderr
    assert "Warning" not in stderr, stderr
    if status == 2:
        lines = stderr.splitlines()
        assert lines[-1].startswith("ehsd: error: "), stderr
        assert all(line.startswith("ehsd: note: ") for line in lines[:-1]), stderr
        assert len(lines[-1]) < 400, lines[-1]
        assert out.getvalue() == "", out.getvalue()
