"""The single design's shortcuts give the batch's numbers, bit for bit.

One design is a batch of one, but its path through the core is shorter: a record keeps
its broadcast shape and, for a single design, its flat row; a single drive keeps its
:math:`P(s)` and its amplifier and cylinder blocks; ``closed_loop`` uses a flat link as it
is; a design of one structure skips the split by structure; the polynomial products skip
the loop for a constant factor; ``step_quality`` hands one kernel call's slots over as
they are.  These tests hold every shortcut to the general path: the figures, poles,
polynomials and responses of each design alone equal exactly those of the same design
inside a batch (where none of the shortcuts applies), for random designs of every kind,
and the records' caches equal what the fields give and survive ``dataclasses.replace``
and pickling.  (How fast the shortcuts are is measured, not tested.)
"""

from __future__ import annotations

import copy
import dataclasses
import pickle
from typing import Any

import numpy as np
import pytest

import ehsd
from ehsd.compute.quality import METRICS, SERIAL_BELOW
from ehsd.design.bounds import drive_scale, search_space
from ehsd.model.links import LINK_TYPES, Link
from ehsd.model.poly import polyadd, polymul, trim
from ehsd.model.records import BatchRecord, batch_shape
from ehsd.model.scheme import closed_loop
from ehsd.model.transfer import loop_polynomials

DRIVE = ehsd.preset("paper")
SCALE = drive_scale(DRIVE)
KINDS = [kind for kind, cls in LINK_TYPES.items() if cls.PARAMETERS]  # "none": by drives
BATCH = SERIAL_BELOW + 2  # designs per batch: the batch runs the parallel kernel


def _designs(kind: str, rng: np.random.Generator, n: int) -> list[dict[str, float]]:
    """``n`` designs of ``kind`` within its default search space (held values kept)."""
    bounds, fixed = search_space(DRIVE, kind, scale=SCALE, realisable=True)
    return [
        {**{k: float(rng.uniform(lo, hi)) for k, (lo, hi) in bounds.items()}, **fixed}
        for _ in range(n)
    ]


def _batch(kind: str, designs: list[dict[str, float]]) -> Link:
    names = designs[0].keys()
    return ehsd.make_link(kind, **{k: np.array([d[k] for d in designs]) for k in names})


def _drives(rng: np.random.Generator, n: int) -> list[ehsd.DriveParameters]:
    """``n`` drives around the paper's (every parameter within ±30 %)."""
    return [
        DRIVE.replace(**{k: getattr(DRIVE, k) * rng.uniform(0.7, 1.3) for k in ehsd.DRIVE_UNITS})
        for _ in range(n)
    ]


def _same(a: Any, b: Any) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    nan = a.dtype.kind in "fc"  # NaN equals NaN (an unstable design's figures)
    return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b, equal_nan=nan)


def _row(p: np.ndarray) -> np.ndarray:
    """One design's coefficients as trim gives them alone (the batch pads to its degree)."""
    out: np.ndarray = trim(p[None, :])[0]
    return out


# ------------------------------------------------------------ one design = a row of a batch


@pytest.mark.parametrize("kind", KINDS)
def test_one_design_has_the_figures_it_has_in_a_batch(kind: str) -> None:
    rng = np.random.default_rng(sum(map(ord, kind)))
    designs = _designs(kind, rng, BATCH)
    batch = _batch(kind, designs)
    q = ehsd.step_quality(DRIVE, batch)
    _, den_b, err_b = loop_polynomials(DRIVE, batch)
    poles_b = ehsd.poles(DRIVE, batch).poles
    assert q.shape == (BATCH,)
    for i, values in enumerate(designs):
        link = ehsd.make_link(kind, **values)
        one = ehsd.step_quality(DRIVE, link)
        assert one.shape == ()
        for name in METRICS:
            alone, within = one.metric(name), q.metric(name)[i]
            assert alone.shape == () and _same(alone, within), (kind, i, name)
        _, den, err = loop_polynomials(DRIVE, link)
        assert _same(den[0], _row(den_b[i])) and _same(err[0], _row(err_b[i])), (kind, i)
        lam = ehsd.poles(DRIVE, link).poles
        assert _same(lam, poles_b[i, : lam.size]), (kind, i)


@pytest.mark.parametrize("kind", KINDS)
def test_one_design_closes_the_loop_as_a_batch_does(kind: str) -> None:
    rng = np.random.default_rng(7 + sum(map(ord, kind)))
    designs = _designs(kind, rng, BATCH)
    ss_b = closed_loop(DRIVE, _batch(kind, designs))  # drawn within bounds: one structure
    for i, values in enumerate(designs):
        ss = closed_loop(DRIVE, ehsd.make_link(kind, **values))
        assert ss.states == ss_b.states
        for got, want in ((ss.A, ss_b.A), (ss.B, ss_b.B), (ss.C, ss_b.C), (ss.D, ss_b.D)):
            assert _same(got[0], want[i]), (kind, i)


