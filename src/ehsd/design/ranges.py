"""The ranges of a study that follow from its drive: the (k, T) map, the families, the
inertia and the sampling studies.

The paper's figures (Figs. 5 and 6, k = 1 … 6, T = 0.01 … 0.6 s) are drawn for the paper's
drive; a drive ten times stiffer or with a tenth of its loop gain is unstable over most
of them.  :func:`study_ranges` states one rule for every drive, from its stability limits
and its time constants, and keeps the paper's own ranges for the paper's drive.  The
study's configuration (:func:`ehsd.config.sections.study_settings`) and the web tuner's
sliders take their ranges from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ehsd.design.bounds import drive_scale
from ehsd.errors import ParameterError
from ehsd.model.links import RealPD
from ehsd.model.parameters import DriveParameters, preset

__all__ = ["PAPER_RTOL", "StudyRanges", "study_ranges"]

#: Relative difference of each of the nine linear parameters within which a drive is the
#: paper's (its physical description derives them within 1e-6).
PAPER_RTOL = 1e-3

#: The paper's linear parameters (the moving mass is not the paper's: not compared).
#: The inertia T_in a real PD link may have [s] (its declared range, a little inside).
_T_IN_LOW = 1.001 * RealPD.PARAMETERS["T_in"].low
_T_IN_HIGH = 0.999 * RealPD.PARAMETERS["T_in"].high

_PAPER_NAMES = ("k_eb", "T_cw", "k_Qi", "T_2a", "T_1a", "F", "T_c", "zeta_c", "k_fb")


@dataclass(frozen=True)
class StudyRanges:
    """The ranges of a study for one drive (SI units).

    Attributes
    ----------
    rule
        ``"paper"``: the paper's own ranges (the paper's drive); ``"drive"``: derived
        from the drive by the rule of :func:`study_ranges`.
    k_limit, T_limit
        The drive's stability limit k* of the PD link at T = 0 [-] and the largest limit
        T*(k) over 0 < k < k* [s] the rule started from (``nan`` for the paper's rule).
    map_k, map_T
        ``(start, stop)`` of the map's axes [-], [s].
    k_family, T_family
        The members of the family over k at T = 0 [-] and over T [s].
    T_family_k
        The fixed k of the T family where the link has no k of its own [-].
    t_in_range, sample_range
        The inertia's and the sample time's ranges, multiples of the drive's T_min.
    """

    rule: str
    k_limit: float
    T_limit: float
    map_k: tuple[float, float]
    map_T: tuple[float, float]
    k_family: tuple[float, ...]
    T_family: tuple[float, ...]
    T_family_k: float
    t_in_range: tuple[float, float] = (1e-3, 10.0)
    sample_range: tuple[float, float] = (0.01, 2.0)

    def sentence(self) -> str:
        """How the ranges were chosen, for the report.

        Examples
        --------
        >>> study_ranges(preset("paper")).sentence()
        "Ranges: the paper's (k 0.5 to 8, T 0 to 0.6 s), for the paper's drive."
        """
        k0, k1 = self.map_k
        T1 = self.map_T[1]
        span = f"k {_text(k0)} to {_text(k1)}, T 0 to {_text(T1)} s"
        if self.rule == "paper":
            return f"Ranges: the paper's ({span}), for the paper's drive."
        return (
            f"Ranges from the drive ({span}): its stability limit k* = {_text(self.k_limit)} "
            f"at T = 0 and T*(k) up to {_text(self.T_limit)} s; k up to 1.25 k*, T up to "
            "2 T*, the T family from 3 T_min (or T*/3 if less) to 2 T* or the drive's "
            "slowest time constant, whichever is more."
        )


def _text(x: float) -> str:
    return f"{x:.3g}"


def _nice(x: float) -> float:
    """``x`` rounded to two significant digits (ranges a reader can quote)."""
    return float(f"{x:.2g}")


def _is_paper(drive: DriveParameters) -> bool:
    paper = preset("paper")
    return all(
        math.isclose(float(getattr(drive, n)), float(getattr(paper, n)), rel_tol=PAPER_RTOL)
        for n in _PAPER_NAMES
    )


_PAPER_RANGES = StudyRanges(
    rule="paper",
    k_limit=math.nan,
    T_limit=math.nan,
    map_k=(0.5, 8.0),
    map_T=(0.0, 0.6),
    k_family=(1.0, 2.0, 3.0, 4.0, 5.0, 6.0),
    T_family=(0.01, 0.02, 0.04, 0.06, 0.1, 0.2, 0.4, 0.6),
    T_family_k=6.0,
)


def study_ranges(drive: DriveParameters) -> StudyRanges:
    r"""The ranges of the study of ``drive``: where its correcting link acts.

    The rule, from the stability region of the paper's PD link on this drive
    (:func:`ehsd.design.bounds.drive_scale`): k* is the stability limit of k at T = 0,
    T* the largest stability limit T*(k) over 0 < k < k* (times 1.05), T_min the drive's
    smallest time constant and T_slow its slowest (:math:`\max(T_{cw}, T_{2a}, T_c)`);
    every end is rounded to two significant digits.

    * the map: k from k_hi/20 to k_hi = 1.25 k* (a margin beyond the limit), T from 0 to
      2 T*, so that the refined boundary T*(k) lies inside it;
    * the family over k at T = 0: k = 1 … 6 times k*/7 (up to 0.86 k*, stable);
    * the family over T: 8 values log-spaced from :math:`\min(3 T_{min}, T^*/3)` to
      :math:`\max(2 T^*, T_{slow}, 10 T_{min})` (across the stability limit);
    * the T family's k where the link has none: 0.22 k*;
    * the inertia and the sample time: 0.001 … 10 and 0.01 … 2 times T_min (they follow
      the drive through T_min; the inertia's ends within the T_in a real PD link may
      have, 1e-6 … 100 s).

    The paper's drive (its nine linear parameters within :data:`PAPER_RTOL`; also as
    derived from its physical description) keeps the paper's ranges: the map k 0.5 … 8,
    T 0 … 0.6 s, k = 1 … 6 at T = 0, T = 0.01 … 0.6 s at k = 6 (Figs. 5 and 6).

    Parameters
    ----------
    drive
        A single drive.

    Returns
    -------
    StudyRanges
        The ranges and the rule they came from.

    Raises
    ------
    ParameterError
        If ``drive`` is a batch.

    Examples
    --------
    >>> import dataclasses
    >>> paper = preset("paper")
    >>> study_ranges(paper).map_k, study_ranges(paper).map_T
    ((0.5, 8.0), (0.0, 0.6))
    >>> r = study_ranges(dataclasses.replace(paper, k_eb=10 * paper.k_eb))
    >>> r.rule, r.map_k[1] > r.k_limit
    ('drive', True)
    """
    if drive.shape != ():
        raise ParameterError("drive", f"a batch of shape {drive.shape}", "a single drive")
    if _is_paper(drive):
        return _PAPER_RANGES
    scale = drive_scale(drive)
    k_star, T_star, T_min = scale.k_max, scale.T_max, scale.T_min
    T_slow = max(float(drive.T_cw), float(drive.T_2a), float(drive.T_c))
    k_hi = _nice(1.25 * k_star)
    step = _nice(k_star / 7.0)
    T_top = max(2.0 * T_star, T_slow, 10.0 * T_min)
    T_low = min(3.0 * T_min, T_star / 3.0)
    T_family = sorted({_nice(v) for v in np.geomspace(T_low, T_top, 8)})
    # the inertia's range as the paper's, within what a real PD link's T_in may be
    t_in = (max(1e-3, _T_IN_LOW / T_min), min(10.0, _T_IN_HIGH / T_min))
    return StudyRanges(
        rule="drive",
        k_limit=float(k_star),
        T_limit=float(T_star),
        map_k=(_nice(k_hi / 20.0), k_hi),
        map_T=(0.0, _nice(2.0 * T_star)),
        k_family=tuple(float(f"{step * i:.6g}") for i in range(1, 7)),
        T_family=tuple(T_family),
        T_family_k=_nice(0.22 * k_star),
        t_in_range=t_in if t_in[0] < t_in[1] else (1e-3, 10.0),
    )
