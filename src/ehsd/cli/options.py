"""The options shared by the commands, and the one way a command reads its configuration.

The flags of the constraints are made from the table of figures: every figure with a
:class:`~ehsd.compute.metrics.Limit` is a flag (``--max-overshoot``, ``--max-reversals``,
``--min-phase-margin``, ``--min-gain-margin``) of every command that takes constraints
(:func:`with_limits`).
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Annotated, Any, TypeVar

import typer

from ehsd.compute.cluster import MAX_WORKERS
from ehsd.compute.metrics import LIMITS, OBJECTIVES
from ehsd.config.document import Config, load_config, override
from ehsd.config.requests import RANGE_HELP
from ehsd.errors import ConfigError
from ehsd.model.links import LINK_TYPES

if TYPE_CHECKING:
    from ehsd.compute.cluster import ClusterSpec

__all__ = [
    "BandOpt",
    "ChoiceOutputOpt",
    "ChooseRampOpt",
    "ChooseSamplesOpt",
    "ConfigArg",
    "DelayOpt",
    "DiscretisationOpt",
    "ForceOpt",
    "FractionOpt",
    "HeldTinOpt",
    "JsonOpt",
    "KOpt",
    "KRangeOpt",
    "KindsOpt",
    "LevelsOpt",
    "NoCurrentLimitOpt",
    "NonlinearChooseOpt",
    "NonlinearTuneOpt",
    "ObjectiveOpt",
    "OutputFileOpt",
    "ParetoOpt",
    "ParetoOutputOpt",
    "QuantileOpt",
    "QuietOpt",
    "RampRateOpt",
    "RangesOpt",
    "RealisableTinOpt",
    "ReversalOpt",
    "RobustChooseOpt",
    "RobustTuneOpt",
    "SampleTimeOpt",
    "SchedulerOpt",
    "SeedOpt",
    "StepOpt",
    "TOpt",
    "TRangeOpt",
    "TinOpt",
    "TuneLinkOpt",
    "WorkersOpt",
    "cluster_spec",
    "configure",
    "only_with_nonlinear",
    "time_flag",
    "with_cluster",
    "with_design",
    "with_limits",
    "with_sampling",
]

ConfigArg = Annotated[
    str | None,
    typer.Argument(
        metavar="CONFIG",
        help="TOML configuration file (default: the paper's drive and link).",
        show_default=False,
    ),
]
KOpt = Annotated[
    str | None, typer.Option("--k", metavar="K", help="Transfer coefficient k of the link [-].")
]
TOpt = Annotated[
    str | None,
    typer.Option("--T", metavar="T", help="Time constant T of the link [s], e.g. 0.04 or '40 ms'."),
]
TinOpt = Annotated[
    str | None,
    typer.Option("--T-in", metavar="T_IN", help="Inertia T_in of the real PD link [s]."),
]
StepOpt = Annotated[
    str | None, typer.Option("--step", metavar="U", help="Step of the control voltage [V].")
]
BandOpt = Annotated[
    str | None,
    typer.Option("--band", metavar="B", help="Settling band, fraction of y_ss (0.02 or '2 %')."),
]
ReversalOpt = Annotated[
    str | None,
    typer.Option(
        "--reversal-tol",
        metavar="R",
        help="Hysteresis of the velocity-reversal count: a length ('1 um', the default) "
        "or a fraction of y_ss ('0.1 %').",
    ),
]
SampleTimeOpt = Annotated[
    str | None,
    typer.Option(
        "--sample-time",
        metavar="T_S",
        help="The link as a digital controller sampled every T_S ('100 us'; default: "
        "[link] sample_time, else continuous).",
    ),
]
DiscretisationOpt = Annotated[
    str | None,
    typer.Option(
        "--discretisation",
        metavar="M",
        help="With a sample time: tustin (default), backward-euler or zoh.",
    ),
]
DelayOpt = Annotated[
    bool | None,
    typer.Option(
        "--delay/--no-delay",
        help="With a sample time: one sample of computation delay (default: [link] delay).",
        show_default=False,
    ),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout.")]
QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help="No tables, notes or progress.")]
ForceOpt = Annotated[bool, typer.Option("--force", help="Replace DIR even if it is not empty.")]
ObjectiveOpt = Annotated[
    str | None,
    typer.Option(
        "--objective",
        metavar="NAME",
        help=f"What to minimise: {', '.join(OBJECTIVES[:-1])} (the first is the default) "
        "or criterion (the weighted sum of [criterion]).",
    ),
]
SeedOpt = Annotated[
    int | None,
    typer.Option(
        "--seed", metavar="S", min=0, help="Seed of the random draws (default: [tune] seed, 0)."
    ),
]

SchedulerOpt = Annotated[
    str | None,
    typer.Option(
        "--scheduler",
        metavar="ADDR",
        help="Run on the Dask cluster of this scheduler, e.g. tcp://10.0.0.5:8786 (default: "
        "[compute] scheduler; the workers need ehsd installed; needs ehsd[distributed]).",
        show_default=False,
    ),
]
WorkersOpt = Annotated[
    int | None,
    typer.Option(
        "--workers",
        metavar="N",
        min=1,
        max=MAX_WORKERS,
        help="Run on a local Dask cluster of N worker processes (default: [compute] workers; "
        "needs ehsd[distributed]).  Without --scheduler or --workers: in this process.",
        show_default=False,
    ),
]

NoCurrentLimitOpt = Annotated[
    bool,
    typer.Option(
        "--no-current-limit",
        help="With --nonlinear: lift the current limit I_max (the linear study's block).",
    ),
]

OutputFileOpt = Annotated[
    str | None,
    typer.Option(
        "--output", "-o", metavar="FILE", help="Write the output to FILE instead of stdout."
    ),
]

# ------------------------------------------------------------- ehsd tune and ehsd choose

TuneLinkOpt = Annotated[
    str | None,
    typer.Option(
        "--link",
        metavar="TYPE",
        help="Link type to tune (default: [tune] link, else the configured link's type).",
    ),
]
HeldTinOpt = Annotated[
    str | None,
    typer.Option(
        "--T-in",
        metavar="T_IN",
        help="Inertia T_in of the real PD link [s], held fixed (default: the configured).",
    ),
]
RealisableTinOpt = Annotated[
    str | None,
    typer.Option(
        "--T-in",
        metavar="T_IN",
        help="Inertia of the real PD link [s] (default T_min/10, condition (3)).",
    ),
]
KRangeOpt = Annotated[
    str | None, typer.Option("--k-range", metavar="LO:HI", help="Search range of k [-].")
]
TRangeOpt = Annotated[
    str | None,
    typer.Option("--T-range", metavar="LO:HI", help=f"Search range of T [s]: {RANGE_HELP}."),
]
RangesOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--range",
        metavar="NAME=LO:HI",
        help="Search range of any link parameter, in its unit (repeatable).",
    ),
]
RobustTuneOpt = Annotated[
    int | None,
    typer.Option(
        "--robust",
        metavar="N",
        min=1,
        help="Tune over N Monte Carlo drives of the config's [tolerances].",
    ),
]
QuantileOpt = Annotated[
    float,
    typer.Option(
        "--quantile",
        metavar="Q",
        help="With --robust: quantile of the objective minimised (1: worst case).",
    ),
]
FractionOpt = Annotated[
    float,
    typer.Option(
        "--fraction",
        metavar="F",
        help="With --robust: fraction of the drives on which the constraints must hold "
        "(1: every one).",
    ),
]
ParetoOpt = Annotated[
    bool,
    typer.Option(
        "--pareto", help="The front of settling time against allowed overshoot, written to DIR."
    ),
]
LevelsOpt = Annotated[
    str | None,
    typer.Option(
        "--levels",
        metavar="P,P,…",
        help="With --pareto: allowed overshoot of each point [%] "
        "(default 0,0.5,1,2,3,5,7.5,10,15,20).",
    ),
]
ParetoOutputOpt = Annotated[
    str | None,
    typer.Option(
        "--output",
        "-o",
        metavar="DIR",
        help="With --pareto: directory of pareto.png/.svg/.csv/.json "
        "(default ehsd-pareto), created or replaced as a whole.",
    ),
]
NonlinearTuneOpt = Annotated[
    bool,
    typer.Option(
        "--nonlinear",
        help="Tune on the physical drive's nonlinear response (needs physical sections): "
        "its settling time at the step, the constraints at the step and at 1e-2 of it.",
    ),
]
KindsOpt = Annotated[
    str | None,
    typer.Option(
        "--kinds", metavar="K,K,…", help=f"Kinds compared (default all: {','.join(LINK_TYPES)})."
    ),
]
ChooseSamplesOpt = Annotated[
    int | None,
    typer.Option(
        "--samples",
        metavar="N",
        min=1,
        help="Monte Carlo drives of the robust columns (needs [tolerances]; default 256).",
    ),
]
RobustChooseOpt = Annotated[
    bool, typer.Option("--robust", help="Tune each kind over the drives (worst case; slower).")
]
ChooseRampOpt = Annotated[
    str | None,
    typer.Option(
        "--ramp",
        metavar="RATE",
        help="Ramp of the following-error column [V/s] (default: [input] ramp, else 1).",
    ),
]
#: The name of ``--ramp`` before it was ``--ramp``: still taken, no longer listed.
RampRateOpt = Annotated[str | None, typer.Option("--ramp-rate", metavar="RATE", hidden=True)]
ChoiceOutputOpt = Annotated[
    str,
    typer.Option(
        "--output",
        "-o",
        metavar="DIR",
        help="Directory of report.html, the figure and the data, created or replaced as a whole.",
    ),
]
NonlinearChooseOpt = Annotated[
    bool,
    typer.Option(
        "--nonlinear",
        help="Tune and rank on the physical drive's nonlinear response (needs physical "
        "sections); writes DIR/choice.json and DIR/ranking.csv.",
    ),
]

#: The metavar of a limit's flag, by the unit of its figure ("" for a count).
_METAVARS = {"%": "PERCENT", "deg": "DEG", "dB": "DB", "": "N"}

F = TypeVar("F", bound=Callable[..., Any])


def configure(path: str | None, **flags: str | None) -> Config:
    """The configuration file (or the built-in example) with the command-line flags
    applied."""
    config = Config() if path is None else load_config(path)
    typer.echo("".join(f"ehsd: note: {note}\n" for note in config.notes), err=True, nl=False)
    return override(config, **flags)


def _in_place_of(command: F, name: str, options: Mapping[str, tuple[Any, Any]]) -> F:
    """``command`` with the ``options`` (``{parameter: (annotated type, default)}``) in
    place of its parameter ``name``, which receives ``{parameter: value}``.

    The options keep the place of ``name`` among the command's options (``--help`` lists
    them there).
    """
    signature = inspect.signature(command, eval_str=True)  # typer reads the Annotated options
    added = [
        inspect.Parameter(
            key, inspect.Parameter.POSITIONAL_OR_KEYWORD, default=default, annotation=annotation
        )
        for key, (annotation, default) in options.items()
    ]
    parameters: list[inspect.Parameter] = []
    for p in signature.parameters.values():
        parameters.extend(added if p.name == name else [p])

    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        group = {key: kwargs.pop(key, default) for key, (_, default) in options.items()}
        return command(*args, **{name: group}, **kwargs)

    wrapper.__signature__ = signature.replace(parameters=parameters)  # type: ignore[attr-defined]
    annotations = {k: v for k, v in command.__annotations__.items() if k != name}
    annotations.update({p.name: p.annotation for p in added})
    wrapper.__annotations__ = annotations
    return wrapper  # type: ignore[return-value]


#: One option per limit of the table of figures: its name, metavar and help from the
#: :class:`~ehsd.compute.metrics.Limit` record, no default.
_LIMIT_OPTIONS: dict[str, tuple[Any, Any]] = {
    key: (
        Annotated[
            str | None,
            typer.Option(
                metric.limit.flag, metavar=_METAVARS.get(metric.unit, "X"), help=metric.limit.help
            ),
        ],
        None,
    )
    for key, metric in LIMITS.items()
    if metric.limit is not None
}
#: The digital realisation of the link.
_SAMPLING_OPTIONS: dict[str, tuple[Any, Any]] = {
    "sample_time": (SampleTimeOpt, None),
    "discretisation": (DiscretisationOpt, None),
    "delay": (DelayOpt, None),
}
#: The design and its step, over the configured ones.
_DESIGN_OPTIONS: dict[str, tuple[Any, Any]] = {
    "k": (KOpt, None),
    "T": (TOpt, None),
    "T_in": (TinOpt, None),
    "step": (StepOpt, None),
    "band": (BandOpt, None),
    "reversal_tol": (ReversalOpt, None),
}
#: Where the large populations are scored.
_CLUSTER_OPTIONS: dict[str, tuple[Any, Any]] = {
    "scheduler": (SchedulerOpt, None),
    "workers": (WorkersOpt, None),
}


def with_limits(command: F) -> F:
    """Give ``command`` one option per limit of the table of figures, in place of its
    parameter ``limits``, which receives ``{key: text or None}``.

    The options keep the place of ``limits`` among the command's options (``--help``
    lists them there); their names, metavars and help come from the
    :class:`~ehsd.compute.metrics.Limit` records.
    """
    return _in_place_of(command, "limits", _LIMIT_OPTIONS)


def with_sampling(command: F) -> F:
    """Give ``command`` the options ``--sample-time``, ``--discretisation`` and
    ``--delay/--no-delay`` in place of its parameter ``sampling``, which receives
    ``{"sample_time": ..., "discretisation": ..., "delay": ...}`` as written."""
    return _in_place_of(command, "sampling", _SAMPLING_OPTIONS)


def with_design(command: F) -> F:
    """Give ``command`` the options ``--k``, ``--T``, ``--T-in``, ``--step``, ``--band`` and
    ``--reversal-tol`` in place of its parameter ``design``, which receives them as
    written, by the names :func:`configure` takes."""
    return _in_place_of(command, "design", _DESIGN_OPTIONS)


def with_cluster(command: F) -> F:
    """Give ``command`` the options ``--scheduler`` and ``--workers`` in place of its
    parameter ``cluster``, which receives ``{"scheduler": ..., "workers": ...}``."""
    return _in_place_of(command, "cluster", _CLUSTER_OPTIONS)


def cluster_spec(config: Config, scheduler: str | None, workers: int | None) -> ClusterSpec | None:
    """The cluster the flags (else ``[compute]``) ask for, or ``None`` to run in process.

    A flag replaces the whole ``[compute]`` section (``--workers 2`` runs locally even with
    a scheduler configured).  Raises a one-line :class:`~ehsd.errors.ConfigError` when both
    flags are given, or when dask is not installed.
    """
    from ehsd.compute.cluster import ClusterSpec, need_dask
    from ehsd.config.sections import compute_settings

    if scheduler is not None and workers is not None:
        raise ConfigError(
            "--scheduler and --workers cannot be combined (a running cluster, or a local one)"
        )
    settings = compute_settings(config)
    if scheduler is None and workers is None:
        scheduler, workers = settings.get("scheduler"), settings.get("workers")
        key = "scheduler" if scheduler is not None else "workers"
        source = f"{config.source}: compute.{key}"
    else:
        source = "--scheduler" if scheduler is not None else "--workers"
    if scheduler is None and workers is None:
        return None
    spec = ClusterSpec(scheduler=scheduler, workers=workers, source=source)  # checks them
    need_dask(source)
    return spec


def time_flag(flag: str, value: str | None) -> float | None:
    """A time flag in seconds (> 0), or None if not given."""
    if value is None:
        return None
    from ehsd.config.units import to_si
    from ehsd.errors import ParameterError, UnitError

    try:
        t = to_si(flag, value, "s")
    except UnitError as exc:
        raise ConfigError(str(exc)) from None
    if not t > 0:
        raise ConfigError(str(ParameterError(flag, value, "a time > 0, e.g. '5 s'")))
    return t


def only_with_nonlinear(nonlinear: bool, no_current_limit: bool, t_end: str | None) -> None:
    """The one-line error for ``--no-current-limit`` or ``--t-end`` without ``--nonlinear``."""
    if nonlinear:
        return
    for given, flag in ((no_current_limit or None, "--no-current-limit"), (t_end, "--t-end")):
        if given is not None:
            raise ConfigError(f"{flag} applies only with --nonlinear")
