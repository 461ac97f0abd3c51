"""What the interactive tuner's requests compute: validated inputs, bounded work, JSON out.

Every request names the whole design it asks about (the drive's parameters, the link, the
step, the band, the reversal tolerance, the constraints), so the server keeps no state per
client but its caches.  A body is checked field by field (:class:`RequestError`: one line
naming the key, the value and what is expected, HTTP 400); the work per request is bounded
(a single design, a map of at most :data:`MAX_MAP` points, a tuning of a fixed budget).
"""

from __future__ import annotations

import csv
import io
import json
import math
import threading
import time
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ehsd.compute.costs import correction_costs
from ehsd.compute.frequency import bode_data, margins
from ehsd.compute.metrics import LIMITS
from ehsd.compute.quality import (
    CHARACTERS,
    following_error,
    plain_value,
    step_quality,
)
from ehsd.compute.simulation import default_time, step_response
from ehsd.compute.stability import stability_limit
from ehsd.config.document import Config
from ehsd.design.bounds import drive_scale, search_space
from ehsd.design.choice import choose
from ehsd.design.constraints import Constraints, link_figures
from ehsd.design.ranges import StudyRanges, study_ranges
from ehsd.design.tuning import tune
from ehsd.errors import EhsdError, ParameterError
from ehsd.model.links import LINK_TYPES, Link, NoLink, RealPD, make_link
from ehsd.model.parameters import DRIVE_UNITS, DriveParameters
from ehsd.model.physical import PHYSICAL_KEYS, PHYSICAL_SECTIONS, PhysicalDrive, derive
from ehsd.model.transfer import poles
from ehsd.serve.quantities import display_units

__all__ = ["MAX_BODY", "MAX_MAP", "RequestError", "Session"]

#: The largest request body accepted [bytes].
MAX_BODY = 64 * 1024
#: The largest (k, T) map a request may ask for [points].
MAX_MAP = 100 * 100
#: Points of each of the map's default axes (their ends: the drive's study ranges,
#: :func:`ehsd.design.ranges.study_ranges`, as the sliders of k and T).
MAP_POINTS = 60
#: The kinds whose k and T sliders span the study's map.
_PD_KINDS = ("ideal-pd", "real-pd")
#: Samples of the drawn responses.
SAMPLES = 801
#: The Bode diagram's frequencies [rad/s] and the margins' search grid (the crossovers are
#: refined to :data:`ehsd.compute.frequency.RTOL` whatever the grid).
OMEGA = np.logspace(-1.0, 4.5, 400)
MARGIN_POINTS = 400


class RequestError(EhsdError, ValueError):
    """A request that cannot be computed as sent (HTTP 4xx), with one line saying why."""

    def __init__(self, message: str, status: int = 400, *, key: str | None = None) -> None:
        super().__init__(message)
        self.status = status
        #: The field of the request the error is about (``link.k``), for the page to mark.
        self.key = key


