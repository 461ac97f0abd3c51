"""The Monte Carlo check of :func:`ehsd.check_robust` on a Dask cluster.

Each chunk of drives is drawn, simulated and reduced on a worker; its figures stay there
(a future of the client), and the client collects only what the result needs:

1. each chunk's counts (stable drives, violations) and, per figure, its number of
   values, least and greatest;
2. each chunk's histogram counts on the common bins (edges from the overall least and
   greatest value, as :func:`numpy.histogram` takes them from all the values at once);
3. the order statistics the percentiles need, found by a radix selection over the
   values' bits: a pass counts, on every chunk, the values under each sought order
   statistic's prefix by their next :data:`DIGIT` bits; once the values under a prefix
   are few (:data:`GATHER`), they are collected and sorted.  The percentile is then
   numpy's "linear" interpolation between the two order statistics, the same
   arithmetic as :func:`numpy.percentile` — so the result is that of the whole sorted
   array bit for bit, with the client holding a few arrays of counts at a time.

A chunk whose worker dies is computed again by the scheduler from its arguments: the same
drives, the same figures.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ehsd.compute.cluster import Runner
from ehsd.design.robust_chunks import ChunkedCheck, ChunkFigures, histogram_range

__all__ = [
    "order_statistics",
    "percentile_ranks",
    "percentiles_of_sorted",
    "reduce_on_cluster",
]

#: Bits counted per pass of the selection (2**DIGIT counts per sought prefix).
DIGIT = 12
#: Values under a prefix few enough to collect and sort on the client.
GATHER = 4096

_SIGN = np.uint64(1 << 63)

Counts = tuple[
    int, dict[str, int], dict[str, list[float]], dict[str, tuple[np.ndarray, np.ndarray]]
]


def _keys(v: np.ndarray) -> np.ndarray:
    """Unsigned integers ordered as the float64 values ``v`` (no NaN, no -0.0)."""
    u = np.ascontiguousarray(v, dtype=np.float64).view(np.uint64)
    return np.where(u & _SIGN, ~u, u | _SIGN)


def _value(key: int) -> float:
    """The float64 of a key of :func:`_keys`."""
    k = np.uint64(key)
    u = k & ~_SIGN if k & _SIGN else ~k
    return float(np.array([u], dtype=np.uint64).view(np.float64)[0])


def _under(keys: np.ndarray, bits: int, prefix: int) -> np.ndarray:
    """The keys whose first ``bits`` bits are ``prefix``."""
    if bits == 0:
        return keys
    under: np.ndarray = keys[(keys >> np.uint64(64 - bits)) == np.uint64(prefix)]
    return under


# ----------------------------------------------------------------- on the workers


def _summary(chunk: ChunkFigures) -> tuple[int, int, dict[str, int], dict[str, Any]]:
    spans = {
        n: (int(v.size), float(v.min()), float(v.max())) if v.size else (0, 0.0, 0.0)
        for n, v in chunk.values.items()
    }
    return chunk.size, chunk.stable, chunk.violating, spans


def _histograms(
    chunk: ChunkFigures, ranges: dict[str, tuple[float, float]], bins: int
) -> dict[str, np.ndarray]:
    return {
        n: np.histogram(chunk.values[n], bins=bins, range=r)[0].astype(np.int64)
        for n, r in ranges.items()
    }


def _digit_counts(chunk: ChunkFigures, groups: Sequence[tuple[str, int, int]]) -> list[np.ndarray]:
    """Per (figure, bits, prefix): the counts of the next digit of the keys under it."""
    out = []
    for name, bits, prefix in groups:
        width = min(DIGIT, 64 - bits)
        keys = _under(_keys(chunk.values[name]), bits, prefix)
        digits = (keys >> np.uint64(64 - bits - width)) & np.uint64((1 << width) - 1)
        out.append(np.bincount(digits.astype(np.int64), minlength=1 << width))
    return out


def _matching(chunk: ChunkFigures, groups: Sequence[tuple[str, int, int]]) -> list[np.ndarray]:
    """Per (figure, bits, prefix): the chunk's keys under it."""
    return [_under(_keys(chunk.values[n]), bits, prefix) for n, bits, prefix in groups]


