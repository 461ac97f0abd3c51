r"""The structural scheme of Fig. 3, realised block by block in state space.

Signal path (deviations from an operating point, SI units)::

    U ─(+)→ e → k_eb → W_c → 1/(T_cw s+1) → k_Qi/(T_2a² s²+T_1a s+1) → Q ─┐
      −↑                                                                  │
       └── k_fb ←── y ←── 1/(F s (T_c² s²+2ζ_c T_c s+1)) ←────────────────┘

Each block has its own small realisation with physical states; blocks are connected by
:func:`series` and the loop is closed by :func:`feedback`.  The states of the closed loop
are, in order: the link's states, the control-winding current ``i`` [A], the amplifier's
flow per unit area ``q = Q/F`` [m/s] and ``q_d = T_2a·dq/dt`` [m/s], the piston velocity
``v`` [m/s] and ``v_d = T_c·dv/dt`` [m/s], and the piston displacement ``y`` [m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ehsd.model.links import FeedbackBlock, Link, LinkRealisation
from ehsd.model.parameters import DriveParameters
from ehsd.model.records import FloatArray, batch_shape

__all__ = [
    "StateSpace",
    "closed_loop",
    "feedback",
    "forward_path",
    "injection_column",
    "series",
    "signal_row",
    "structure_groups",
]


@dataclass(frozen=True, eq=False)
class StateSpace:
    """A flat batch of SISO systems ``x' = A x + B u``, ``y = C x + D u``.

    Shapes: ``A`` (N, n, n), ``B`` (N, n), ``C`` (N, n), ``D`` (N,); ``states`` names the
    n states.
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray
    states: tuple[str, ...]

    @property
    def order(self) -> int:
        """Number of states."""
        return int(self.A.shape[-1])

    def row(self, state: str) -> FloatArray:
        """Output row (N, n) that selects one named state."""
        c = np.zeros((self.A.shape[0], self.order))
        c[:, self.states.index(state)] = 1.0
        return c


def series(first: StateSpace, second: StateSpace) -> StateSpace:
    """``second ∘ first``: the output of ``first`` drives ``second``."""
    return _series(first, second)


def _series(*blocks: StateSpace) -> StateSpace:
    """``blocks[-1] ∘ … ∘ blocks[0]`` (two blocks or more): each block's output drives the
    next, assembled at once (:func:`series` of the blocks from the first, with the same
    products).

    Block ``j`` is driven by ``y_{j-1} = c x + d u``, the output of the chain before it
    (``c``, ``d`` carried along): it adds ``B_j c`` below its diagonal block ``A_j``,
    ``B_j d`` to the input column, and makes the chain's output ``[D_j c, C_j]``,
    ``D_j d``.
    """
    N = max(b.A.shape[0] for b in blocks)
    n = sum(b.order for b in blocks)
    A = np.zeros((N, n, n))
    B = np.empty((N, n))
    first = blocks[0]
    o = first.order
    if o:
        A[:, :o, :o] = first.A
        B[:, :o] = first.B
    c, d = first.C, first.D
    for block in blocks[1:]:
        m = block.order
        A[:, o : o + m, o : o + m] = block.A
        if o:
            A[:, o : o + m, :o] = block.B[:, :, None] * c[:, None, :]
        B[:, o : o + m] = block.B * d[:, None]
        out = np.empty((N, o + m))
        if o:
            out[:, :o] = block.D[:, None] * c
        out[:, o:] = block.C
        c, d = out, block.D * d
        o += m
    return StateSpace(A, B, c, d, sum((b.states for b in blocks), ()))


def feedback(forward: StateSpace, gain: FloatArray) -> StateSpace:
    """Close ``forward`` (strictly proper) by negative feedback through ``gain``.

    The input of the result is the reference ``U``; ``forward`` is driven by
    ``U - gain·y``.
    """
    if (forward.D != 0).any():
        from ehsd.errors import ParameterError

        raise ParameterError("forward path", "a feed-through D != 0", "a strictly proper path")
    A = forward.A - gain[:, None, None] * forward.B[:, :, None] * forward.C[:, None, :]
    return StateSpace(A, forward.B.copy(), forward.C.copy(), forward.D.copy(), forward.states)


def _gain(k: FloatArray) -> StateSpace:
    n = k.size
    return StateSpace(np.zeros((n, 0, 0)), np.zeros((n, 0)), np.zeros((n, 0)), k, ())


