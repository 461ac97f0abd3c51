"""``ehsd choose``: tune every kind of correction under the same constraints, then rank.

The command gathers its flags into a :class:`~ehsd.config.tuning_requests.ChooseFlags`,
which :mod:`ehsd.config.tuning_requests` turns (with the configuration file) into the
request of the library's call; one function runs the choice and writes its files, and
:mod:`ehsd.cli.choose_output` prints it.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

import ehsd
from ehsd.cli import options as opt
from ehsd.cli.app import command
from ehsd.cli.choose_output import print_choice, print_nonlinear_choice, write_nonlinear_choice
from ehsd.cli.messages import EXIT_INFEASIBLE, fail
from ehsd.cli.output import note, print_json, stage_bar
from ehsd.compute.cluster import runner
from ehsd.config import requests
from ehsd.config.tuning_requests import ChooseFlags, ChooseRequest, choose_request
from ehsd.errors import ConfigError
from ehsd.report.files import check_output_directory
from ehsd.report.tuning import CHOICE_DIRECTORY, write_choice

if TYPE_CHECKING:
    from ehsd.compute.cluster import ClusterSpec
    from ehsd.design.physical_choice import NonlinearChoice

__all__ = ["choose"]

_EXAMPLES = """Examples:

\b
  ehsd choose                             # every kind on the built-in paper drive
  ehsd choose drive.toml -o choice --force --quiet
  ehsd choose --kinds real-pd,lead-lag,acceleration-fb --max-overshoot 1 --max-reversals 1
  ehsd choose drive.toml --samples 1000   # robust columns over the [tolerances]
  ehsd choose --objective criterion --min-phase-margin 60 --json
  ehsd choose examples/paper-physical.toml --nonlinear   # ranked on the physical drive
  ehsd choose --sample-time "100 us" --max-noise-gain 50  # digital links, quiet ones
