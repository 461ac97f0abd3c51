r"""What a correction costs: stiffness against a load force, the valve's current and flow,
gauge noise.

The paper weighs its corrections in words — "constant leakage reduces the following
accuracy", "additional feedback must not react to the steady speed", electronic devices
"can cause interference that distorts the control signals".  This module measures those
costs on the closed loop of :mod:`ehsd.model.scheme`, with two more inputs beside the
control voltage :math:`\Delta U`:

* a load force :math:`F_L` [N] against the piston, :math:`F p_L = m\dot v + F_L` (it
  enters the velocity's equation as :math:`-F_L/m`; the load pressure is
  :math:`p_L = m v_d/(F T_c)` with the load force as without it);
* the feedback gauge's noise :math:`n` [m], added to the measured position.

and three more outputs: the current the valve's amplifier sees, the valve's flow
:math:`Q = F q` and the load pressure.

The figures (per design, batched):

* static stiffness :math:`S = -\Delta F_L/\Delta y` [N/m] (the loop's DC gain from the load
  force; a closed form for each kind stands in ``tests/test_hydraulic.py``);
* the response to a step load force: its peak deflection, the final deflection and the
  recovery time (the last time the deflection is farther than ``band`` of its peak from
  its final value);
* the peak current and flow on the configured step of the control voltage;
* the RMS valve current per RMS gauge noise, for white noise over ``[0, B]`` Hz;
* the link's noise gain: its high-frequency gain :math:`|W_c(j\infty)|`, the factor by
  which it passes the gauge's fast noise (a real PD: :math:`T/T_{in}`; an ideal PD:
  infinite), or its static gain where that is larger (a lag).

Responses are exact at the samples (the matrix exponential of the compiled kernel of
:func:`ehsd.compute.simulation.forced_response`) on a grid of :data:`SAMPLES` samples; a
peak is refined by the parabola through its three samples.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ehsd.compute.kernels import grid_response
from ehsd.compute.simulation import design_spans
from ehsd.errors import ParameterError
from ehsd.model.links import Link
from ehsd.model.parameters import DriveParameters
from ehsd.model.records import FloatArray
from ehsd.model.scheme import (
    closed_loop,
    forward_path,
    injection_column,
    signal_row,
    structure_groups,
)
from ehsd.model.transfer import poles

__all__ = [
    "COST_UNITS",
    "LOAD_STEP",
    "NOISE_BANDWIDTH",
    "SAMPLES",
    "TYPICAL_I_MAX",
    "Costs",
    "LoopIO",
    "correction_costs",
    "high_frequency_gain",
    "loop_io",
    "noise_gain",
    "static_stiffness",
]

#: Load-force step of the load response unless another is given [N] (the response is
#: linear: its deflections scale with it).
LOAD_STEP = 1000.0
#: Bandwidth of the gauge's white noise unless another is given [Hz].
NOISE_BANDWIDTH = 1000.0
#: Samples of the responses whose peaks and recovery are measured.
SAMPLES = 20001
#: Frequencies over the noise band (trapezoidal rule on a uniform grid).
NOISE_POINTS = 4001

#: The largest current of a typical servo valve [A] (rated currents run from a few mA to
#: about 1 A; the paper's ``k_Qi`` is per ampere): what a linear drive without physical
#: sections is held against, with the flow ``k_Qi·TYPICAL_I_MAX`` it gives.
TYPICAL_I_MAX = 1.0

#: Each figure of :class:`Costs` with its display unit and the factor from SI to it.
COST_UNITS: dict[str, tuple[str, float]] = {
    "static_stiffness": ("N/µm", 1e-6),
    "load_peak_deflection": ("µm", 1e6),
    "load_final_deflection": ("µm", 1e6),
    "load_recovery_time": ("ms", 1e3),
    "valve_peak_current": ("A", 1.0),
    "valve_peak_flow": ("L/min", 6e4),
    "noise_current": ("mA/µm", 1e-3),
    "noise_gain": ("", 1.0),
}


@dataclass(frozen=True, eq=False)
class LoopIO:
    """The closed loop with three inputs and four outputs, a flat batch.

    ``A`` (N, n, n); ``B`` (N, n, 3), columns: the control voltage ΔU [V], the load force
    F_L [N], the gauge's noise [m]; ``C`` (N, 4, n) and ``D`` (N, 4, 3), rows: the
    displacement y [m], the current the valve's amplifier sees [A], the valve's flow Q
    [m³/s], the load pressure p_L [Pa] (NaN rows without a mass).
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray
    states: tuple[str, ...]

    INPUTS = ("U", "F_L", "noise")
    OUTPUTS = ("y", "current", "flow", "pressure")

    def system(self, inp: str, out: str) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``(A, b, c, d)`` from one input to one output."""
        i, o = self.INPUTS.index(inp), self.OUTPUTS.index(out)
        return self.A, self.B[:, :, i], self.C[:, o, :], self.D[:, o, i]


def loop_io(drive: DriveParameters, link: Link) -> LoopIO:
    """The closed loop of a flat batch of one structure (:func:`ehsd.closed_loop`), with the
    load force and the gauge's noise as inputs and the valve's current, flow and the load
    pressure as outputs (:class:`LoopIO`)."""
    ss = closed_loop(drive, link)
    changed = link.drive_for(drive)
    shape = np.broadcast_shapes(changed.shape, link.shape)
    d = changed.flat(shape)
    N = int(np.prod(shape, dtype=np.int64))
    flat = link.take(np.arange(N), shape)
    real = flat.realise()
    forward = forward_path(d, real)
    fb = flat.feedback_block(d)
    nf, n = forward.order, ss.order
    has_mass = np.all(d["m"] > 0)
    inv_m = np.where(d["m"] > 0, 1.0 / np.where(d["m"] > 0, d["m"], 1.0), np.nan)

    def pad(row: FloatArray) -> FloatArray:
        return np.concatenate([row, np.zeros((N, n - row.shape[1]))], axis=1)

    B = np.zeros((N, n, 3))
    D = np.zeros((N, 4, 3))
    B[:, :, 0] = ss.B
    B[:, ss.states.index("v"), 1] = -inv_m
    B[:, :nf, 2] = -d["k_fb"][:, None] * forward.B
    # u_f over the loop's states, and its feed-through from the load force (acceleration)
    uf = np.zeros((N, n))
    uf_load = np.zeros(N)
    inject = np.zeros((N, nf))
    if fb is not None:
        sig = signal_row(forward, d, fb.signal)
        uf = np.concatenate([fb.D[:, None] * sig, fb.C], axis=1)
        inject = injection_column(forward, d, fb.point)
        if fb.signal == "acceleration":  # v' = v_d/T_c - F_L/m
            uf_load = -fb.D * inv_m
            B[:, :nf, 1] -= inject * uf_load[:, None]
            B[:, nf:, 1] += fb.B * -inv_m[:, None]
    # the error the electronic block sees: e = U - k_fb (y + noise) [- u_f]
    e_row = -d["k_fb"][:, None] * ss.C
    e_in = np.stack([np.ones(N), np.zeros(N), -d["k_fb"]], axis=1)
    if fb is not None and fb.point == "input":
        e_row = e_row - uf
        e_in[:, 1] -= uf_load
    # the current: the winding's state (i - (E/T_cw) k_eb e with an ideal PD's feed-through)
    jump = (np.broadcast_to(real.E, (N,)) / d["T_cw"]) * d["k_eb"]
    i_row = pad(forward.row("i")) + jump[:, None] * e_row
    i_in = jump[:, None] * e_in
    if fb is not None and fb.point == "current":
        i_row = i_row - d["k_eb"][:, None] * uf
        i_in[:, 1] -= d["k_eb"] * uf_load
    C = np.stack(
        [
            ss.C,
            i_row,
            pad(forward.row("q") * d["F"][:, None]),
            pad(signal_row(forward, d, "pressure")) if has_mass else np.full((N, n), np.nan),
        ],
        axis=1,
    )
    D[:, 1, :] = i_in
    return LoopIO(ss.A, B, C, D, ss.states)


def high_frequency_gain(link: Link) -> FloatArray:
    r"""The link's gain at high frequency, :math:`\lim_{\omega\to\infty}|W_c(j\omega)|`:
    the factor by which it passes the gauge's fast noise to the winding.

    Infinite for an improper link (the ideal PD), the ratio of the leading coefficients for
    a proper one (a real PD: :math:`T/T_{in}`), 0 for a strictly proper one.

    Examples
    --------
    >>> from ehsd import RealPD
    >>> float(high_frequency_gain(RealPD(k=6, T=0.04, T_in=1e-4)))
    400.0
    """
    num, den = link.polynomials()
    num = num.reshape(-1, num.shape[-1])
    den = den.reshape(-1, den.shape[-1])
    rows = np.arange(num.shape[0])
    # the leading (first nonzero) coefficient of every row, and the degree it gives
    lead_n = np.argmax(num != 0, axis=1)
    lead_d = np.argmax(den != 0, axis=1)
    deg_n = num.shape[1] - 1 - lead_n
    deg_d = den.shape[1] - 1 - lead_d
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.abs(num[rows, lead_n] / den[rows, lead_d])
    out = np.where(deg_n > deg_d, np.inf, np.where(deg_n == deg_d, ratio, 0.0))
    out[~np.any(num != 0, axis=1)] = 0.0  # a zero numerator: no gain at all
    return out.reshape(link.shape) if link.shape else np.float64(out[0])  # type: ignore[return-value]


def noise_gain(link: Link) -> FloatArray:
    r"""The largest gain the link has for the gauge's noise: the larger of
    :func:`high_frequency_gain` and its static gain :math:`|W_c(0)|` (where finite).

    For the links of ehsd, whose gain is monotone in frequency, this is the largest gain
    at any frequency but the low ones of an integrator: a real PD's :math:`T/T_{in}`, a
    lead-lag's :math:`kT_1/T_2`, a lag's (or a proportional link's) :math:`k`, a PID's
    :math:`k_p + k_d/T_f`.

    Examples
    --------
    >>> from ehsd import RealPD, Lag
    >>> float(noise_gain(RealPD(k=6, T=0.04, T_in=1e-4))), float(noise_gain(Lag(k=2, T=0.1)))
    (400.0, 2.0)
    """
    high = np.asarray(high_frequency_gain(link), dtype=float)
    num, den = link.polynomials()
    with np.errstate(divide="ignore", invalid="ignore"):
        static = np.abs(num[..., -1] / den[..., -1])
    static = np.where(np.isfinite(static), static, 0.0)
    out = np.maximum(high, np.broadcast_to(static, np.shape(high)))
    return out if np.ndim(out) else np.float64(out)  # type: ignore[return-value]


def static_stiffness(drive: DriveParameters, link: Link) -> FloatArray:
    r"""Static stiffness :math:`S = -\Delta F_L/\Delta y` [N/m] of each design against a load
    force (the closed loop's DC gain from :math:`F_L` to :math:`y`); NaN for unstable
    designs, ``inf`` where the loop holds its position against any force (an integrator in
    the link).

    Parameters
    ----------
    drive, link
        The designs; their shapes broadcast together (the drive needs its mass,
        :attr:`ehsd.DriveParameters.m`; NaN without it).

    Examples
    --------
    >>> from ehsd import preset, RealPD
    >>> d = preset("paper")
    >>> S = float(static_stiffness(d, RealPD(k=6, T=0.04)))
    >>> round(S * 1e-6, 2)   # N/µm: F² D k/K_ce = D k m/(2 ζ_c T_c)
    33.76
    """
    out: FloatArray = _by_structure(drive, link, _stiffness)
    return out


def _stiffness(io: LoopIO) -> FloatArray:
    A, b, c, d = io.system("F_L", "y")
    x = np.linalg.solve(A, b[..., None])[..., 0]
    g = d - np.einsum("ni,ni->n", c, x)  # DC gain y/F_L (NaN without a mass)
    with np.errstate(divide="ignore"):
        out: FloatArray = np.where(np.abs(g) > 0, -1.0 / g, np.where(np.isnan(g), np.nan, np.inf))
    return out


def _by_structure(drive: DriveParameters, link: Link, fn: Any) -> Any:
    shape, groups = structure_groups(drive, link)
    size = int(np.prod(shape, dtype=np.int64))
    out = np.full(size, np.nan)
    stable = np.asarray(poles(drive, link).stable).ravel()
    for idx, d, lk in groups:
        out[idx] = fn(loop_io(d, lk))
    out[~stable] = np.nan
    return out.reshape(shape) if shape else np.float64(out[0])


@dataclass(frozen=True, eq=False)
class Costs:
    """What each design of a batch costs (:func:`correction_costs`); arrays of the batch's
    shape, SI units.

    Attributes
    ----------
    static_stiffness
        Static stiffness against a load force [N/m].
    load_peak_deflection
        Largest deflection under the step load force :attr:`load_step` [m] (> 0: against
        the force).
    load_final_deflection
        Its final deflection, :attr:`load_step`/:attr:`static_stiffness` [m].
    load_recovery_time
        Recovery time [s]: the last time the deflection is farther than :attr:`band` of
        :attr:`load_peak_deflection` from :attr:`load_final_deflection`.
    valve_peak_current
        Largest current the valve's amplifier sees on the step :attr:`step` [A].
    valve_peak_flow
        Largest valve flow on the step [m³/s].
    noise_current
        RMS valve current per RMS gauge noise, white over :attr:`noise_bandwidth` [A/m].
    noise_gain
        The link's largest gain for the gauge's noise (:func:`noise_gain`) [-].
    """

    static_stiffness: FloatArray
    load_peak_deflection: FloatArray
    load_final_deflection: FloatArray
    load_recovery_time: FloatArray
    valve_peak_current: FloatArray
    valve_peak_flow: FloatArray
    noise_current: FloatArray
    noise_gain: FloatArray
    step: float
    load_step: float
    band: float
    noise_bandwidth: float

    FIGURES = (
        "static_stiffness",
        "load_peak_deflection",
        "load_final_deflection",
        "load_recovery_time",
        "valve_peak_current",
        "valve_peak_flow",
        "noise_current",
        "noise_gain",
    )

    def record(self, index: int | tuple[int, ...] = ()) -> dict[str, Any]:
        """One design's costs as floats, SI (NaN: not defined, ``inf`` kept: an
        integrator's stiffness, an ideal PD's noise gain), and the settings."""
        out: dict[str, Any] = {
            name: float(np.asarray(getattr(self, name))[index]) for name in self.FIGURES
        }
        out.update(
            step=self.step,
            load_step=self.load_step,
            band=self.band,
            noise_bandwidth=self.noise_bandwidth,
        )
        return out


def correction_costs(
    drive: DriveParameters,
    link: Link,
    *,
    step: float = 27.0,
    load_step: float = LOAD_STEP,
    band: float = 0.02,
    noise_bandwidth: float = NOISE_BANDWIDTH,
    samples: int = SAMPLES,
    noise_points: int = NOISE_POINTS,
) -> Costs:
    """What each design costs: stiffness, the load step, current and flow, noise.

    Parameters
    ----------
    drive, link
        The designs (broadcast together); the load figures need the drive's mass
        (:attr:`ehsd.DriveParameters.m`; NaN without it).
    step
        Step of the control voltage [V] for the peak current and flow.
    load_step
        Step of the load force [N] for the load response.
    band
        Fraction of the peak deflection that ends the recovery.
    noise_bandwidth
        Bandwidth of the gauge's white noise [Hz].
    samples, noise_points
        Samples of the responses and frequencies of the noise integral (fewer: faster,
        for an interactive view; the peaks' relative error grows as the cube of the step).

    Examples
    --------
    >>> from ehsd import preset, RealPD
    >>> c = correction_costs(preset("paper"), RealPD(k=6, T=0.04, T_in=1e-4))
    >>> round(float(c.noise_gain)), round(float(c.valve_peak_current), 1)
    (400, 219.8)
    """
    for key, value in (("load_step", load_step), ("noise_bandwidth", noise_bandwidth)):
        if not (np.isfinite(value) and value > 0):
            raise ParameterError(key, value, "a finite number > 0")
    if not (np.isfinite(step) and step != 0):
        raise ParameterError("step", step, "a finite, non-zero voltage")
    if not 0 < band < 1:
        raise ParameterError("band", band, "a fraction in (0, 1)")
    for key, n in (("samples", samples), ("noise_points", noise_points)):
        if isinstance(n, bool) or not isinstance(n, int) or not 101 <= n <= 1_000_001:
            raise ParameterError(key, n, "a whole number from 101 to 1000001")
    shape, groups = structure_groups(drive, link)
    size = int(np.prod(shape, dtype=np.int64))
    stable = np.asarray(poles(drive, link).stable).ravel()
    cols = {name: np.full(size, np.nan) for name in Costs.FIGURES}
    spans = design_spans(drive, link, decay=12.0)
    freqs = np.linspace(0.0, noise_bandwidth, noise_points)
    for idx, d, lk in groups:
        io = loop_io(d, lk)
        ok = stable[idx]
        h = spans[idx] / (samples - 1)  # each design on its own grid
        cols["static_stiffness"][idx] = _stiffness(io)
        # the load step: deflection against the force is positive
        y = _responses(io, "F_L", ("y",), h, samples)[:, 0] * (-load_step)
        peak, _ = _peak(y, h)
        final = load_step * (1.0 / cols["static_stiffness"][idx])
        cols["load_peak_deflection"][idx] = peak
        cols["load_final_deflection"][idx] = final
        off = np.abs(y - final[:, None]) > band * np.abs(peak)[:, None]
        # the first sample after the last one off the band
        last = samples - 1 - np.argmax(off[:, ::-1], axis=1)
        after = np.minimum(last + 1, samples - 1) * h
        recovered = np.where(off.any(axis=1), after, 0.0)
        defined = np.isfinite(final) & np.isfinite(peak)  # no mass: no load response
        cols["load_recovery_time"][idx] = np.where(defined, recovered, np.nan)
        # the valve on the step of the control voltage
        valve = _responses(io, "U", ("current", "flow"), h, samples) * step
        cols["valve_peak_current"][idx] = _peak(np.abs(valve[:, 0]), h)[0]
        cols["valve_peak_flow"][idx] = _peak(np.abs(valve[:, 1]), h)[0]
        cols["noise_current"][idx] = _noise(io, freqs)
        for name in cols:
            if name != "noise_gain":
                cols[name][idx[~ok]] = np.nan
    cols["noise_gain"] = np.broadcast_to(noise_gain(link), shape).ravel().astype(float)

    def r(a: FloatArray) -> FloatArray:
        return a.reshape(shape)

    return Costs(
        **{name: r(v) for name, v in cols.items()},
        step=float(step),
        load_step=float(load_step),
        band=float(band),
        noise_bandwidth=float(noise_bandwidth),
    )


def _responses(
    io: LoopIO, inp: str, outputs: tuple[str, ...], h: FloatArray, samples: int
) -> FloatArray:
    """Responses (N, len(outputs), samples) to a unit step of ``inp`` on each design's
    grid of step ``h`` (exact at the samples, feed-through included)."""
    A, b, _, _ = io.system(inp, outputs[0])
    rows = [io.OUTPUTS.index(o) for o in outputs]
    C = np.ascontiguousarray(io.C[:, rows, :])
    N = A.shape[0]
    out = np.empty((N, len(rows), samples))
    grid_response(
        np.ascontiguousarray(A),
        np.ascontiguousarray(b),
        C,
        np.ascontiguousarray(h),
        np.ones((N, samples)),
        out,
    )
    d = io.D[:, rows, io.INPUTS.index(inp)]
    out += d[:, :, None]
    return out


def _peak(y: FloatArray, h: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Largest value of each row and its time (row ``j`` sampled every ``h[j]``), refined
    by the parabola through the largest sample and its neighbours."""
    k = np.argmax(y, axis=1)
    rows = np.arange(y.shape[0])
    peak = y[rows, k].copy()
    dx = np.zeros(y.shape[0])
    inner = (k > 0) & (k < y.shape[1] - 1)
    if np.any(inner):
        ki = k[inner]
        ri = rows[inner]
        y0, y1, y2 = y[ri, ki - 1], y[ri, ki], y[ri, ki + 1]
        curv = y0 - 2 * y1 + y2
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(curv < 0, 0.5 * (y0 - y2) / curv, 0.0)
        peak[inner] = y1 - 0.25 * (y0 - y2) * step
        dx[inner] = step
    return peak, (k + dx) * h


def _noise(io: LoopIO, freqs: FloatArray) -> FloatArray:
    r"""RMS of the valve current per RMS of white gauge noise over ``[0, B]``:
    :math:`\sqrt{\frac{1}{B}\int_0^B |T_{ni}(j2\pi f)|^2 df}` [A/m]."""
    A, b, c, d = io.system("noise", "current")
    N, n = A.shape[0], A.shape[1]
    s = 2j * np.pi * freqs
    eye = np.eye(n)
    power = np.empty((N, freqs.size))
    for chunk in range(0, freqs.size, 512):
        sc = s[chunk : chunk + 512]
        M = sc[None, :, None, None] * eye - A[:, None, :, :]
        x = np.linalg.solve(M, np.broadcast_to(b[:, None, :, None], (*M.shape[:3], 1)))[..., 0]
        T = np.einsum("ni,nfi->nf", c, x) + d[:, None]
        power[:, chunk : chunk + 512] = np.abs(T) ** 2
    band = freqs[-1] - freqs[0]
    mean = np.trapezoid(power, freqs, axis=1) / band
    out: FloatArray = np.sqrt(mean)
    return out