def _link_and_winding(link: LinkRealisation, T_cw: FloatArray) -> StateSpace:
    r"""Correcting link in series with the control winding :math:`1/(T_{cw}s+1)`.

    The link's derivative feed-through :math:`E\dot u` (ideal PD) is absorbed by the
    winding: with :math:`\xi = i - (E/T_{cw})u` the pair is proper, and the winding current
    is :math:`i = \xi + (E/T_{cw})u` (it jumps on a step of ``u`` when ``E > 0``).
    """
    m = link.A.shape[-1]
    N = T_cw.size
    if link.A.shape[0] != N:
        link = LinkRealisation(
            *(np.broadcast_to(a, (N, *np.shape(a)[1:])) for a in link)  # NoLink: a batch of one
        )
    A = np.zeros((N, m + 1, m + 1))
    if m:
        A[:, :m, :m] = link.A
        A[:, m, :m] = link.C / T_cw[:, None]
    A[:, m, m] = -1.0 / T_cw
    e_over = link.E / T_cw
    B = np.concatenate([link.B, ((link.D - e_over) / T_cw)[:, None]], axis=1)
    C = np.zeros((N, m + 1))
    C[:, m] = 1.0
    names = (*(f"link{j}" for j in range(m)), "i")
    # with E > 0 the state is xi = i - (E/T_cw) u; the output row adds the jump back
    return StateSpace(A, B, C, e_over.copy(), names)


def _amplifier(g: FloatArray, T_2a: FloatArray, T_1a: FloatArray) -> StateSpace:
    """Electrohydraulic amplifier ``q = Q/F = (k_Qi/F)/(T_2a² s² + T_1a s + 1) · i``."""
    N = g.size
    A = np.zeros((N, 2, 2))
    A[:, 0, 1] = 1.0 / T_2a
    A[:, 1, 0] = -1.0 / T_2a
    A[:, 1, 1] = -T_1a / T_2a**2
    B = np.zeros((N, 2))
    B[:, 1] = g / T_2a
    C = np.zeros((N, 2))
    C[:, 0] = 1.0
    return StateSpace(A, B, C, np.zeros(N), ("q", "q_d"))


def _cylinder(T_c: FloatArray, zeta_c: FloatArray) -> StateSpace:
    """Hydraulic cylinder ``y = 1/(s (T_c² s² + 2ζ_c T_c s + 1)) · q``."""
    N = T_c.size
    A = np.zeros((N, 3, 3))
    A[:, 0, 1] = 1.0 / T_c
    A[:, 1, 0] = -1.0 / T_c
    A[:, 1, 1] = -2.0 * zeta_c / T_c
    A[:, 2, 0] = 1.0
    B = np.zeros((N, 3))
    B[:, 1] = 1.0 / T_c
    C = np.zeros((N, 3))
    C[:, 2] = 1.0
    return StateSpace(A, B, C, np.zeros(N), ("v", "v_d", "y"))


def _plant(drive: dict[str, FloatArray]) -> tuple[StateSpace, StateSpace]:
    """The drive's blocks after the control winding: the amplifier and the cylinder."""
    return (
        _amplifier(drive["k_Qi"] / drive["F"], drive["T_2a"], drive["T_1a"]),
        _cylinder(drive["T_c"], drive["zeta_c"]),
    )


def _kept_plant(drive: DriveParameters) -> tuple[StateSpace, StateSpace]:
    """:func:`_plant` of a single drive, kept by the record (read-only): a tuner closes
    the loop of one drive with design after design."""

    def make() -> tuple[StateSpace, StateSpace]:
        blocks = _plant(drive.flat())
        for block in blocks:
            for a in (block.A, block.B, block.C, block.D):
                a.setflags(write=False)
        return blocks

    return drive._derived("plant", make)


def _chain(
    drive: dict[str, FloatArray], link: LinkRealisation, plant: tuple[StateSpace, ...]
) -> StateSpace:
    return _series(_gain(drive["k_eb"]), _link_and_winding(link, drive["T_cw"]), *plant)


def forward_path(drive: dict[str, FloatArray], link: LinkRealisation) -> StateSpace:
    """Open chain from the error voltage ``e`` to the displacement ``y`` (flat batch)."""
    return _chain(drive, link, _plant(drive))


def closed_loop(drive: DriveParameters, link: Link) -> StateSpace:
    """Closed-loop realisation from ``ΔU`` [V] to ``Δy`` [m] of a flat batch of designs.

    ``drive`` and ``link`` broadcast together; the link must have one structure (see
    :meth:`ehsd.Link.structure`).  The result has ``N = broadcast size`` systems.

    Examples
    --------
    >>> from ehsd import preset, RealPD
    >>> sys = closed_loop(preset("paper"), RealPD(k=6, T=0.04))
    >>> sys.order, sys.states
    (6, ('i', 'q', 'q_d', 'v', 'v_d', 'y'))
    """
    drive = link.drive_for(drive)  # a correction that changes the drive's own blocks
    shape = batch_shape(drive.shape, link.shape)
    d = drive.flat(shape)
    if link.shape == shape and len(shape) <= 1:
        flat = link  # its own flat arrays are the batch's already
    else:
        flat = link.take(np.arange(math.prod(shape)), shape)
    plant = _kept_plant(drive) if shape == () else _plant(d)
    forward = _chain(d, flat.realise(), plant)
    extra = flat.feedback_block(d)
    if extra is None:
        return feedback(forward, d["k_fb"])
    return _feedback_with(forward, d, extra)


