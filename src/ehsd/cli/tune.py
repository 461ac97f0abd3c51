"""``ehsd tune``: the fastest link that meets the constraints of machining, and with
``--pareto`` the front of settling time against allowed overshoot.

The command gathers its flags into a :class:`~ehsd.config.tuning_requests.TuneFlags`, which
:mod:`ehsd.config.tuning_requests` turns (with the configuration file) into the request
of the library's call; one function runs the tuning asked for and returns its result,
which :mod:`ehsd.cli.tune_output` prints.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

import ehsd
from ehsd.cli import options as opt
from ehsd.cli.app import command
from ehsd.cli.limits import gain_limit_record
from ehsd.cli.messages import EXIT_INFEASIBLE, fail
from ehsd.cli.output import print_json, progress_bar, spinner
from ehsd.cli.tune_output import (
    infeasible_text,
    print_nonlinear_tuning,
    print_pareto,
    print_tuning,
    tuning_record,
)
from ehsd.compute.cluster import runner
from ehsd.config.tuning_requests import TuneFlags, TuneRequest, check_tune_flags, tune_request

if TYPE_CHECKING:
    from ehsd.compute.cluster import ClusterSpec
    from ehsd.design.physical_tuning import NonlinearTuneResult

__all__ = ["tune"]

_EXAMPLES = """Examples:

\b
  ehsd tune                               # real PD: fastest with no overshoot, no reversal
  ehsd tune --max-overshoot 2 --max-reversals 5
  ehsd tune --T-in "0.1 ms" --json        # a real device's inertia, held fixed
  ehsd tune --k-range 1:10 --T-range 0:100ms --objective itae
  ehsd tune --link lead-lag --range k=1:20 --range T_1=0:0.2 --range T_2=1ms:20ms
  ehsd tune drive.toml --robust 256 --quantile 0.95   # over the [tolerances] drives
  ehsd tune drive.toml --robust 256 --fraction 0.99   # constraints on 99 % of them
  ehsd tune drive.toml --robust 4096 --quantile 0.95 --workers 4   # on 4 local workers
  ehsd tune --min-phase-margin 60 --min-gain-margin "10 dB"
  ehsd tune drive.toml --objective criterion --max-overshoot 5 --max-reversals 2
  ehsd tune --pareto -o front --force      # settling time against allowed overshoot
  ehsd tune examples/paper-physical.toml --nonlinear   # on the physical (nonlinear) drive