"""


@command("choose", epilog=_EXAMPLES)
@opt.with_limits
@opt.with_sampling
@opt.with_cluster
def choose(
    config: opt.ConfigArg = None,
    kinds: opt.KindsOpt = None,
    objective: opt.ObjectiveOpt = None,
    limits: Mapping[str, str | None] | None = None,
    reversal_tol: opt.ReversalOpt = None,
    T_in: opt.RealisableTinOpt = None,
    samples: opt.ChooseSamplesOpt = None,
    robust: opt.RobustChooseOpt = False,
    ramp: opt.ChooseRampOpt = None,
    ramp_rate: opt.RampRateOpt = None,
    seed: opt.SeedOpt = None,
    output: opt.ChoiceOutputOpt = CHOICE_DIRECTORY,
    force: opt.ForceOpt = False,
    nonlinear: opt.NonlinearChooseOpt = False,
    sampling: Mapping[str, Any] | None = None,
    cluster: Mapping[str, Any] | None = None,
    json_out: opt.JsonOpt = False,
    quiet: opt.QuietOpt = False,
) -> None:
    """Choose the correcting link: tune every kind of correction, then rank them.

    Each registered kind (the uncorrected drive, ideal PD, real PD with a realisable
    inertia, lead-lag, lag, PID, acceleration feedback and velocity feedback) is tuned
    under the same objective and constraints as `ehsd tune` (defaults from [tune] and
    [criterion]), over its default bounds scaled to the drive's stable region, as it
    would be built — the same as ehsd.choose() in Python.  Prints the ranking with every
    figure, the stability margins and the steady following error of a ramp, and a
    recommendation computed from the numbers.  With [tolerances] in CONFIG each tuned
    design is also checked over N drives (worst case, violating fraction); --robust tunes
    over them.  Writes DIR/report.html, DIR/transients.png/.svg/.csv (the best transient
    of each kind), DIR/ranking.csv and DIR/choice.json at once.  When no kind meets the
    constraints the files are still written and the exit status is 3.  With --nonlinear
    each kind is tuned as `ehsd tune --nonlinear` does (the nonlinear settling time at the
    step, the constraints there and at 1e-2 of it, small-signal margins of 30° and 6 dB
    unless given) and ranked by its settling time on the physical drive.  With --scheduler
    ADDR or --workers N (or [compute]) each kind is tuned as a task on a Dask cluster, with
    the same ranking and numbers as in process (not with --nonlinear).
    """
    requests.check_samples("--samples", samples or 0, tuning=robust)
    target = check_output_directory(output, force=force, what="the choice")
    if ramp_rate is not None and ramp is not None:  # --ramp-rate: the name before --ramp
        raise ConfigError("--ramp-rate is the old name of --ramp; give only --ramp")
    cfg = opt.configure(
        config, reversal_tol=reversal_tol, ramp=ramp if ramp_rate is None else ramp_rate
    )
    if ramp_rate is not None:
        note("--ramp-rate is deprecated; it is now --ramp, as in 'ehsd simulate'", quiet)
    flags = ChooseFlags(
        kinds=kinds,
        objective=objective,
        limits=dict(limits or {}),
        T_in=T_in,
        samples=samples,
        robust=robust,
        seed=seed,
        nonlinear=nonlinear,
        **(sampling or {}),
        **(cluster or {}),
    )
    request = choose_request(cfg, flags)
    if nonlinear:
        found, path = run_nonlinear_choice(cfg, request, target, quiet)
        where = "on the physical drive"
        _show(found, path, quiet, json_out, lambda: print_nonlinear_choice(cfg, found, path), where)
        return
    spec = opt.cluster_spec(cfg, flags.scheduler, flags.workers)
    result, path = run_choice(cfg, request, spec, target, quiet)
    _show(
        result, path, quiet, json_out, lambda: print_choice(cfg, result, path), "within its bounds"
    )


def _show(
    result: ehsd.Choice | NonlinearChoice,
    path: Path,
    quiet: bool,
    json_out: bool,
    tables: Callable[[], None],
    where: str,
) -> None:
    """Print the choice written to ``path`` (JSON, or its ``tables``) and end with exit
    status 3 if no kind meets the constraints (``where``: within its bounds, on the
    physical drive)."""
    if json_out:
        print_json({**result.to_dict(), "directory": str(path)})
    elif not quiet or not result.best.feasible:
        tables()
    if not result.best.feasible:
        fail(
            f"no kind of correction meets {result.constraints.describe()} {where}; "
            f"the ranking is in {path} (relax the constraints)",
            EXIT_INFEASIBLE,
        )
        raise typer.Exit(EXIT_INFEASIBLE)


def run_choice(
    cfg: ehsd.Config,
    request: ChooseRequest,
    spec: ClusterSpec | None,
    target: Path,
    quiet: bool,
) -> tuple[ehsd.Choice, Path]:
    """Tune and rank every kind as ``request`` asks (:func:`ehsd.choose`, on the cluster of
    ``spec``, None: in this process) and write the choice into ``target``; returns the
    choice and the directory written.  A bar of the stages on a terminal unless ``quiet``."""
    start = "choose" if spec is None else f"choose on {spec.describe()}"
    with stage_bar(not quiet and sys.stderr.isatty(), start) as bar:

        def stage(kind: str, done: int, total: int) -> None:
            if bar is not None:  # writing the files is one more stage
                bar(f"tuning {kind}", done, total + 1)

        with runner(spec, quiet=quiet) as place:
            result = ehsd.choose(
                cfg.drive, progress=stage, runner=place, **request.choose_arguments()
            )
        if bar is not None:
            bar("writing", len(request.kinds), len(request.kinds) + 1)
        path = write_choice(result, target, force=True, mass_assumed=cfg.mass_assumed)
    return result, path


def run_nonlinear_choice(
    cfg: ehsd.Config, request: ChooseRequest, target: Path, quiet: bool
) -> tuple[NonlinearChoice, Path]:
    """Tune and rank the kinds on the physical drive's nonlinear response as ``request``
    asks and write ``choice.json`` and ``ranking.csv`` into ``target``; returns the choice
    and the directory written."""
    from ehsd.design.physical_choice import choose_nonlinear

    physical = requests.need_physical(cfg)
    with stage_bar(not quiet and sys.stderr.isatty(), "choose") as bar:

        def stage(kind: str, done: int, total: int) -> None:
            if bar is not None:
                bar(f"tuning {kind} on the physical drive", done, total + 1)

        result = choose_nonlinear(physical, progress=stage, **request.common_arguments())
        path = write_nonlinear_choice(result, target)
    return result, path