def _feedback_with(forward: StateSpace, d: dict[str, FloatArray], fb: FeedbackBlock) -> StateSpace:
    r"""Close the loop through the gauge ``k_fb`` and an additional feedback ``fb``.

    The electronic block sees :math:`e = U - k_{fb}y`; the feedback
    :math:`u_f = C_z z + D_z s`, :math:`z' = A_z z + B_z s` of the signal ``s`` (a row of
    the cylinder's states: velocity ``v``, acceleration :math:`\dot v = v_d/T_c`, load
    pressure :math:`p_L = m v_d/(F T_c)`) joins at its point: subtracted from ``e``
    (``"input"``), from the current the amplifier sees as :math:`k_{eb}u_f`
    (``"current"``), or from the flow into the cylinder (``"flow"``, :math:`u_f` in m³/s).
    """
    N, n, m = forward.A.shape[0], forward.order, fb.A.shape[-1]
    sig = signal_row(forward, d, fb.signal)
    inject = injection_column(forward, d, fb.point)
    A = np.zeros((N, n + m, n + m))
    Bf = forward.B[:, :, None]
    A[:, :n, :n] = (
        forward.A
        - Bf * (d["k_fb"][:, None] * forward.C)[:, None, :]
        - inject[:, :, None] * (fb.D[:, None] * sig)[:, None, :]
    )
    A[:, :n, n:] = -inject[:, :, None] * fb.C[:, None, :]
    A[:, n:, :n] = fb.B[:, :, None] * sig[:, None, :]
    A[:, n:, n:] = fb.A
    B = np.concatenate([forward.B, np.zeros((N, m))], axis=1)
    C = np.concatenate([forward.C, np.zeros((N, m))], axis=1)
    names = (*forward.states, *(f"fb{j}" for j in range(m)))
    return StateSpace(A, B, C, forward.D.copy(), names)


def signal_row(forward: StateSpace, d: dict[str, FloatArray], signal: str) -> FloatArray:
    r"""The row (N, n) of a measured signal over the forward path's states, without load
    force: ``"velocity"`` :math:`v`, ``"acceleration"`` :math:`v_d/T_c`, ``"pressure"``
    :math:`p_L = m\,v_d/(F T_c)` (:meth:`ehsd.DriveParameters.hydraulics`)."""
    if signal == "velocity":
        return forward.row("v")
    if signal == "acceleration":
        return forward.row("v_d") / d["T_c"][:, None]
    if signal == "pressure":
        return forward.row("v_d") * (d["m"] / (d["F"] * d["T_c"]))[:, None]
    raise ValueError(f"unknown feedback signal {signal!r}")


def injection_column(forward: StateSpace, d: dict[str, FloatArray], point: str) -> FloatArray:
    """The column (N, n) through which a unit of feedback ``u_f`` enters the forward
    path's state equation (with a minus sign) at ``point``."""
    if point == "input":
        return forward.B
    col = np.zeros_like(forward.B)
    if point == "current":  # the amplifier's input, i - k_eb u_f
        g = d["k_Qi"] / d["F"]
        col[:, forward.states.index("q_d")] = d["k_eb"] * g / d["T_2a"]
    elif point == "flow":  # the cylinder's input q = Q/F
        col[:, forward.states.index("v_d")] = 1.0 / (d["F"] * d["T_c"])
    else:
        raise ValueError(f"unknown injection point {point!r}")
    return col


def structure_groups(
    drive: DriveParameters, link: Link
) -> tuple[tuple[int, ...], list[tuple[np.ndarray, DriveParameters, Link]]]:
    """Split a broadcast batch into groups of one realisation structure.

    Returns the broadcast shape and a list of ``(flat_indices, drive_subset, link_subset)``;
    with a single structure the subsets are the records themselves (broadcasting to the
    whole batch, flat order = ``flat_indices``).
    """
    shape = batch_shape(drive.shape, link.shape)
    size = math.prod(shape)
    if size <= 1:  # a single design has a single structure
        return shape, [(np.arange(size), drive, link)]
    codes = np.broadcast_to(link.structure(), shape).ravel()
    if np.all(codes == codes[0]):
        # one structure: the records themselves, in broadcast order
        return shape, [(np.arange(codes.size), drive, link)]
    groups = []
    for code in np.unique(codes):
        idx = np.flatnonzero(codes == code)
        groups.append((idx, drive.take(idx, shape), link.take(idx, shape)))
    return shape, groups
