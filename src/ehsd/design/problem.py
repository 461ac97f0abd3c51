"""One tuning problem of :func:`ehsd.tune`: a population scored in one batched call, and
the search over the box.

:class:`TuningProblem` holds the drive (or its Monte Carlo drives), the objective and the
constraints; it scores a population (n_params, S) at once, in process or split over a
cluster's workers (the same numbers), runs the differential evolution
(:func:`ehsd.design.evolution.evolve`) and the batched pattern-search polish, searches
the worst case by active sets, and makes the :class:`~ehsd.design.tune_result.TuneResult`
of its optimum.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ehsd.compute.frequency import margins
from ehsd.compute.quality import StepQuality, step_quality
from ehsd.design.bounds import Bounds
from ehsd.design.constraints import PENALTY, Constraints, link_figures, penalised
from ehsd.design.criterion import Criterion, references
from ehsd.design.evolution import evolve
from ehsd.design.robust import Tolerances, sample_drives
from ehsd.design.tune_result import TuneResult
from ehsd.errors import ParameterError
from ehsd.model.links import Link, NoLink, link_class, make_link
from ehsd.model.parameters import DriveParameters

if TYPE_CHECKING:
    from ehsd.compute.cluster import Runner
    from ehsd.design.sampling import Sampling

__all__ = ["SCENARIOS", "SPLIT_DESIGNS", "TuningProblem"]

#: A parameter within this fraction of its range's width from an end sits at that end.
_AT_BOUND = 1e-4

#: Monte Carlo drives of the first active set of robust (worst-case) tuning: a worst-case
#: tuning on more drives searches by active sets (:meth:`TuningProblem.robust_search`).
SCENARIOS = 16

#: Drives of the first screen of a worst-case search (:meth:`TuningProblem._screened`).
_SCREENED = 2

#: Points of the frequency grid that brackets the crossovers while tuning (the final
#: design's margins use the full default grid).
_TUNE_MARGIN_POINTS = 400


def _margin_figures(
    pm: np.ndarray | None, gm: np.ndarray | None, link: Link, q: StepQuality, cons: Constraints
) -> dict[str, Any]:
    """The margins and, where ``cons`` limits one, the link's own figures (its noise gain)
    as figures of the constraints (:meth:`Constraints.violation`)."""
    out: dict[str, Any] = {"phase_margin_deg": pm, "gain_margin_db": gm}
    if cons.needs_link_figures:
        out.update(link_figures(link, tuple(np.shape(q.stable))))
    return out


#: Designs × drives from which a population's evaluation is split into chunks of its
#: designs on a cluster (:class:`ehsd.compute.cluster.Runner`); smaller ones are scored
#: in process, where a round trip to the workers would cost more than it saves.  Either
#: way the figures are the same: the threshold decides where, never what.
SPLIT_DESIGNS = 4096

#: Designs × drives a chunk of a split evaluation scores at least (a task's overhead on
#: a worker is a few milliseconds, ~100 designs' step figures).
_CHUNK_DESIGNS = 1024


def _make_link(link_type: str, names: tuple[str, ...], fixed: dict[str, float], x: Any) -> Link:
    """The link at parameters ``x`` (n_params,) or a population (n_params, S)."""
    if x.ndim == 1:
        return make_link(link_type, **{n: float(v) for n, v in zip(names, x, strict=True)}, **fixed)
    return make_link(link_type, **{n: x[i][:, None] for i, n in enumerate(names)}, **fixed)


@dataclass(frozen=True, eq=False)
class _Scoring:
    """What scores a population on a set of drives (:meth:`evaluate`): a record that
    pickles, so that a chunk of a population can be scored on a cluster's worker
    (:func:`_score_chunk`) exactly as in process."""

    link_type: str
    names: tuple[str, ...]
    fixed: dict[str, float]
    drives: DriveParameters
    objective: str
    cons: Constraints
    step_cons: Constraints
    criterion: Criterion | None
    references: tuple[float, float]
    opts: dict[str, Any]
    search_opts: dict[str, Any]
    sampling: Sampling | None
    need_pm: bool
    need_gm: bool

    def quality(self, drives: DriveParameters, link: Link, *, search: bool) -> StepQuality:
        """The step figures of the candidates: of the sampled-data loop for a digital
        link, else exact continuous ones (``search``: with the span cut-off)."""
        if self.sampling is not None:
            return self.sampling.quality(drives, link, **self.opts)
        return step_quality(drives, link, **(self.search_opts if search else self.opts))

    def evaluate(
        self, x: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, StepQuality, np.ndarray | None, np.ndarray | None]:
        """Objective and violation (S, m) of a population x (n_params, S), the figures,
        and the margins where they were computed.  Row s depends on design s alone (and
        the drives), not on the other designs of the batch."""
        S = x.shape[1]
        link = _make_link(self.link_type, self.names, self.fixed, x)
        q = self.quality(self.drives, link, search=True)
        pm = gm = None
        if self.need_pm or self.need_gm:
            shape = tuple(np.shape(q.stable))
            # the margins cost ~20 designs' step figures: only for designs that pass the rest
            ok = np.asarray(q.stable & q.settled).ravel()
            ok &= np.asarray(self.step_cons.violation(q)).ravel() == 0
            pm = np.full(ok.size, np.nan)
            gm = np.full(ok.size, np.nan)
            idx = np.flatnonzero(ok)
            if idx.size:
                mg = margins(
                    self.drives.take(idx, shape),
                    link.take(idx, shape),
                    points=_TUNE_MARGIN_POINTS,
                )
                pm[idx] = np.asarray(mg.phase_margin_deg).ravel()
                gm[idx] = np.asarray(mg.gain_margin_db).ravel()
            pm, gm = pm.reshape(shape), gm.reshape(shape)
        if self.criterion is not None:
            ts_ref, itae_ref = self.references
            value = self.criterion.evaluate(q, pm if pm is not None else np.nan, ts_ref, itae_ref)
        else:
            value = np.asarray(q.metric(self.objective), dtype=float)
        value = np.nan_to_num(value, nan=PENALTY).reshape(S, -1)
        viol = self.cons.violation(q, _margin_figures(pm, gm, link, q, self.cons)).reshape(S, -1)
        return value, viol, q, pm, gm


def _score_chunk(task: tuple[_Scoring, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Objective and violation (n, m) of a chunk x (n_params, n) of a population: a task
    of a split evaluation (:meth:`TuningProblem.values`), on a worker or in process."""
    scoring, x = task
    value, viol, *_ = scoring.evaluate(x)
    return value, viol


