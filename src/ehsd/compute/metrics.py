"""The table of figures: one record per figure ehsd computes, and nothing else defines one.

Each :class:`Metric` says what a figure is (name, label, symbol, SI unit, definition),
where it comes from (the step response, the frequency domain, a ramp, the study), how a
report writes it (significant digits), which tables show it, whether it can be minimised
and whether it can be a constraint (:class:`Limit`).  The command line's tables, the
robustness check, the constraints of tuning, the histograms, the CSV headers, the report's
definitions and the README's table all iterate over :data:`METRIC`.

Definitions follow MATLAB's ``stepinfo`` and python-control where they define the figure;
ỹ = y/y_ss, so a negative step is measured the same way.  Every figure of the step
response is computed on the exact solution, not on a sample grid (see
:mod:`ehsd.compute.quality`).

Examples
--------
>>> METRIC["settling_time"].unit, METRIC["settling_time"].label
('s', 'settling time')
>>> [m.limit.key for m in METRIC.values() if m.limit is not None]  # doctest: +NORMALIZE_WHITESPACE
['max_overshoot', 'max_reversals', 'max_back_travel', 'max_reverse_speed',
 'min_phase_margin', 'min_gain_margin', 'max_noise_gain']
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

__all__ = [
    "DEFAULT_OBJECTIVE",
    "LIMITS",
    "METRIC",
    "OBJECTIVES",
    "OBJECTIVE_LABELS",
    "Limit",
    "Metric",
    "display_unit",
    "in_view",
]

#: Where a figure comes from (``"cost"``: :mod:`ehsd.compute.costs`, the load, the valve
#: and the gauge's noise).
Source = Literal["step", "frequency", "ramp", "cost", "study"]

#: The tables and panels that show figures: the ``simulate`` table, ``tune``'s table
#: (tuned against uncorrected), the ``sweep`` table, the percentiles of
#: ``check-robust``, the ranking of ``choose``, the study's tables, the histograms.
View = Literal["simulate", "tune", "sweep", "robust", "rank", "study", "histogram"]


def display_unit(unit: str) -> str:
    """A pint unit as printed in tables: ``m*s^2`` → ``m·s²``, ``deg`` → ``°``.

    Examples
    --------
    >>> display_unit("m^2*s"), display_unit("deg"), display_unit("")
    ('m²·s', '°', '')
    """
    if unit == "deg":
        return "°"
    return unit.replace("^3", "³").replace("^2", "²").replace("*", "·")


@dataclass(frozen=True)
class Limit:
    """A figure as a constraint of tuning: a largest or a smallest allowed value.

    Attributes
    ----------
    key
        The constraint's name (:class:`ehsd.Constraints` field, ``[tune]`` key; the flag
        is ``--`` + the key with dashes: ``--max-overshoot``).
    sense
        ``"max"`` (the figure may not exceed the limit) or ``"min"``.
    default
        The limit when none is given (``None``: not constrained).
    low, high
        The values a limit may take: ``low <= limit < high``.
    integer
        The limit is a whole number.
    suffix
        The unit written after the limit in sentences (``" %"``, ``"°"``, ``" dB"``).
    expected
        What a valid limit is, for error messages (``"a percentage >= 0"``).
    help
        The flag's help text.
    """

    key: str
    sense: Literal["max", "min"]
    default: float | None
    low: float = 0.0
    high: float = math.inf
    integer: bool = False
    suffix: str = ""
    expected: str = "a number >= 0"
    help: str = ""

    def check(self, value: float | None) -> float | int | None:
        """``value`` as a limit (a whole number where :attr:`integer`), or an error.

        Raises
        ------
        ehsd.ParameterError
            Keyed by :attr:`key`, if the value is outside ``[low, high)`` or not whole.
        """
        from ehsd.errors import ParameterError

        if value is None:
            return None
        bad = isinstance(value, bool) or not isinstance(value, (int, float))
        if not bad:
            v = float(value)
            bad = not (math.isfinite(v) and self.low <= v < self.high)
            bad = bad or (self.integer and v != int(v))
        if bad:
            raise ParameterError(self.key, value, self.expected)
        return int(value) if self.integer else float(value)

    def text(self, value: float) -> str:
        """The limit as written in a sentence: ``2 %``, ``3``, ``60°``, ``1 µm``."""
        if self.integer:
            return f"{int(value)}"
        unit = self.suffix.strip()
        if unit in ("m", "m/s") and value != 0.0:
            # a length or a speed with the SI prefix that puts it in [1, 1000)
            scale, prefix = next(
                ((f, p) for f, p in ((1.0, ""), (1e-3, "m"), (1e-6, "µ")) if abs(value) >= f),
                (1e-9, "n"),
            )
            return f"{value / scale:.4g} {prefix}{unit}"
        return f"{value:g}{self.suffix}"

    @property
    def flag(self) -> str:
        """The command-line flag (``--max-overshoot``)."""
        return "--" + self.key.replace("_", "-")

    @property
    def sign(self) -> str:
        """``≤`` for a largest, ``≥`` for a smallest allowed value."""
        return "≤" if self.sense == "max" else "≥"

    @property
    def broken(self) -> str:
        """``>`` for a largest, ``<`` for a smallest allowed value: how a figure breaks it."""
        return ">" if self.sense == "max" else "<"


@dataclass(frozen=True)
class Metric:
    """One figure: what it is, where it comes from, how it is shown, what it can be.

    Attributes
    ----------
    name
        Its name in results, JSON and CSV (``"settling_time"``).
    label
        What it is, as a noun phrase (``"settling time"``).
    unit
        SI unit as pint writes it (``"m*s^2"``; ``""``: none).
    symbol
        Its symbol in LaTeX (``"t_s"``), for axis labels.
    definition
        One paragraph, plain text; ````name```` for identifiers.
    source
        Where it comes from.
    qualifier
        Said after the label in tables (``"10 → 90 %"``; ``{band}`` is the settling band
        in percent).
    digits
        Significant digits in reports.
    kind
        ``"float"``, ``"count"`` (a whole number), ``"bool"`` or ``"name"``.
    views
        The tables that show it (:data:`View`).
    limit
        The figure as a constraint, or None.
    objective
        The tuner can minimise it.
    """

    name: str
    label: str
    unit: str
    symbol: str
    definition: str
    source: Source
    qualifier: str = ""
    digits: int = 4
    kind: Literal["float", "count", "bool", "name"] = "float"
    views: frozenset[View] = field(default_factory=frozenset)
    limit: Limit | None = None
    objective: bool = False

    @property
    def display_unit(self) -> str:
        """The unit as printed in tables (``m·s²``)."""
        return display_unit(self.unit)

    def heading(self, band: float = 0.02) -> str:
        """The label with its qualifier, as a table row: ``settling time (±2 %)``."""
        if not self.qualifier:
            return self.label
        return f"{self.label} ({self.qualifier.format(band=f'{100 * band:g}')})"


_ALL: frozenset[View] = frozenset(
    ("simulate", "tune", "sweep", "robust", "rank", "study", "histogram")
)


def _views(*names: View) -> frozenset[View]:
    return frozenset(names)


_METRICS = (
    # ------------------------------------------------------------------ step response
    Metric(
        "stable",
        "stable",
        "",
        "",
        "All closed-loop poles in the open left half-plane (Routh–Hurwitz on the "
        "characteristic polynomial). An unstable design gets its poles and no other figures "
        "(NaN in arrays, ``null`` in JSON).",
        "step",
        kind="bool",
    ),
    Metric(
        "character",
        "character",
        "",
        "",
        "``monotonic`` (0 velocity reversals), ``aperiodic`` (1), ``oscillatory`` (≥ 2), "
        "``unstable``; ``unresolved``: stable, but a mode is so slow next to the fastest that "
        "the exact grid would exceed 2²² intervals (e.g. a PID with k_i → 0): steady state "
        "only, no figures.",
        "step",
        kind="name",
        views=_views("simulate", "tune", "sweep", "study"),
    ),
    Metric(
        "steady_state",
        "steady state",
        "m",
        r"\Delta y_{ss}",
        "y_ss = −C A⁻¹ B ΔU, analytic.",
        "step",
        qualifier="Δy_ss",
        views=_views("simulate"),
    ),
    Metric(
        "rise_time",
        "rise time",
        "s",
        "t_r",
        "From the first reach of 10 % to the first reach of 90 % of y_ss.",
        "step",
        qualifier="10 → 90 %",
        views=_ALL,
        objective=True,
    ),
    Metric(
        "settling_time",
        "settling time",
        "s",
        "t_s",
        "The last exit from the band |y − y_ss| ≤ band·|y_ss| (2 % by default; 5 % is "
        "common in the Russian literature).",
        "step",
        qualifier="±{band} %",
        views=_ALL,
        objective=True,
    ),
    Metric(
        "overshoot_percent",
        "overshoot",
        "%",
        r"\sigma",
        "100·max(0, max ỹ − 1): how far the piston passes the target.",
        "step",
        digits=3,
        views=_ALL,
        limit=Limit(
            "max_overshoot",
            "max",
            0.0,
            suffix=" %",
            expected="a percentage >= 0",
            help="Largest overshoot allowed [%] (default 0: none, as machining asks).",
        ),
    ),
    Metric(
        "undershoot_percent",
        "undershoot",
        "%",
        "",
        "100·max(0, −min ỹ): motion against the step before it advances.",
        "step",
        digits=3,
        views=_views("simulate", "tune", "robust", "histogram"),
    ),
    Metric(
        "peak",
        "peak",
        "m",
        "y_{max}",
        "The largest displacement in the step's direction. Without overshoot the supremum "
        "y_ss is approached but never attained: ``peak`` = y_ss and ``peak_time`` = "
        "``null`` (MATLAB's ``stepinfo`` reports a grid artefact there).",
        "step",
        views=_views("simulate"),
    ),
    Metric(
        "peak_time",
        "peak time",
        "s",
        "t_{max}",
        "When the peak occurs; ``null`` without overshoot.",
        "step",
        views=_views("simulate"),
    ),
    Metric(
        "velocity_reversals",
        "velocity reversals",
        "",
        "n_{rev}",
        "Turning points of the piston, counted with the hysteresis ``reversal_tol``, a "
        "length (default 1 µm, the positioning class of a machine-tool feed drive) or a "
        "fraction of |y_ss| ('0.1 %'): a turning point counts when the piston, after it, "
        "moves back by more than the tolerance before it turns again; the limit y_ss closes "
        "the count. Smaller wiggles are not reversals: 0 reversals means a back travel of "
        "at most the tolerance.",
        "step",
        kind="count",
        views=_ALL,
        limit=Limit(
            "max_reversals",
            "max",
            0,
            integer=True,
            expected="a whole number >= 0",
            help="Largest number of velocity reversals allowed (default 0: monotonic).",
        ),
    ),
    Metric(
        "max_back_travel",
        "back travel",
        "m",
        r"\Delta y_{back}",
        "The largest retreat of the piston, max over t₁ ≤ t₂ of (y(t₁) − y(t₂))·sign(y_ss), "
        "from the rest position at t = 0 to the limit y_ss; exact (the extrema of the exact "
        "solution, which is followed until no wiggle above 1e-10·|y_ss| can follow). It "
        "includes the return from an overshoot; 0 for a monotonic approach.",
        "step",
        views=_views("simulate", "tune", "sweep", "robust", "rank", "study", "histogram"),
        limit=Limit(
            "max_back_travel",
            "max",
            None,
            suffix=" m",
            expected="a length >= 0, e.g. '1 um'",
            help="Largest back travel of the piston allowed [m] ('1 um'; default: none).",
        ),
    ),
    Metric(
        "max_reverse_speed",
        "reverse speed",
        "m/s",
        r"v_{back}",
        "The largest speed of the piston against the step's direction, "
        "max(0, −min v·sign(y_ss)); exact (the minima of the exact velocity).",
        "step",
        views=_views("simulate", "tune", "robust", "study", "histogram"),
        limit=Limit(
            "max_reverse_speed",
            "max",
            None,
            suffix=" m/s",
            expected="a speed >= 0, e.g. '0.1 mm/s'",
            help="Largest speed against the step allowed [m/s] ('0.1 mm/s'; default: none).",
        ),
    ),
    Metric(
        "itae",
        "ITAE",
        "m*s^2",
        "",
        "∫₀^∞ t·|y − y_ss| dt, exact between the zeros of the error (closed-form antiderivative).",
        "step",
        digits=3,
        views=_views("simulate", "tune", "robust", "rank", "study", "histogram"),
        objective=True,
    ),
    Metric(
        "ise",
        "ISE",
        "m^2*s",
        "",
        "∫₀^∞ (y − y_ss)² dt, exact (Åström's algorithm on the error's transfer function).",
        "step",
        digits=3,
        views=_views("simulate", "tune", "robust", "rank"),
    ),
    # ------------------------------------------------------------------ frequency domain
    Metric(
        "phase_margin_deg",
        "phase margin",
        "deg",
        r"\varphi_m",
        "180° + ∠L(jω_gc) at a gain crossover ω_gc (|L| = 1), with the continuous phase "
        "(python-control wraps the same number into [−180°, 180°)); +∞ without one. Of "
        "several crossovers, the one with the smallest |PM|.",
        "frequency",
        digits=3,
        views=_views("rank", "study"),
        limit=Limit(
            "min_phase_margin",
            "min",
            None,
            high=180.0,
            suffix="°",
            expected="degrees in [0, 180)",
            help="Smallest phase margin allowed [deg] ('60', '60 deg'; default: none).",
        ),
    ),
    Metric(
        "gain_crossover",
        "gain crossover",
        "rad/s",
        r"\omega_{gc}",
        "ω_gc, where |L(jω)| = 1.",
        "frequency",
        views=_views("study"),
    ),
    Metric(
        "gain_margin_db",
        "gain margin",
        "dB",
        "GM",
        "−20·log₁₀|L(jω_pc)| at a phase crossover ω_pc (the phase of the open loop is "
        "−180° mod 360°); +∞ without one. Of several crossovers, the one with the smallest "
        "|GM|, as python-control's ``stability_margins``.",
        "frequency",
        digits=3,
        views=_views("rank", "study"),
        limit=Limit(
            "min_gain_margin",
            "min",
            None,
            suffix=" dB",
            expected="decibels >= 0",
            help="Smallest gain margin allowed [dB] ('10', '10 dB'; default: none).",
        ),
    ),
    Metric(
        "phase_crossover",
        "phase crossover",
        "rad/s",
        r"\omega_{pc}",
        "ω_pc, where the phase of the open loop L(jω) is −180° (mod 360°).",
        "frequency",
        views=_views("study"),
    ),
    Metric(
        "bandwidth",
        "closed-loop bandwidth",
        "rad/s",
        r"\omega_b",
        "The first ω where |W(jω)|/|W(0)| has fallen to 1/√2 (the half-power level, "
        "−3.01 dB; python-control's ``bandwidth`` with ``dbdrop`` = −3.0103).",
        "frequency",
        views=_views("study"),
    ),
    # ------------------------------------------------------------------ ramp
    Metric(
        "ramp_following_error",
        "ramp following error",
        "m",
        r"\varepsilon",
        "The steady lag of y behind k_yu·ΔU(t) on a ramp ΔU = rate·t: rate·C A⁻² B; "
        "V/(D_EHSD·k) for a PD link with V = k_yu·rate; ``inf`` without an integrator.",
        "ramp",
        views=_views("rank"),
    ),
    # ------------------------------------------------------------------ costs
    Metric(
        "static_stiffness",
        "static stiffness",
        "N/m",
        "S",
        "S = −ΔF_L/Δy, the load force per displacement it leaves in the steady state (the "
        "loop's DC gain from a load force on the piston); F²·D_EHSD·k/K_ce for a "
        "proportional loop, with K_ce the cylinder's flow-pressure coefficient (all of "
        "ζ_c taken as leakage: a lower bound); ``inf`` with an integrator in the link.",
        "cost",
        digits=3,
        views=_views("rank"),
    ),
    Metric(
        "load_peak_deflection",
        "peak deflection under a load step",
        "m",
        r"\Delta y_{L}",
        "The largest displacement against a step of the load force (1 kN unless "
        "``load_step`` says otherwise), exact at 20001 samples and refined by a parabola.",
        "cost",
        digits=3,
        views=_views("rank"),
    ),
    Metric(
        "load_recovery_time",
        "recovery time after a load step",
        "s",
        "t_{L}",
        "The last time the deflection under the load step is farther than the settling "
        "band (of the peak deflection) from its final value F_L/S.",
        "cost",
        digits=3,
        views=_views("rank"),
    ),
    Metric(
        "valve_peak_current",
        "peak valve current",
        "A",
        "i_{max}",
        "The largest current the valve's amplifier sees on the step of the control voltage "
        "(the linear model: a real valve saturates at its rated current).",
        "cost",
        digits=3,
        views=_views("rank"),
    ),
    Metric(
        "valve_peak_flow",
        "peak valve flow",
        "m^3/s",
        "Q_{max}",
        "The largest flow of the valve on the step of the control voltage (linear model).",
        "cost",
        digits=3,
        views=_views("rank"),
    ),
    Metric(
        "noise_current",
        "noise current",
        "A/m",
        r"i_{n}/n",
        "RMS valve current per RMS noise of the position gauge, for white noise over "
        "0–1 kHz (``noise_bandwidth``): sqrt((1/B)∫₀^B |T_ni(j2πf)|² df).",
        "cost",
        digits=3,
        views=_views("rank"),
    ),
    Metric(
        "noise_gain",
        "noise gain",
        "",
        r"|W_c(j\infty)|",
        "The link's high-frequency gain lim |W_c(jω)|, ω → ∞: the factor by which it passes "
        "the gauge's fast noise to the winding (a real PD: T/T_in; an ideal PD: ``inf``); "
        "its static gain |W_c(0)| where that is larger (a lag k/(Ts + 1): k).",
        "cost",
        digits=3,
        views=_views("rank"),
        limit=Limit(
            "max_noise_gain",
            "max",
            None,
            low=1e-9,
            expected="a gain > 0",
            help="Largest high-frequency gain of the link allowed, |W_c(j∞)| (a real PD: "
            "T/T_in; default: none).",
        ),
    ),
    # ------------------------------------------------------------------ the study
    Metric(
        "speedup",
        "speed-up",
        "",
        "",
        "Settling time of the uncorrected drive (W_c = 1) divided by the settling time with "
        "the configured link; > 1: the link makes the drive faster.",
        "study",
        digits=3,
    ),
    Metric(
        "stability_limit_T",
        "stability limit T*",
        "s",
        "T^*",
        "T* at the T family's k: the loop is stable for T in [0, T*) and unstable just "
        "above; found on the Routh–Hurwitz verdict of the closed-loop characteristic "
        "polynomial by bisection, to a relative precision of 10⁻⁴ (set in [study]).",
        "study",
    ),
    Metric(
        "t_in_threshold",
        "inertia threshold",
        "s",
        "T_{in}^*",
        "The largest inertia T_in of the real PD link up to which the settling time stays "
        "within a tolerance (default 5 %, set in [study]) of the ideal link's (T_in = 0), "
        "found by "
        "bisection in log T_in after the first exit on a log-spaced grid.",
        "study",
    ),
    Metric(
        "t_min",
        "smallest time constant",
        "s",
        "T_{min}",
        "The drive's smallest time constant min(T_cw, T_2a, T_1a, T_c); condition (3) of "
        "the paper asks T_in to be about an order of magnitude smaller.",
        "study",
    ),
    Metric(
        "fastest_monotonic",
        "fastest monotonic design",
        "",
        "",
        "The map's grid point with the shortest settling time among the monotonic designs "
        "without any overshoot.",
        "study",
    ),
    Metric(
        "stability_boundary",
        "stability boundary T*(k)",
        "s",
        "T^*(k)",
        "For each k of the map the first loss of stability as T grows, refined by bisection "
        "(not the grid's resolution).",
        "study",
    ),
)

#: Every figure by name, in output order.
METRIC: Mapping[str, Metric] = MappingProxyType({m.name: m for m in _METRICS})

#: The figures that can be constraints, by the constraint's key.
LIMITS: Mapping[str, Metric] = MappingProxyType(
    {m.limit.key: m for m in _METRICS if m.limit is not None}
)

#: What :func:`ehsd.tune` minimises unless told otherwise.
DEFAULT_OBJECTIVE = "settling_time"

#: What :func:`ehsd.tune` can minimise: the figures that are objectives (the default
#: first), and the complex quality criterion (:class:`ehsd.Criterion`).
OBJECTIVES: tuple[str, ...] = (
    DEFAULT_OBJECTIVE,
    *(m.name for m in _METRICS if m.objective and m.name != DEFAULT_OBJECTIVE),
    "criterion",
)

#: How an objective is named in sentences and tables.
OBJECTIVE_LABELS: Mapping[str, str] = MappingProxyType(
    {**{n: METRIC[n].label for n in OBJECTIVES[:-1]}, "criterion": "complex quality criterion"}
)


def in_view(view: View, source: Source | None = None) -> tuple[Metric, ...]:
    """The figures a table shows, in output order (of one source, if given).

    Examples
    --------
    >>> [m.name for m in in_view("sweep")]  # doctest: +NORMALIZE_WHITESPACE
    ['character', 'rise_time', 'settling_time', 'overshoot_percent', 'velocity_reversals',
     'max_back_travel']
    """
    return tuple(m for m in _METRICS if view in m.views and (source is None or m.source == source))