"""


@command("tune", epilog=_EXAMPLES)
@opt.with_limits
@opt.with_sampling
@opt.with_cluster
def tune(
    config: opt.ConfigArg = None,
    link: opt.TuneLinkOpt = None,
    objective: opt.ObjectiveOpt = None,
    limits: Mapping[str, str | None] | None = None,
    reversal_tol: opt.ReversalOpt = None,
    T_in: opt.HeldTinOpt = None,
    k_range: opt.KRangeOpt = None,
    T_range: opt.TRangeOpt = None,
    ranges: opt.RangesOpt = None,
    seed: opt.SeedOpt = None,
    robust: opt.RobustTuneOpt = None,
    quantile: opt.QuantileOpt = 1.0,
    fraction: opt.FractionOpt = 1.0,
    pareto: opt.ParetoOpt = False,
    levels: opt.LevelsOpt = None,
    output: opt.ParetoOutputOpt = None,
    force: opt.ForceOpt = False,
    nonlinear: opt.NonlinearTuneOpt = False,
    sampling: Mapping[str, Any] | None = None,
    cluster: Mapping[str, Any] | None = None,
    json_out: opt.JsonOpt = False,
    quiet: opt.QuietOpt = False,
) -> None:
    """Tune the correcting link: the fastest design that meets the constraints.

    Minimises the objective (settling time by default) of the exact step response over
    the link's parameters, with no overshoot and no velocity reversal by default (what
    machining asks), by a global search and a local polish.  Every parameter without a
    range (--k-range, --T-range, --range NAME=LO:HI or [tune.bounds]) takes its kind's
    default: searched over bounds scaled to the drive's stable region, or held (the real
    PD link's T_in at --T-in or the configured value, a PID's filter T_f at T_min/10) —
    the same search as ehsd.tune() in Python.  Prints the tuned parameters and their
    figures next to the uncorrected drive's, and the margins.  When no design in the
    ranges meets the constraints, the best point found is printed and the exit status
    is 3.  The [tune] section of CONFIG sets defaults for these flags, [criterion] the
    weights of --objective criterion.  With --pareto the fastest design is tuned at each
    allowed overshoot and the front is written to DIR.  With --nonlinear (a config with
    physical sections) the objective is the nonlinear settling time at the configured step
    and the constraints hold on the nonlinear response there and at a small step.  With
    --sample-time (or [link] sample_time) the link is tuned as a digital controller: every
    candidate's figures are those of the sampled-data loop (a series kind).  With --robust,
    --scheduler ADDR or --workers N (or [compute]) score the large populations on a Dask
    cluster, with the same result as in process; without --robust the flags are refused
    and [compute] is not used (a nominal population is too small to pay for a cluster).
    """
    flags = TuneFlags(
        link=link,
        objective=objective,
        limits=dict(limits or {}),
        T_in=T_in,
        k_range=k_range,
        T_range=T_range,
        ranges=tuple(ranges or ()),
        seed=seed,
        robust=robust,
        quantile=quantile,
        fraction=fraction,
        pareto=pareto,
        levels=levels,
        output=output,
        force=force,
        nonlinear=nonlinear,
        **(sampling or {}),
        **(cluster or {}),
    )
    check_tune_flags(flags)
    target = _pareto_directory(output, force) if pareto else None
    cfg = opt.configure(config, reversal_tol=reversal_tol)
    request = tune_request(cfg, flags)
    if target is not None:
        _show_pareto(cfg, request, run_pareto(cfg, request, quiet), target, quiet, json_out)
    elif nonlinear:
        _show_nonlinear(cfg, request, run_nonlinear(cfg, request, quiet), quiet, json_out)
    else:
        spec = opt.cluster_spec(cfg, flags.scheduler, flags.workers) if robust is not None else None
        result = run_tuning(cfg, request, spec, quiet)
        _show(cfg, request, result, quiet, json_out)


def _pareto_directory(output: str | None, force: bool) -> Path:
    """The directory of the Pareto front, checked before the front is computed."""
    from ehsd.report.files import check_output_directory
    from ehsd.report.tuning import PARETO_DIRECTORY  # the front's writer: only with it

    return check_output_directory(
        output if output is not None else PARETO_DIRECTORY, force=force, what="the Pareto front"
    )


def _infeasible_exit(message: str) -> None:
    """End the command with the one-line ``message`` and :data:`EXIT_INFEASIBLE`."""
    fail(message, EXIT_INFEASIBLE)
    raise typer.Exit(EXIT_INFEASIBLE)


def run_tuning(
    cfg: ehsd.Config, request: TuneRequest, spec: ClusterSpec | None, quiet: bool
) -> ehsd.TuneResult:
    """Tune the linear model as ``request`` asks (:func:`ehsd.tune`), on the cluster of
    ``spec`` (None: in this process), with a spinner on a terminal unless ``quiet``."""
    where = "" if spec is None else f" on {spec.describe()}"
    with (
        runner(spec, quiet=quiet) as place,
        spinner(not quiet and sys.stderr.isatty(), f"tuning{where}…"),
    ):
        return ehsd.tune(cfg.drive, request.kind, runner=place, **request.tune_arguments())


def _show(
    cfg: ehsd.Config, request: TuneRequest, result: ehsd.TuneResult, quiet: bool, json_out: bool
) -> None:
    """Print the tuning (JSON or tables) and end with exit status 3 if it is infeasible."""
    robust = request.robust_samples
    if json_out:
        print_json(tuning_record(cfg, result))
    elif not quiet or not result.feasible:
        level = (robust, request.quantile) if robust is not None else None
        print_tuning(cfg, result, seed=request.seed, robust=level)
    if not result.feasible:
        _infeasible_exit(infeasible_text(result, robust))


def run_pareto(cfg: ehsd.Config, request: TuneRequest, quiet: bool) -> ehsd.ParetoFront:
    """The Pareto front ``request`` asks for (:func:`ehsd.pareto`), with a progress bar on
    a terminal unless ``quiet``."""
    points = request.levels if request.levels is not None else ehsd.PARETO_LEVELS
    with progress_bar(not quiet and sys.stderr.isatty(), "Pareto front") as bar:
        return ehsd.pareto(
            cfg.drive, request.kind, levels=points, progress=bar, **request.common_arguments()
        )


def _show_pareto(
    cfg: ehsd.Config,
    request: TuneRequest,
    front: ehsd.ParetoFront,
    target: Path,
    quiet: bool,
    json_out: bool,
) -> None:
    """Write the front to ``target``, print it and end with exit status 3 if no level
    has a feasible design."""
    from ehsd.report.tuning import write_pareto

    path = write_pareto(front, target, force=True)
    others = request.constraints.describe(without=("max_overshoot",))
    none_feasible = not any(p.feasible for p in front.points)
    if json_out:
        print_json({**front.to_dict(), "directory": str(path)})
    elif not quiet or none_feasible:
        print_pareto(cfg, request.kind, others, front, path)
    if none_feasible:
        _infeasible_exit(
            f"no design within the bounds meets the constraints at any level ({others}); "
            f"the front is in {path} (widen the ranges or relax the constraints)"
        )


def run_nonlinear(cfg: ehsd.Config, request: TuneRequest, quiet: bool) -> NonlinearTuneResult:
    """Tune on the physical drive's nonlinear response as ``request`` asks, with a spinner
    on a terminal unless ``quiet``."""
    from ehsd.config.requests import need_physical
    from ehsd.design.physical_tuning import tune_nonlinear

    physical = need_physical(cfg)
    with spinner(not quiet and sys.stderr.isatty(), "tuning on the physical drive…"):
        return tune_nonlinear(physical, request.kind, **request.common_arguments())


def _show_nonlinear(
    cfg: ehsd.Config,
    request: TuneRequest,
    result: NonlinearTuneResult,
    quiet: bool,
    json_out: bool,
) -> None:
    """Print the nonlinear tuning and end with exit status 3 if it is infeasible."""
    if json_out:
        print_json({**result.to_dict(), **gain_limit_record(cfg.drive, result.link)})
    elif not quiet or not result.feasible:
        print_nonlinear_tuning(cfg, result, request.seed)
    if not result.feasible:
        _infeasible_exit(
            f"no design within the bounds meets {request.constraints.describe()} on the "
            "physical drive at both steps (widen the ranges or relax the constraints)"
        )