class TuningProblem:
    """One tuning problem: the objective and constraints of a population, scored in one
    batched call, and the search over the box."""

    def __init__(
        self,
        drive: DriveParameters,
        link_type: str,
        *,
        objective: str,
        constraints: Constraints,
        criterion: Criterion | None,
        space: tuple[Bounds, dict[str, float]],
        opts: dict[str, Any],
        robust: Tolerances | None,
        robust_samples: int,
        robust_quantile: float,
        seed: int,
        robust_fraction: float = 1.0,
        sampling: Sampling | None = None,
        runner: Runner | None = None,
    ) -> None:
        bounds, fixed = space  # complete and checked (search_space)
        self.runner = runner
        self.drive = drive
        self.link_type = link_type
        self.objective = objective
        self.cons = constraints
        self.criterion = criterion
        self.names = list(bounds)
        self.lo = np.array([bounds[n][0] for n in self.names])
        self.hi = np.array([bounds[n][1] for n in self.names])
        self.fixed = fixed
        self.robust = robust
        self.quantile = robust_quantile
        self.fraction = robust_fraction
        self.count = 0
        self.base = step_quality(drive, NoLink(), **opts)
        self.references = references(
            self.base, float(drive.D_EHSD), float(opts["step"]) / float(drive.k_fb)
        )
        # a candidate 50 times slower than the uncorrected drive cannot win: skip it
        base_ts = float(self.base.settling_time)
        span = 50.0 * base_ts if math.isfinite(base_ts) else 200.0 * self.references[0]
        self.opts = opts
        self.search_opts = {**opts, "max_span": span}
        # the Monte Carlo drives, drawn once: a population is scored on all of them at once
        self.drives = (
            sample_drives(drive, robust, robust_samples, seed=seed) if robust is not None else drive
        )
        self.m = robust_samples if robust is not None else 1
        self.all_drives, self.m_all = self.drives, self.m
        self.need_pm = constraints.min_phase_margin is not None or (
            criterion is not None and criterion.needs_margins
        )
        self.need_gm = constraints.min_gain_margin is not None
        self.step_cons = constraints.step_only()
        self.sampling = sampling
        if sampling is not None and link_class(link_type).entry != "series":
            raise ParameterError(
                "link.sample_time",
                sampling.sample_time,
                f"a series link to sample ({link_type} enters the scheme as "
                f"{link_class(link_type).entry!r}: its digital form is not modelled)",
            )

    @property
    def scoring(self) -> _Scoring:
        """The scoring of a population on the drives in use (:meth:`use`)."""
        return _Scoring(
            link_type=self.link_type,
            names=tuple(self.names),
            fixed=self.fixed,
            drives=self.drives,
            objective=self.objective,
            cons=self.cons,
            step_cons=self.step_cons,
            criterion=self.criterion,
            references=self.references,
            opts=self.opts,
            search_opts=self.search_opts,
            sampling=self.sampling,
            need_pm=self.need_pm,
            need_gm=self.need_gm,
        )

    def quality(self, drives: DriveParameters, link: Link, *, search: bool) -> StepQuality:
        """The step figures of the candidates (:meth:`_Scoring.quality`)."""
        return self.scoring.quality(drives, link, search=search)

    def use(self, indices: np.ndarray | None) -> None:
        """Score on the Monte Carlo drives at ``indices`` only (None: on all of them)."""
        if indices is None:
            self.drives, self.m = self.all_drives, self.m_all
        else:
            self.drives, self.m = self.all_drives.take(indices), int(indices.size)

    def robust_search(self, *, seed: int, popsize: int, maxiter: int) -> tuple[np.ndarray, float]:
        """The worst case over all drives, by active sets (scenario approach): optimise
        over a few drives, check the optimum on all, add the drives where it violates a
        constraint or does worst, repeat.  The optimum over a subset bounds the true
        one from below, so when the check finds nothing new it is the optimum over all
        drives; after 8 rounds without that, the plain search over all drives is run."""
        active = np.arange(min(SCENARIOS, self.m_all))
        converged = False
        best = np.empty(0)
        init: np.ndarray | None = None
        rounds = maxiter
        for _ in range(8):
            self.use(active)
            best, best_f, population = self.search(
                seed=seed, popsize=popsize, maxiter=rounds, init=init
            )
            if best_f >= PENALTY:
                break  # nothing feasible found on a subset: let the full search decide
            self.use(None)
            value, viol = self.values(best[:, None])
            val, v = value[0], viol[0]
            bad = np.flatnonzero(v > 0)
            if bad.size == 0 and float(val.max()) <= best_f * (1 + 1e-12):
                converged = True
                break
            new = set(bad[np.argsort(-v[bad])][:8].tolist()) | {int(np.argmax(val))}
            grown = np.union1d(active, np.array(sorted(new)))
            if grown.size == active.size:
                break
            active = grown
            # the next round starts from this one's population (the polished best in it)
            init = population.copy()
            init[0] = best
            rounds = max(10, maxiter // 3)
        self.use(None)
        if not converged:
            best, _, _ = self.search(seed=seed, popsize=popsize, maxiter=maxiter)
            return best, float(self.score(best[:, None])[0])
        # a last local polish on every drive (the subsets' optima were warm-started)
        return self.polish(best, float(self.score(best[:, None])[0]), seed)

    def link(self, x: np.ndarray) -> Link:
        """The link at parameters ``x`` (n_params,) or a population (n_params, S)."""
        return _make_link(self.link_type, tuple(self.names), self.fixed, x)

    def evaluate(
        self, x: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, StepQuality, np.ndarray | None, np.ndarray | None]:
        """Objective and violation (S, m) of a population x (n_params, S), the figures,
        and the margins where they were computed (in process: :meth:`values` is what the
        search scores with)."""
        self.count += x.shape[1] * self.m
        return self.scoring.evaluate(x)

    def values(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Objective and violation (S, m) of a population x (n_params, S), as
        :meth:`evaluate` gives them; on a cluster, a population of at least
        :data:`SPLIT_DESIGNS` designs × drives is scored in chunks of its designs on the
        workers, put back in the population's order (the same numbers: row s depends
        on design s alone)."""
        S, m = x.shape[1], self.m
        r = self.runner
        if r is None or r.in_process or S < 2 or S * m < SPLIT_DESIGNS:
            value, viol, *_ = self.evaluate(x)
            return value, viol
        self.count += S * m
        scoring = self.scoring
        # a few chunks per slot (the generation waits for its slowest chunk), each large
        # enough to pay for its round trip
        per = max(math.ceil(S / (2 * r.slots)), math.ceil(_CHUNK_DESIGNS / m))
        tasks = [(scoring, x[:, i : i + per]) for i in range(0, S, per)]
        parts = list(r.map(_score_chunk, tasks, name="ehsd-tune"))
        return (
            np.concatenate([p[0] for p in parts], axis=0),
            np.concatenate([p[1] for p in parts], axis=0),
        )

    def score(self, x: np.ndarray) -> np.ndarray:
        """Penalised objective of a population x (n_params, S): the quantile over the
        Monte Carlo drives where the constraints hold on the required fraction of them,
        else penalty + violation."""
        x = np.atleast_2d(x)
        value, viol = self.values(x)
        return self._penalised(value, viol)

    def _penalised(self, value: np.ndarray, viol: np.ndarray) -> np.ndarray:
        """:meth:`score` from the objective and violation (S, m) of a population."""
        if self.quantile >= 1.0:  # the quantile 1 of finite values: their largest, exactly
            worst = value.max(axis=1)
        else:
            worst = np.quantile(value, self.quantile, axis=1)
        if self.fraction >= 1.0:
            v = viol.max(axis=1)
        else:
            # the violation met or beaten on the required fraction of the drives: 0 when
            # at least that fraction meets every constraint
            v = np.quantile(viol, self.fraction, axis=1, method="inverted_cdf")
        return penalised(worst, v)

    def _evolve(
        self,
        lo: np.ndarray,
        hi: np.ndarray,
        init: np.ndarray | None = None,
        *,
        embed: Callable[[np.ndarray], np.ndarray] | None = None,
        seed: int,
        popsize: int,
        maxiter: int,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The differential evolution over the box [lo, hi] (of the points ``embed`` maps
        into the problem's parameters; default: the parameters themselves).  Under the
        worst case a trial is scored on every drive only where the screen's lower bound
        lets it replace its parent (:meth:`_screened`): the same evolution."""
        full = embed if embed is not None else (lambda x: x)
        de = {"seed": seed, "popsize": popsize, "maxiter": maxiter}
        if not self._screening:
            return evolve(lambda x, parent: self.score(full(x)), lo, hi, init=init, **de)
        screen = np.empty(0, dtype=int)

        def trials(x: np.ndarray, parent: np.ndarray | None) -> np.ndarray:
            nonlocal screen
            if parent is None:  # the first population: every drive, and the first screen
                value, viol = self.values(full(x))
                f = self._penalised(value, viol)
                j = int(np.argmin(f))
                screen = self._worst(value[j], viol[j])
                return f
            f, screen = self._screened(full(x), parent, screen, ties=True)
            return f

        return evolve(trials, lo, hi, init=init, **de)

    def search(
        self, *, seed: int, popsize: int, maxiter: int, init: np.ndarray | None = None
    ) -> tuple[np.ndarray, float, np.ndarray]:
        """Differential evolution over the box, then a batched pattern-search polish;
        returns the best point, its score and the final population.

        When no feasible point is found, each lower face of the box (one parameter at its
        lower end) is searched in turn: a feasible region there has measure zero in the
        box (a PID's k_i = 0 when any integral action forces an overshoot, the loop being
        of type 2 then) and the evolution would never sample it.
        """
        lo, hi = self.lo, self.hi
        best, population = self._evolve(lo, hi, init, seed=seed, popsize=popsize, maxiter=maxiter)
        best_f = float(self.score(best[:, None])[0])
        if best_f >= PENALTY and lo.size > 1:
            for i in range(lo.size):
                keep = np.arange(lo.size) != i

                def on_face(x: np.ndarray, i: int = i, keep: np.ndarray = keep) -> np.ndarray:
                    full = np.empty((lo.size, np.shape(x)[1] if np.ndim(x) == 2 else 1))
                    full[keep] = np.reshape(x, (keep.sum(), -1))
                    full[i] = lo[i]
                    return full

                sub, _ = self._evolve(
                    lo[keep], hi[keep], embed=on_face, seed=seed, popsize=popsize, maxiter=maxiter
                )
                point = np.empty(lo.size)
                point[keep], point[i] = sub, lo[i]
                f = float(self.score(point[:, None])[0])
                if f < best_f:
                    best, best_f = point, f
        best, best_f = self.polish(best, best_f, seed)
        return best, best_f, population

    def polish(self, best: np.ndarray, best_f: float, seed: int) -> tuple[np.ndarray, float]:
        """Batched pattern search on the box from ``best``, improving moves only."""
        lo, hi = self.lo, self.hi
        rng = np.random.default_rng(seed)
        span = (hi - lo) * 0.02
        cloud_size = 64 if self.m <= 64 else 16  # a robust point costs m designs
        screen = self._screen(best) if self._screening and best_f < PENALTY else None
        for _ in range(40):
            cloud = best[:, None] + span[:, None] * rng.uniform(-1.0, 1.0, (best.size, cloud_size))
            cloud = np.clip(cloud, lo[:, None], hi[:, None])
            if screen is None:
                f = self.score(cloud)
            else:
                f, screen = self._screened(cloud, np.array(best_f), screen, ties=False)
            j = int(np.argmin(f))
            if f[j] < best_f:
                best, best_f = cloud[:, j], float(f[j])
            else:
                span = span * 0.5
            if np.all(span < 1e-9 * np.maximum(np.abs(hi - lo), 1e-12)):
                break
        return best, best_f

    @property
    def _screening(self) -> bool:
        """Whether trial points are screened on a few drives (:meth:`_screened`).

        Under the worst case (quantile and fraction 1) a point's score over some of the
        drives is a lower bound of its score over all of them, so a point that cannot beat
        a feasible rival on the screen cannot beat it at all: only the others need every
        drive.  The evolution and the polish then take the same steps as without it."""
        return self.m > _SCREENED and self.quantile >= 1.0 and self.fraction >= 1.0

    @staticmethod
    def _worst(value: np.ndarray, viol: np.ndarray) -> np.ndarray:
        """The :data:`_SCREENED` drives where a point does worst (the most violated
        first, then the largest objective), from its row of :meth:`evaluate`."""
        order = np.lexsort((-value, -viol))
        return np.sort(order[:_SCREENED])

    def _screen(self, best: np.ndarray) -> np.ndarray:
        """The first screen of a polish from ``best``: the drives where it does worst."""
        value, viol = self.values(best[:, None])
        return self._worst(value[0], viol[0])

    def _screened(
        self, x: np.ndarray, rival: np.ndarray, screen: np.ndarray, *, ties: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """The scores of the points x (n_params, S), exact wherever a point may beat its
        rival's score (``rival``, one per point or one for all; with ``ties``, equal
        counts as beating it), else the screen's lower bound (which does not beat it);
        and the screen grown by the drive that decided against each point it let through.
        A rival that is infeasible (a penalty) is never screened against."""
        drives, m = self.drives, self.m
        self.drives, self.m = drives.take(screen), int(screen.size)
        try:
            f = self.score(x)
        finally:
            self.drives, self.m = drives, m
        rival = np.broadcast_to(rival, f.shape)
        sure = rival < PENALTY
        hope = np.flatnonzero(((f <= rival) if ties else (f < rival)) | ~sure)
        if hope.size:
            value, viol = self.values(x[:, hope])
            f[hope] = self._penalised(value, viol)
            lost = (f[hope] > rival[hope]) if ties else (f[hope] >= rival[hope])
            missed = [
                int(np.argmax(viol[r])) if viol[r].max() > 0 else int(np.argmax(value[r]))
                for r in np.flatnonzero(lost & sure[hope])
            ]
            screen = np.union1d(screen, np.array(missed, dtype=int))
        return f, screen

    def binding(self, best: np.ndarray) -> dict[str, bool]:
        """Which constraints bind at the feasible point ``best``: a constraint is active
        when a small move of one parameter (±1e-3 and ±1e-5 of its range) that improves
        the objective violates it (so "no overshoot" is active only where a faster design
        next to the optimum would overshoot).  ``bound:NAME`` says that a parameter sits
        at an end of its search range (within :data:`_AT_BOUND` of its width)."""
        moves = [best]
        span = self.hi - self.lo
        for rel in (1e-3, 1e-5):
            for i in range(best.size):
                for sign in (-1.0, 1.0):
                    x = best.copy()
                    x[i] = min(max(x[i] + sign * rel * span[i], self.lo[i]), self.hi[i])
                    moves.append(x)
        X = np.array(moves).T
        value, _, q, pm, gm = self.evaluate(X)
        if self.cons.needs_margins:
            # every move's margins (evaluate computes them only where the rest holds)
            mg = margins(self.drives, self.link(X), points=_TUNE_MARGIN_POINTS)
            pm, gm = np.asarray(mg.phase_margin_deg), np.asarray(mg.gain_margin_db)
        score = np.quantile(value, self.quantile, axis=1)
        better = score < score[0]
        S = X.shape[1]
        out = {
            name: bool(np.any(v.reshape(S, -1).any(axis=1) & better))
            for name, v in self.cons.violated(
                q, _margin_figures(pm, gm, self.link(X), q, self.cons)
            ).items()
        }
        for n, x, a, b in zip(self.names, best, self.lo, self.hi, strict=True):
            near = _AT_BOUND * (b - a)  # the polish stops short of an end by about this
            out[f"bound:{n}"] = bool(x <= a + near or x >= b - near)
        return out

    def result(self, best: np.ndarray, best_f: float, seconds: float) -> TuneResult:
        """The TuneResult of the point ``best`` (re-simulated without the span cut-off)."""
        link = self.link(best)
        q = self.quality(self.drive, link, search=False)
        mg = margins(self.drive, link)
        pm_v = float(mg.phase_margin_deg)
        feasible = bool(best_f < PENALTY)  # on the nominal drive, or on every sampled one
        ts, tb = float(q.settling_time), float(self.base.settling_time)
        if self.robust is not None and feasible:
            value = best_f
        elif self.criterion is not None:
            value = float(self.criterion.evaluate(q, pm_v, *self.references))
        else:
            value = float(q.metric(self.objective))
        return TuneResult(
            link=link,
            quality=q,
            baseline=self.base,
            speedup=tb / ts if (bool(q.stable) and ts > 0) else math.nan,
            objective=self.objective,
            value=value,
            feasible=feasible,
            constraints=self.cons,
            active=self.binding(best) if feasible else {},
            margins=mg.record(),
            criterion=self.criterion,
            references=self.references,
            bounds={
                n: (float(a), float(b))
                for n, a, b in zip(self.names, self.lo, self.hi, strict=True)
            },
            evaluations=self.count,
            seconds=seconds,
            robust=None
            if self.robust is None
            else {
                "samples": self.m_all,
                "quantile": self.quantile,
                "fraction": self.fraction,
                "tolerances": dict(self.robust.relative),
                "distribution": self.robust.distribution,
            },
            sampling=self.sampling,
        )