def test_each_drive_alone_is_its_row_of_a_batch_of_drives() -> None:
    """A single drive's kept P(s), blocks and flat row against a batch of drives."""
    rng = np.random.default_rng(11)
    drives = _drives(rng, BATCH)
    batch = ehsd.DriveParameters(
        **{k: np.array([getattr(d, k) for d in drives]) for k in ehsd.DRIVE_UNITS}
    )
    for kind in ("none", "real-pd", "pid", "acceleration-fb-current", "dynamic-leakage"):
        link = ehsd.make_link(kind, **_designs(kind, rng, 1)[0])
        q = ehsd.step_quality(batch, link)
        ss_b = closed_loop(batch, link)
        _, den_b, _ = loop_polynomials(batch, link)
        for i, drive in enumerate(drives):
            for _ in range(2):  # the second time from what the drive kept
                one = ehsd.step_quality(drive, link)
                for name in METRICS:
                    assert _same(one.metric(name), q.metric(name)[i]), (kind, i, name)
                ss = closed_loop(drive, link)
                assert _same(ss.A[0], ss_b.A[i]) and _same(ss.B[0], ss_b.B[i])
                assert _same(loop_polynomials(drive, link)[1][0], _row(den_b[i]))


def test_a_mixed_batch_of_structures_gives_each_design_its_own_figures() -> None:
    """Designs of several structures (a PD with and without inertia, PIDs with and without
    integral and filter) alone and in one batch (split by structure)."""
    rng = np.random.default_rng(5)
    for kind, zeroable in (("real-pd", ("T_in",)), ("pid", ("k_i", "k_d", "T_f"))):
        designs = _designs(kind, rng, 12)
        for j, d in enumerate(designs):
            for bit, name in enumerate(zeroable):
                if j >> bit & 1:
                    d[name] = 0.0
        q = ehsd.step_quality(DRIVE, _batch(kind, designs))
        for i, values in enumerate(designs):
            one = ehsd.step_quality(DRIVE, ehsd.make_link(kind, **values))
            for name in METRICS:
                assert _same(one.metric(name), q.metric(name)[i]), (kind, i, name)


def test_one_step_response_is_its_row_of_a_batch() -> None:
    rng = np.random.default_rng(3)
    designs = _designs("real-pd", rng, BATCH)
    t = np.linspace(0.0, 0.2, 301)
    r_b = ehsd.step_response(DRIVE, _batch("real-pd", designs), t=t)
    for i, values in enumerate(designs):
        r = ehsd.step_response(DRIVE, ehsd.RealPD(**values), t=t)
        assert r.y.shape == t.shape
        assert _same(r.y, r_b.y[i]) and _same(r.v, r_b.v[i])


# ------------------------------------------------------------ the records' caches


def _records(rng: np.random.Generator) -> list[BatchRecord]:
    """Records of scalars, of arrays and of fields that broadcast (2-d)."""
    k = rng.uniform(1.0, 10.0, 4)
    return [
        ehsd.RealPD(k=6.0, T=0.04),
        ehsd.RealPD(k=k, T=0.04),
        ehsd.RealPD(k=k[:, None], T=rng.uniform(0.0, 0.05, 3), T_in=1e-4),
        ehsd.PID(k_p=np.float64(2.0), k_i=np.array([1.0, 2.0])),
        ehsd.NoLink(),
        DRIVE,
        DRIVE.replace(T_c=np.array([[2e-3], [3e-3]]), k_fb=np.array([100.0, 108.0, 120.0])),
    ]


def _broadcast(record: BatchRecord) -> tuple[int, ...]:
    return np.broadcast_shapes(*(np.shape(getattr(record, f.name)) for f in _fields(record)))


def _fields(record: BatchRecord) -> tuple[dataclasses.Field[Any], ...]:
    return dataclasses.fields(record)  # type: ignore[arg-type]


def test_a_records_shape_and_flat_arrays_are_those_of_its_fields() -> None:
    for record in _records(np.random.default_rng(1)):
        shape = _broadcast(record)
        assert record.shape == shape and record.size == int(np.prod(shape))
        for _ in range(2):  # derived, then kept
            flat = record.flat()
            assert list(flat) == [f.name for f in _fields(record)]
            for f in _fields(record):
                want = np.broadcast_to(np.asarray(getattr(record, f.name), float), shape).ravel()
                assert _same(flat[f.name], want), f.name
                if shape == ():  # the kept row is shared: no one may write to it
                    assert not flat[f.name].flags.writeable
        flat.clear()  # the caller's dict, not the record's
        assert list(record.flat()) == [f.name for f in _fields(record)]
        big = (3, *shape)
        for name, arr in record.flat(big).items():
            want = np.broadcast_to(np.asarray(getattr(record, name), float), big).ravel()
            assert _same(arr, want), name


