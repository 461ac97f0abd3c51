"""What ``ehsd tune`` and ``ehsd choose`` are asked, as the arguments of the library's calls.

A command gathers its flags as written into :class:`TuneFlags` or :class:`ChooseFlags`;
:func:`check_tune_flags` refuses the combinations that cannot go together before the
configuration is read, and :func:`tune_request` / :func:`choose_request` complete the
flags with the configuration file and the library's defaults (:mod:`ehsd.config.requests`)
into a :class:`TuneRequest` or :class:`ChooseRequest`, whose methods give the keyword
arguments of :func:`ehsd.tune`, :func:`ehsd.pareto`, :func:`ehsd.choose` and their
nonlinear counterparts.  Every mistake is one :class:`~ehsd.errors.ConfigError` line,
in the order the command line has always reported them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from ehsd.compute.metrics import DEFAULT_OBJECTIVE
from ehsd.config import requests
from ehsd.config.document import Config
from ehsd.config.sections import cost_settings, criterion, tolerances, tune_settings
from ehsd.design.constraints import Constraints
from ehsd.design.criterion import Criterion
from ehsd.design.robust import Tolerances
from ehsd.errors import ConfigError
from ehsd.model.links import LINK_TYPES

if TYPE_CHECKING:
    from ehsd.design.sampling import Sampling

__all__ = [
    "ChooseFlags",
    "ChooseRequest",
    "SearchFlags",
    "SearchRequest",
    "TuneFlags",
    "TuneRequest",
    "check_tune_flags",
    "choose_request",
    "tune_request",
]


def _search_fields(
    config: Config, goal: str, constraints: Constraints, weights: Criterion | None, seed: int
) -> dict[str, Any]:
    """The fields of a :class:`SearchRequest` a tuning and a choice fill alike: the
    objective, constraints, criterion (for that objective only), seed and the configured
    step, band and reversal tolerance."""
    return {
        "objective": goal,
        "constraints": constraints,
        "criterion": weights if goal == "criterion" else None,
        "seed": seed,
        "step": {"step": config.step, "band": config.band, "reversal_tol": config.reversal_tol},
    }


def _sampling(config: Config, flags: SearchFlags, refused: str | None) -> Sampling | None:
    """The digital realisation the flags (or ``[link]``) ask for; ``refused``: the flag it
    cannot be combined with, when given."""
    digital = requests.sampling(config, flags.sample_time, flags.discretisation, flags.delay)
    if digital is not None and refused is not None:
        raise ConfigError(f"--sample-time and {refused} cannot be combined")
    return digital


# --------------------------------------------------------------------------- ehsd tune


@dataclass(frozen=True)
class SearchFlags:
    """The flags ``ehsd tune`` and ``ehsd choose`` share, as written (``None``: not given)."""

    objective: str | None = None
    limits: Mapping[str, str | None] = field(default_factory=dict)
    T_in: str | None = None
    seed: int | None = None
    nonlinear: bool = False
    sample_time: str | None = None
    discretisation: str | None = None
    delay: bool | None = None
    scheduler: str | None = None
    workers: int | None = None


@dataclass(frozen=True)
class TuneFlags(SearchFlags):
    """The flags of ``ehsd tune`` as written on the command line (``None``: not given)."""

    link: str | None = None
    k_range: str | None = None
    T_range: str | None = None
    ranges: Sequence[str] = ()
    robust: int | None = None
    quantile: float = 1.0
    fraction: float = 1.0
    pareto: bool = False
    levels: str | None = None
    output: str | None = None
    force: bool = False


@dataclass(frozen=True)
class SearchRequest:
    """What a tuning and a choice both take: what to minimise under which constraints, the
    seed, the step, and the drives and digital realisation where asked for."""

    objective: str
    constraints: Constraints
    criterion: Criterion | None
    seed: int
    step: dict[str, Any]
    tolerances: Tolerances | None
    robust_samples: int | None
    sampling: Sampling | None

    def shared_arguments(self) -> dict[str, Any]:
        """The keyword arguments of every call: constraints, seed, step, band and reversal
        tolerance."""
        return {"constraints": self.constraints, "seed": self.seed, **self.step}

    def robust_arguments(self) -> dict[str, Any]:
        """``robust_samples`` when given (else the library's default)."""
        return {} if self.robust_samples is None else {"robust_samples": self.robust_samples}


@dataclass(frozen=True)
class TuneRequest(SearchRequest):
    """One tuning as the library takes it: besides the :class:`SearchRequest`, the kind,
    where to search, and the quantile and fraction of a robust tuning."""

    kind: str
    bounds: dict[str, tuple[float, float]]
    fixed: dict[str, float]
    quantile: float
    fraction: float
    levels: tuple[float, ...] | None

    def common_arguments(self) -> dict[str, Any]:
        """The keyword arguments every tuning call takes: constraints, bounds, held
        parameters, seed, step, band and reversal tolerance."""
        return {"bounds": self.bounds, "fixed": self.fixed, **self.shared_arguments()}

    def tune_arguments(self) -> dict[str, Any]:
        """The keyword arguments of :func:`ehsd.tune` (all but the drive, kind and runner)."""
        return {
            "objective": self.objective,
            **self.common_arguments(),
            "criterion": self.criterion,
            "robust": self.tolerances,
            "robust_quantile": self.quantile,
            "robust_fraction": self.fraction,
            "sampling": self.sampling,
            **self.robust_arguments(),
        }


def check_tune_flags(flags: TuneFlags) -> None:
    """Refuse the flags of ``ehsd tune`` that cannot go together (before the configuration
    is read): each error names the flags."""
    requests.check_samples("--robust", flags.robust or 0, tuning=True)
    if flags.robust is None:
        for given, flag in ((flags.scheduler, "--scheduler"), (flags.workers, "--workers")):
            if given is not None:
                raise ConfigError(f"{flag} applies only with --robust N")
    if flags.nonlinear:
        objective = flags.objective
        for given, flag in (
            (flags.pareto or None, "--pareto"),
            (flags.robust, "--robust"),
            (objective if objective not in (None, DEFAULT_OBJECTIVE) else None, "--objective"),
        ):
            if given is not None:
                raise ConfigError(f"--nonlinear and {flag} cannot be combined")
    if not flags.pareto:
        for given, flag in (
            (flags.levels, "--levels"),
            (flags.output, "--output"),
            (flags.force or None, "--force"),
        ):
            if given is not None:
                raise ConfigError(f"{flag} applies only with --pareto")
        return
    if flags.robust is not None:
        raise ConfigError("--pareto and --robust cannot be combined")
    overshoot = flags.limits.get("max_overshoot")
    if overshoot is not None:
        raise ConfigError(
            f"--max-overshoot = {overshoot!r}: the Pareto front's axis is the "
            "overshoot; give its points with --levels"
        )


def _tune_kind(config: Config, settings: Mapping[str, Any], link: str | None) -> str:
    """The kind to tune: ``--link``, else ``[tune] link``, else the configured link's."""
    tunable = [k for k, cls in LINK_TYPES.items() if cls.UNITS]
    kind: str = (
        requests.choice("--link", link, tunable)
        if link is not None
        else settings.get("link", config.link.kind)
    )
    if kind not in tunable:
        raise ConfigError(
            f"link type {kind} has no parameters to tune; give --link {' or '.join(tunable[:2])}"
        )
    return kind


def _robust_population(config: Config, flags: TuneFlags) -> Tolerances | None:
    """The ``[tolerances]`` of a robust tuning (``--robust N``), after checking its
    ``--quantile`` and ``--fraction``; None without ``--robust``."""
    for name, share in (("--quantile", flags.quantile), ("--fraction", flags.fraction)):
        if not (math.isfinite(share) and 0 < share <= 1):
            raise ConfigError(f"{name} = {share:g}: expected a fraction in (0, 1]")
    if flags.robust is not None:
        return requests.need_tolerances(config, "--robust")
    if flags.quantile != 1.0:
        raise ConfigError("--quantile applies only with --robust N")
    if flags.fraction != 1.0:
        raise ConfigError("--fraction applies only with --robust N")
    return None


def tune_request(config: Config, flags: TuneFlags) -> TuneRequest:
    """The tuning ``flags`` ask for on ``config``: each flag over its ``[tune]`` key over
    the library's default.

    Raises
    ------
    ConfigError
        Naming the flag (or the file's key) and the value as written.
    """
    settings = tune_settings(config)
    kind = _tune_kind(config, settings, flags.link)
    goal = requests.objective(settings, flags.objective)
    if flags.pareto and flags.objective is not None and goal != DEFAULT_OBJECTIVE:
        raise ConfigError(
            f"--objective = {goal!r}: the Pareto front is of the settling time (omit it)"
        )
    constraints = requests.constraints(settings, flags.limits)
    weights = criterion(config)  # checked even when another objective leaves it unused
    seed = flags.seed if flags.seed is not None else settings.get("seed", 0)
    population = _robust_population(config, flags)
    flag_bounds = requests.range_flags(kind, flags.k_range, flags.T_range, flags.ranges)
    bounds, fixed = requests.search(config, settings, kind, flags.T_in, flag_bounds)
    refused = "--nonlinear" if flags.nonlinear else "--pareto" if flags.pareto else None
    digital = _sampling(config, flags, refused)
    levels = None
    if flags.pareto and flags.levels is not None:
        levels = requests.levels(flags.levels)
    return TuneRequest(
        **_search_fields(config, goal, constraints, weights, seed),
        kind=kind,
        bounds=bounds,
        fixed=fixed,
        tolerances=population,
        robust_samples=flags.robust,
        quantile=flags.quantile,
        fraction=flags.fraction,
        sampling=digital,
        levels=levels,
    )


# --------------------------------------------------------------------------- ehsd choose


@dataclass(frozen=True)
class ChooseFlags(SearchFlags):
    """The flags of ``ehsd choose`` as written on the command line (``None``: not given)."""

    kinds: str | None = None
    samples: int | None = None
    robust: bool = False


@dataclass(frozen=True)
class ChooseRequest(SearchRequest):
    """One choice as the library takes it: besides the :class:`SearchRequest`, the kinds,
    the real PD's inertia, the ramp of the following error and what the costs are of."""

    kinds: tuple[str, ...]
    T_in: float | None
    robust_tune: bool
    ramp_rate: float
    rated: tuple[float, float] | None
    costs: dict[str, float]

    def common_arguments(self) -> dict[str, Any]:
        """The keyword arguments of both choices: the kinds, constraints, the real PD's
        inertia, seed, step, band and reversal tolerance."""
        return {"kinds": self.kinds, "T_in": self.T_in, **self.shared_arguments()}

    def choose_arguments(self) -> dict[str, Any]:
        """The keyword arguments of :func:`ehsd.choose` (all but the drive, the progress
        and the runner)."""
        return {
            **self.common_arguments(),
            "objective": self.objective,
            "criterion": self.criterion,
            "tolerances": self.tolerances,
            "robust_tune": self.robust_tune,
            "ramp_rate": self.ramp_rate,
            "rated": self.rated,
            "sampling": self.sampling,
            **self.robust_arguments(),
            **self.costs,
        }


def _check_choose_nonlinear(flags: ChooseFlags, goal: str) -> None:
    """Refuse the flags ``ehsd choose --nonlinear`` does not take."""
    for given, flag in (
        (flags.samples, "--samples"),
        (flags.robust or None, "--robust"),
        (flags.scheduler, "--scheduler"),
        (flags.workers, "--workers"),
    ):
        if given is not None:
            raise ConfigError(f"--nonlinear and {flag} cannot be combined")
    if flags.objective is not None and goal != "settling_time":
        raise ConfigError(
            f"--objective = {goal!r}: --nonlinear minimises the settling time (omit it)"
        )


def choose_request(config: Config, flags: ChooseFlags) -> ChooseRequest:
    """The choice ``flags`` ask for on ``config``, with the defaults of its ``[tune]``
    section (then the library's) for the flags not given; on the physical drive
    (``--nonlinear``) the kinds its model has unless ``--kinds`` names them.

    Raises
    ------
    ConfigError
        One line: the flag or key at fault, its value as written and what it should be.
    """
    from ehsd.design.choice import KINDS  # with the tuner behind it: only when choosing

    settings = tune_settings(config)
    chosen = requests.kinds(flags.kinds) if flags.kinds is not None else KINDS
    goal = requests.objective(settings, flags.objective)
    constraints = requests.constraints(settings, flags.limits)
    weights = criterion(config)  # checked even when another objective leaves it unused
    # the real PD's inertia: --T-in, else [tune] T_in (when [tune] is of a real PD), else
    # the kind's realisable default (T_min/10)
    t_in = requests.inertia(flags.T_in) if flags.T_in is not None else settings.get("T_in")
    scatter = tolerances(config)
    if scatter is None and (flags.samples is not None or flags.robust):
        requests.need_tolerances(config, "--robust" if flags.robust else "--samples")
    seed = flags.seed if flags.seed is not None else settings.get("seed", 0)
    digital = _sampling(config, flags, "--nonlinear" if flags.nonlinear else None)
    if flags.nonlinear:
        _check_choose_nonlinear(flags, goal)
        from ehsd.compute.nonlinear import NONLINEAR_KINDS

        if flags.kinds is None:  # every kind the nonlinear model has
            chosen = NONLINEAR_KINDS
    physical = config.physical
    return ChooseRequest(
        **_search_fields(config, goal, constraints, weights, seed),
        kinds=chosen,
        T_in=t_in,
        tolerances=scatter,
        robust_tune=flags.robust,
        robust_samples=flags.samples,
        ramp_rate=1.0 if config.ramp is None else config.ramp,
        rated=None if physical is None else (float(physical.I_max), float(physical.Q_max)),
        costs={} if flags.nonlinear else cost_settings(config),  # load_step, noise_bandwidth
        sampling=digital,
    )