def _number(key: str, value: object, *, low: float = -math.inf, high: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise RequestError(f"{key} = {value!r}: expected a number", key=key)
    v = float(value)
    if not math.isfinite(v) or not (low <= v <= high):
        raise RequestError(
            f"{key} = {value!r}: expected a finite number in [{low:g}, {high:g}]", key=key
        )
    return v


def _field(group: str, exc: ParameterError) -> str:
    """The request's key of a record's error (``k`` of the link: ``link.k``)."""
    return exc.key if exc.key.startswith(f"{group}.") else f"{group}.{exc.key}"


def _table(key: str, value: object) -> Mapping[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise RequestError(f"{key}: expected an object")
    return value


@dataclass(frozen=True)
class Design:
    """One design of a request, validated."""

    drive: DriveParameters
    link: Link
    step: float
    band: float
    reversal_tol: float
    constraints: Constraints
    nonlinear: bool
    physical: PhysicalDrive | None = None


@dataclass
class Session:
    """The server's view of the configuration it was started with, and its caches."""

    config: Config
    _maps: OrderedDict[str, dict[str, Any]] = field(default_factory=OrderedDict)
    _uncorrected: OrderedDict[str, dict[str, Any]] = field(default_factory=OrderedDict)
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _generations: OrderedDict[str, int] = field(default_factory=OrderedDict)
    _generation_lock: threading.Lock = field(default_factory=threading.Lock)
    _ranges: OrderedDict[str, StudyRanges] = field(default_factory=OrderedDict)

    def ranges(self, drive: DriveParameters) -> StudyRanges:
        """The study's ranges of ``drive`` (:func:`study_ranges`), cached per drive."""
        key = json.dumps(drive.as_dict(), sort_keys=True)
        with self._lock:
            found = self._ranges.get(key)
        if found is None:
            found = study_ranges(drive)
            with self._lock:
                self._ranges[key] = found
                while len(self._ranges) > 8:
                    self._ranges.popitem(last=False)
        return found

    # ------------------------------------------------------------------ parsing

    def parse(self, body: object) -> Design:
        """The design a request body names (missing parts: the configuration's)."""
        b = _table("body", body)
        known = {"drive", "link", "step", "band", "reversal_tol", "constraints", "nonlinear"}
        known |= {"T_in", "kinds", "map_k", "map_T", "physical"}
        for key in b:
            if key not in known:
                raise RequestError(
                    f"{key}: unknown key; expected one of {', '.join(sorted(known))}"
                )
        cfg = self.config
        drive_in = _table("drive", b.get("drive"))
        physical = cfg.physical
        if "physical" in b:
            if physical is None:
                raise RequestError("physical: the configuration has no physical drive")
            if drive_in:
                raise RequestError(
                    "drive: derived from the physical drive; send its physical values instead"
                )
            phys_changes = {}
            for name, value in _table("physical", b.get("physical")).items():
                if name not in PHYSICAL_KEYS:
                    raise RequestError(f"physical.{name}: unknown physical parameter")
                phys_changes[name] = _number(f"physical.{name}", value)
            try:
                physical = physical.replace(**phys_changes) if phys_changes else physical
                derived = derive(physical).drive
            except ParameterError as exc:
                raise RequestError(f"physical.{exc}", key=_field("physical", exc)) from None
        else:
            derived = cfg.drive
        changes = {}
        for name, value in drive_in.items():
            if name not in DRIVE_UNITS:
                raise RequestError(f"drive.{name}: unknown drive parameter")
            changes[name] = _number(f"drive.{name}", value)
        try:
            drive = derived.replace(**changes) if changes else derived
        except ParameterError as exc:
            raise RequestError(f"drive.{exc}", key=_field("drive", exc)) from None
        link = cfg.link
        if "link" in b:
            link_in = dict(_table("link", b.get("link")))
            kind = link_in.pop("type", cfg.link.kind)
            if not isinstance(kind, str) or kind not in LINK_TYPES:
                raise RequestError(f"link.type = {kind!r}: expected one of {', '.join(LINK_TYPES)}")
            params = {n: _number(f"link.{n}", v) for n, v in link_in.items()}
            try:
                link = make_link(kind, **params)
                link.drive_for(drive)  # a correction that needs what the drive lacks
            except ParameterError as exc:
                raise RequestError(str(exc), key=_field("link", exc)) from None
        step = _number("step", b.get("step", cfg.step), low=-1e4, high=1e4)
        if step == 0:
            raise RequestError("step = 0: expected a voltage != 0", key="step")
        band = _number("band", b.get("band", cfg.band), low=1e-4, high=0.5)
        tol_default = cfg.reversal_tol if isinstance(cfg.reversal_tol, float) else 1e-6
        reversal = _number("reversal_tol", b.get("reversal_tol", tol_default), low=1e-9, high=1.0)
        limits = {}
        for key, value in _table("constraints", b.get("constraints")).items():
            if key not in LIMITS:
                raise RequestError(
                    f"constraints.{key}: unknown; expected one of {', '.join(LIMITS)}"
                )
            if value is not None:
                v = _number(f"constraints.{key}", value)
                limits[key] = int(v) if LIMITS[key].limit.integer else v  # type: ignore[union-attr]
        try:
            constraints = Constraints.from_limits(limits)
        except ParameterError as exc:
            raise RequestError(f"constraints.{exc}", key=_field("constraints", exc)) from None
        nonlinear = b.get("nonlinear", False)
        if not isinstance(nonlinear, bool):
            raise RequestError(f"nonlinear = {nonlinear!r}: expected true or false")
        if nonlinear and cfg.physical is None:
            raise RequestError("nonlinear = true: the configuration has no physical drive")
        return Design(drive, link, step, band, reversal, constraints, nonlinear, physical)

    # ------------------------------------------------------------------ supersede

    def ticket(self, client: str | None) -> int:
        """A number for a request of ``client`` (a page's id) that arrives: a newer one of
        the same client supersedes it.  Requests without a client are never superseded."""
        if client is None:
            return 0
        with self._generation_lock:
            number = self._generations.pop(client, 0) + 1
            self._generations[client] = number
            while len(self._generations) > 1024:  # forget the oldest pages
                self._generations.popitem(last=False)
            return number

    def superseded(self, client: str | None, ticket: int) -> bool:
        """A newer request of the same client arrived while this one waited."""
        return client is not None and self._generations.get(client, ticket) != ticket

    # ------------------------------------------------------------------ the answers

    def setup(self) -> dict[str, Any]:
        """What the page needs to draw its controls."""
        cfg = self.config
        drive = {
            name: {
                "value": float(getattr(cfg.drive, name)),
                "unit": spec.unit,
                "label": spec.label,
                "low": spec.low,
                "high": spec.high,
            }
            for name, spec in DriveParameters.PARAMETERS.items()
        }
        scale = drive_scale(cfg.drive)
        kinds: dict[str, Any] = {}
        for kind, cls in LINK_TYPES.items():
            if cls.hydromechanical and not float(cfg.drive.m) > 0:
                continue
            try:
                bounds, fixed = search_space(cfg.drive, kind, realisable=True, scale=scale)
            except EhsdError:
                bounds, fixed = {}, {}
            if kind in _PD_KINDS and bounds:  # the sliders span the study's map of the drive
                r = self.ranges(cfg.drive)
                bounds = {**bounds, "k": r.map_k, "T": r.map_T}
            values = {n: (lo + hi) / 2 for n, (lo, hi) in bounds.items()} | dict(fixed)
            if kind == cfg.link.kind:
                values.update({k: float(v) for k, v in cfg.link.parameters().items()})  # type: ignore[arg-type]
            kinds[kind] = {
                "title": cls.title,
                "formula": cls.formula,
                "parameters": {
                    n: {
                        "unit": p.unit,
                        "label": p.label,
                        "low": p.low,
                        "high": p.high,
                        "default": _default(cls, n),
                    }
                    for n, p in cls.PARAMETERS.items()
                },
                "bounds": {n: [lo, hi] for n, (lo, hi) in bounds.items()},
                "fixed": fixed,
                "values": values,
            }
        return {
            "drive": drive,
            "kinds": kinds,
            "link": cfg.link.describe(),
            "step": cfg.step,
            "band": cfg.band,
            "reversal_tol": cfg.reversal_tol if isinstance(cfg.reversal_tol, float) else 1e-6,
            "constraints": Constraints().to_dict(),
            "physical": cfg.physical is not None,
            "units": display_units(cfg),
            "physical_parameters": None
            if cfg.physical is None
            else {
                name: {
                    "value": float(getattr(cfg.physical, name)),
                    "unit": spec.unit,
                    "label": spec.label,
                    "low": spec.low,
                    "high": spec.high,
                    "section": PHYSICAL_SECTIONS[name],
                }
                for name, spec in PhysicalDrive.PARAMETERS.items()
            },
        }

    def design(self, d: Design) -> dict[str, Any]:
        """The design's transient, figures, checks, margins, costs, Bode and poles."""
        t0 = time.perf_counter()
        opts: dict[str, Any] = {"step": d.step, "band": d.band, "reversal_tol": d.reversal_tol}
        q = step_quality(d.drive, d.link, **opts)
        base = self._base(d, opts)
        figures = q.record()
        stable = bool(q.stable)
        mg = margins(d.drive, d.link, points=MARGIN_POINTS).record()
        t = base["t"]
        ts = float(q.settling_time)
        if stable and math.isfinite(ts):
            t = np.linspace(0.0, max(1.6 * ts, float(t[-1]) * 0.5), SAMPLES)
        y = (
            step_response(d.drive, d.link, step=d.step, t=t).y
            if stable
            else np.full(t.size, np.nan)
        )
        # the uncorrected drive's, computed once per drive, drawn on this design's grids
        y0 = np.interp(t, base["dense_t"], base["y"])
        omega, mag, ph = bode_data(d.drive, d.link, OMEGA)
        mag0, ph0 = base["magnitude_db"], base["phase_deg"]
        lam = np.asarray(poles(d.drive, d.link).poles).ravel()
        lam = lam[~np.isnan(lam.real)]
        ramp = float(following_error(d.drive, d.link, rate=1.0)) if stable else math.nan
        costs = (
            correction_costs(
                d.drive, d.link, step=d.step, band=d.band, samples=4001, noise_points=801
            ).record()
            if stable
            else {}
        )
        figs: dict[str, Any] = {
            "phase_margin_deg": np.float64(mg["phase_margin_deg"] or np.nan),
            "gain_margin_db": np.float64(mg["gain_margin_db"] or np.nan),
            **link_figures(d.link, ()),
        }
        shortfalls = d.constraints.shortfalls(q, figs)
        checks = {k: bool(np.nan_to_num(v, nan=1.0) == 0) for k, v in shortfalls.items()}
        if not (stable and bool(q.settled)):  # no figures: no constraint of the step is met
            checks.update({k: False for k in checks if LIMITS[k].source == "step"})
        out: dict[str, Any] = {
            "figures": figures,
            "uncorrected": base["figures"],
            "margins": mg,
            "ramp_following_error": plain_value(ramp),
            "costs": {k: plain_value(v) for k, v in costs.items()},
            "checks": checks,
            "feasible": stable and bool(q.settled) and all(checks.values()),
            "response": {
                "t": t.tolist(),
                "y": plain_value(np.asarray(y, dtype=float).ravel()),
                "y_uncorrected": plain_value(np.asarray(y0, dtype=float).ravel()),
            },
            "bode": {
                "omega": np.asarray(omega).tolist(),
                "magnitude_db": plain_value(np.asarray(mag)),
                "phase_deg": plain_value(np.asarray(ph)),
                "magnitude_db_uncorrected": plain_value(np.asarray(mag0)),
                "phase_deg_uncorrected": plain_value(np.asarray(ph0)),
            },
            "poles": [[float(p.real), float(p.imag)] for p in lam],
            "link": d.link.describe(),
        }
        if d.nonlinear:
            out["nonlinear"] = self._nonlinear(d)
        out["ms"] = 1e3 * (time.perf_counter() - t0)
        return out

    def _base(self, d: Design, opts: dict[str, Any]) -> dict[str, Any]:
        """The uncorrected drive's figures, response (dense) and Bode diagram, cached."""
        key = json.dumps([d.drive.as_dict(), opts], sort_keys=True)
        if key in self._uncorrected:
            self._uncorrected.move_to_end(key)
            return self._uncorrected[key]
        t = default_time(d.drive, NoLink(), decay=8.0, samples=SAMPLES)
        dense = np.linspace(0.0, 4.0 * float(t[-1]), 16 * SAMPLES)
        _, mag, ph = bode_data(d.drive, NoLink(), OMEGA)
        out = {
            "figures": step_quality(d.drive, NoLink(), **opts).record(),
            "t": t,
            "dense_t": dense,
            "y": step_response(d.drive, NoLink(), step=d.step, t=dense).y,
            "magnitude_db": np.asarray(mag),
            "phase_deg": np.asarray(ph),
        }
        self._uncorrected[key] = out
        while len(self._uncorrected) > 16:
            self._uncorrected.popitem(last=False)
        return out

    def _nonlinear(self, d: Design) -> dict[str, Any]:
        from ehsd.compute.nonlinear import nonlinear_step

        physical = d.physical
        assert physical is not None
        if not d.link.nonlinear or d.link.entry == "drive":
            raise RequestError(f"link.type = {d.link.kind!r}: not in the nonlinear model")
        figures, response = nonlinear_step(physical, d.link, d.step, band=d.band, samples=SAMPLES)
        rec = dict(figures.item())
        assert response is not None
        return {
            "figures": {k: plain_value(v) for k, v in rec.items()},
            "t": np.asarray(response.t).ravel().tolist(),
            "y": plain_value(np.asarray(response.dy).ravel()),
        }

    def map(self, d: Design, body: Mapping[str, Any]) -> dict[str, Any]:
        """The (k, T) map of the real PD link's characters with its stability boundary,
        cached per drive, T_in and step settings."""
        t0 = time.perf_counter()
        T_in = _number("T_in", body.get("T_in", 0.0), low=0.0, high=1.0)
        axes = []
        for key in ("map_k", "map_T"):
            raw = body.get(key)
            if raw is None:  # the study's range of this drive, as the sliders
                r = self.ranges(d.drive)
                raw = [*(r.map_k if key == "map_k" else r.map_T), MAP_POINTS]
            if not isinstance(raw, list) or len(raw) != 3:
                raise RequestError(f"{key} = {raw!r}: expected [start, stop, points]")
            start = _number(f"{key}[0]", raw[0], low=0.0, high=1e3)
            stop = _number(f"{key}[1]", raw[1], low=0.0, high=1e3)
            n = raw[2]
            if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= 200 or stop <= start:
                raise RequestError(f"{key} = {raw!r}: expected start < stop and 2 to 200 points")
            axes.append((start, stop, n))
        if axes[0][2] * axes[1][2] > MAX_MAP:
            raise RequestError(
                f"map: {axes[0][2]} x {axes[1][2]} points: expected at most {MAX_MAP}"
            )
        key = json.dumps(
            [d.drive.as_dict(), T_in, d.step, d.band, d.reversal_tol, axes], sort_keys=True
        )
        if key in self._maps:
            self._maps.move_to_end(key)
            return {**self._maps[key], "ms": 1e3 * (time.perf_counter() - t0), "cached": True}
        k_axis = np.linspace(*axes[0][:2], axes[0][2])
        T_axis = np.linspace(*axes[1][:2], axes[1][2])
        grid = RealPD(k=k_axis[None, :], T=T_axis[:, None], T_in=T_in)
        q = step_quality(d.drive, grid, step=d.step, band=d.band, reversal_tol=d.reversal_tol)
        codes = np.vectorize(CHARACTERS.index)(np.asarray(q.character))
        limit = stability_limit(
            d.drive, "real-pd", "T", {"k": k_axis, "T_in": T_in}, start=axes[1][0], stop=axes[1][1]
        )
        out = {
            "k": k_axis.tolist(),
            "T": T_axis.tolist(),
            "character": codes.tolist(),
            "settling_time": plain_value(np.asarray(q.settling_time)),
            "boundary": plain_value(np.asarray(limit.limit)),
        }
        self._maps[key] = out
        while len(self._maps) > 8:
            self._maps.popitem(last=False)
        return {**out, "ms": 1e3 * (time.perf_counter() - t0), "cached": False}

    def tune(self, d: Design) -> dict[str, Any]:
        """``ehsd tune`` of the design's kind under its constraints."""
        kind = d.link.kind
        if not LINK_TYPES[kind].PARAMETERS:
            raise RequestError(f"link.type = {kind!r}: a kind with parameters to tune")
        bounds, fixed = search_space(d.drive, kind, realisable=True)
        inertia = type(d.link).inertia
        if inertia is not None:
            fixed = {**fixed, inertia: float(getattr(d.link, inertia))}
            bounds.pop(inertia, None)
        result = tune(
            d.drive,
            kind,
            constraints=d.constraints,
            bounds=bounds,
            fixed=fixed,
            step=d.step,
            band=d.band,
            reversal_tol=d.reversal_tol,
        )
        return result.to_dict()

    def choose(self, d: Design, body: Mapping[str, Any]) -> dict[str, Any]:
        """``ehsd choose`` under the design's constraints (the kinds given, or all)."""
        raw = body.get("kinds")
        kinds = tuple(LINK_TYPES)
        if raw is not None:
            if not isinstance(raw, list) or not raw or not all(k in LINK_TYPES for k in raw):
                raise RequestError(f"kinds = {raw!r}: expected a list of {', '.join(LINK_TYPES)}")
            kinds = tuple(raw)
        result = choose(
            d.drive,
            kinds=kinds,
            constraints=d.constraints,
            step=d.step,
            band=d.band,
            reversal_tol=d.reversal_tol,
        )
        return result.to_dict()

    def export(self, d: Design) -> dict[str, str]:
        """The design as a configuration (TOML), its figures (JSON) and its response (CSV)."""
        answer = self.design(d)
        lines = ["[drive]"]
        for name, unit in DRIVE_UNITS.items():
            number = float(getattr(d.drive, name))
            lines.append(f'{name} = "{number!r} {unit}"' if unit else f"{name} = {number!r}")
        lines += ["", "[link]", f'type = "{d.link.kind}"']
        for name, value in d.link.parameters().items():
            unit = d.link.UNITS[name]
            v = float(value)  # type: ignore[arg-type]
            lines.append(f'{name} = "{v!r} {unit}"' if unit else f"{name} = {v!r}")
        lines += ["", "[input]", f'step = "{d.step!r} V"', "", "[quality]"]
        lines += [f"band = {d.band!r}", f'reversal_tol = "{d.reversal_tol!r} m"']
        limits = d.constraints.limits()
        if limits:
            lines += ["", "[tune]"]
            lines += [f"{k} = {v!r}" for k, v in limits.items()]
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["t [s]", "y [m]", "y_uncorrected [m]"])
        r = answer["response"]
        for row in zip(r["t"], r["y"], r["y_uncorrected"], strict=True):
            w.writerow(row)
        figures = {k: answer[k] for k in ("figures", "margins", "costs", "checks", "link")}
        return {
            "toml": "\n".join(lines) + "\n",
            "json": json.dumps(figures, indent=2, allow_nan=False) + "\n",
            "csv": buf.getvalue(),
        }


def _default(cls: type[Link], name: str) -> float | None:
    import dataclasses

    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        if f.name == name and f.default is not dataclasses.MISSING:
            return float(f.default)
    return None