def test_replace_pickle_and_copy_derive_their_own_caches() -> None:
    for record in _records(np.random.default_rng(2)):
        _ = record.shape, record.flat()
        if record is DRIVE:
            ehsd.step_quality(DRIVE, ehsd.NoLink())  # the drive keeps its P(s) and blocks
        if _fields(record):
            first = _fields(record)[0].name
            grown = dataclasses.replace(  # type: ignore[type-var]
                record, **{first: np.full((5, *record.shape), 2.0)}
            )
            assert grown.shape == (5, *record.shape) == _broadcast(grown)
        state = record.__getstate__()
        assert set(state) == {f.name for f in _fields(record)}  # no cache travels
        for other in (pickle.loads(pickle.dumps(record)), copy.copy(record)):
            assert other.shape == record.shape
            for name, arr in other.flat().items():
                assert _same(arr, record.flat()[name])
        assert repr(pickle.loads(pickle.dumps(record))) == repr(record)
        assert hash(record) == hash(record) and record == record  # identity, as before
    # a drive that arrives in a worker process computes what the kept one gave
    link = ehsd.RealPD(k=6.0, T=0.04)
    kept = ehsd.step_quality(DRIVE, link)
    moved = ehsd.step_quality(pickle.loads(pickle.dumps(DRIVE)), link)
    for name in METRICS:
        assert _same(kept.metric(name), moved.metric(name)), name


def test_batch_shape_is_numpys_broadcast() -> None:
    shapes = [(), (1,), (3,), (2, 1), (1, 4), (2, 4), (0,)]
    for a in shapes:
        for b in shapes:
            try:
                want: tuple[int, ...] | None = np.broadcast_shapes(a, b)
            except ValueError:
                want = None
            if want is None:
                with pytest.raises(ValueError):
                    batch_shape(a, b)
            else:
                assert batch_shape(a, b) == want, (a, b)


# ------------------------------------------------------------ the polynomials' shortcuts


def _polymul_sum(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The product as the sum over a's coefficients (the general path, for every size)."""
    shape = np.broadcast_shapes(a.shape[:-1], b.shape[:-1])
    na, nb = a.shape[-1], b.shape[-1]
    out = np.zeros((*shape, na + nb - 1))
    for i in range(na):
        out[..., i : i + nb] += a[..., i : i + 1] * b
    return out


def _polyadd_padded(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    n = max(a.shape[-1], b.shape[-1])
    pad_a = np.concatenate([np.zeros((*a.shape[:-1], n - a.shape[-1])), a], axis=-1)
    pad_b = np.concatenate([np.zeros((*b.shape[:-1], n - b.shape[-1])), b], axis=-1)
    out: np.ndarray = pad_a + pad_b
    return out


def _trim_nonzero(p: np.ndarray) -> np.ndarray:
    nz = np.flatnonzero(np.any(p.reshape(-1, p.shape[-1]) != 0, axis=0))
    start = int(nz[0]) if nz.size else p.shape[-1] - 1
    return p[..., start:]


def test_the_polynomial_shortcuts_are_the_general_sums_bit_for_bit() -> None:
    rng = np.random.default_rng(4)
    leads = [(), (1,), (3,), (2, 1)]
    values = np.array([-0.0, 0.0, 1.0, -2.5, 1e-300, 3.0e7])
    for _ in range(400):
        na, nb = int(rng.integers(0, 5)), int(rng.integers(0, 5))
        la, lb = leads[rng.integers(len(leads))], leads[rng.integers(len(leads))]
        a = rng.choice(values, (*la, na)) * rng.uniform(0.5, 2.0, (*la, na))
        b = rng.choice(values, (*lb, nb))
        if na + nb >= 1:
            got, want = polymul(a, b), _polymul_sum(a, b)
            # -0 and 0 differ in a later division's sign: compare the bits
            assert got.shape == want.shape and np.array_equal(np.signbit(got), np.signbit(want))
            assert _same(got, want), (a, b)
        if na and nb:
            got, want = polyadd(a, b), _polyadd_padded(a, b)
            assert _same(got, want) and np.array_equal(np.signbit(got), np.signbit(want))
        if na:
            p = np.concatenate([np.zeros((*la, int(rng.integers(0, 3)))), a], axis=-1)
            p = np.where(rng.random(p.shape) < 0.2, np.nan, p) if rng.random() < 0.1 else p
            assert _same(trim(p), _trim_nonzero(p))