# ----------------------------------------------------------------- on the client


def _indices(n: int, levels: Sequence[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """numpy's "linear" percentile: the indices of the two order statistics of each level
    among ``n`` sorted values, and the weight between them (as numpy computes them)."""
    q = np.true_divide(np.asarray(levels, dtype=np.float64), 100)
    virtual = (n - 1) * q
    previous = np.floor(virtual)
    following = previous + 1
    above = virtual >= n - 1
    previous[above] = n - 1
    following[above] = n - 1
    below = virtual < 0
    previous[below] = 0
    following[below] = 0
    # numpy takes the weight against the index it used, -1 for the last (the values
    # interpolated are then equal, so the weight changes nothing but is kept as numpy's)
    gamma = np.asanyarray(virtual - np.where(above, -1.0, previous), dtype=virtual.dtype)
    return previous.astype(np.intp), following.astype(np.intp), gamma


def percentile_ranks(n: int, levels: Sequence[float]) -> list[int]:
    """The 0-based ranks of the order statistics :func:`percentiles_of_sorted` reads."""
    previous, following, _ = _indices(n, levels)
    return sorted({int(i) for i in (*previous, *following)})


def percentiles_of_sorted(
    n: int, levels: Sequence[float], get: Callable[[np.ndarray], np.ndarray]
) -> list[float]:
    """:func:`numpy.percentile` (method "linear") of ``n`` sorted values of which
    ``get(indices)`` gives those at ``indices``: the same arithmetic, so the same bits.

    >>> v = np.array([3.0, 1.0, 2.0, 10.0])
    >>> s = np.sort(v)
    >>> percentiles_of_sorted(4, [0, 25, 50, 99], lambda i: s[i])
    [1.0, 1.75, 2.5, 9.79]
    >>> [float(x) for x in np.percentile(v, [0, 25, 50, 99])]
    [1.0, 1.75, 2.5, 9.79]
    """
    previous, following, gamma = _indices(n, levels)
    lo = get(previous)
    hi = get(following)
    diff = hi - lo
    out = np.add(lo, diff * gamma)
    np.subtract(hi, diff * (1 - gamma), out=out, where=gamma >= 0.5, casting="unsafe")
    return [float(x) for x in out]


def order_statistics(
    client: Any, chunks: Sequence[Any], wanted: Mapping[str, Sequence[int]]
) -> dict[str, dict[int, float]]:
    """Per figure, its values at the 0-based ranks ``wanted[figure]`` in the sorted union
    of the chunks' values (radix selection, every figure in the same passes; see the
    module's text)."""
    # per (figure, rank): bits fixed so far, their value, the rank among the keys under them
    state = {(n, r): (0, 0, r) for n, ranks in wanted.items() for r in set(ranks)}
    found: dict[str, dict[int, float]] = {n: {} for n in wanted}
    while state:
        groups = sorted({(n, b, p) for (n, _), (b, p, _) in state.items()})
        place = {g: i for i, g in enumerate(groups)}
        totals = [np.zeros(1 << min(DIGIT, 64 - g[1]), dtype=np.int64) for g in groups]
        for part in _collect(client, [client.submit(_digit_counts, c, groups) for c in chunks]):
            for total, counts in zip(totals, part, strict=True):
                total += counts
        gather: dict[tuple[str, int, int], list[tuple[str, int]]] = {}
        for (name, rank), (bits, prefix, r) in list(state.items()):
            total = totals[place[(name, bits, prefix)]]
            width = total.size.bit_length() - 1
            cumulative = np.cumsum(total)
            digit = int(np.searchsorted(cumulative, r, side="right"))
            r -= int(cumulative[digit - 1]) if digit else 0
            bits, prefix = bits + width, (prefix << width) | digit
            if bits == 64:  # every key under it is the same value
                found[name][rank] = _value(prefix)
                del state[(name, rank)]
                continue
            state[(name, rank)] = (bits, prefix, r)
            if int(total[digit]) <= GATHER:
                gather.setdefault((name, bits, prefix), []).append((name, rank))
        if gather:
            keys = list(gather)
            pieces: list[list[np.ndarray]] = [[] for _ in keys]
            for part in _collect(client, [client.submit(_matching, c, keys) for c in chunks]):
                for piece, got in zip(pieces, part, strict=True):
                    piece.append(got)
            for key, piece in zip(keys, pieces, strict=True):
                ordered = np.sort(np.concatenate(piece))
                for name, rank in gather[key]:
                    found[name][rank] = _value(int(ordered[state.pop((name, rank))[2]]))
    return found


def _lookup(values: dict[int, float]) -> Callable[[np.ndarray], np.ndarray]:
    """``get`` of :func:`percentiles_of_sorted` from order statistics by rank."""
    return lambda i: np.array([values[int(j)] for j in i], dtype=np.float64)


def _collect(client: Any, futures: list[Any]) -> Any:
    """The futures' results as they finish (each released once read); all cancelled if
    the caller stops early."""
    from distributed import as_completed

    order = {f: i for i, f in enumerate(futures)}
    try:
        for future in as_completed(futures):
            result = future.result()
            future.release()
            del order[future]
            yield result
    finally:
        if order:
            client.cancel(list(order), force=True)


def reduce_on_cluster(
    runner: Runner,
    job: ChunkedCheck,
    size: int,
    bins: int,
    levels: Sequence[float],
    progress: Callable[[int, int], None] | None,
) -> Counts:
    """The counts, percentiles and histograms of a check, its chunks of ``size`` drives
    run on ``runner``'s cluster."""
    client = runner.client  # type: ignore[attr-defined]
    token = os.urandom(4).hex()
    chunks = [
        client.submit(
            job.figures,
            start,
            min(start + size, job.samples),
            key=f"ehsd-check-robust-{token}-{i}",
            pure=False,
        )
        for i, start in enumerate(range(0, job.samples, size))
    ]
    try:
        stable = 0
        violating = dict.fromkeys(job.counts, 0)
        count = dict.fromkeys(job.names, 0)
        least = dict.fromkeys(job.names, math.inf)
        greatest = dict.fromkeys(job.names, -math.inf)
        done = 0
        for n, s, bad, spans in _collect(client, [client.submit(_summary, c) for c in chunks]):
            stable += s
            for key, c in bad.items():
                violating[key] += c
            for name, (m, lo, hi) in spans.items():
                if m:
                    count[name] += m
                    least[name] = min(least[name], lo)
                    greatest[name] = max(greatest[name], hi)
            done += n
            if progress is not None:
                progress(done, job.samples)
        present = [n for n in job.names if count[n]]
        ranges = {n: histogram_range(least[n], greatest[n], bins) for n in present}
        hist_counts = {n: np.zeros(bins, dtype=np.int64) for n in present}
        for part in _collect(client, [client.submit(_histograms, c, ranges, bins) for c in chunks]):
            for n, c in part.items():
                hist_counts[n] += c
        hist = {
            n: (hist_counts[n], np.histogram(np.empty(0), bins=bins, range=ranges[n])[1])
            for n in present
        }
        wanted = {n: percentile_ranks(count[n], levels) for n in present}
        values = order_statistics(client, chunks, wanted)
        pct = {
            n: percentiles_of_sorted(count[n], levels, _lookup(values[n]))
            if count[n]
            else [math.nan] * len(levels)
            for n in job.names
        }
        return stable, violating, pct, hist
    finally:
        client.cancel(chunks, force=True)
