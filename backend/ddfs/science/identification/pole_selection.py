"""Stabilisation diagram and the selection of modes on it (the PolyMAX / ``modalsd`` conventions).

A pole of order ``n`` is compared with the nearest-frequency pole of order ``n - 2`` (Simcenter
Testlab's PolyMAX and MATLAB's ``modalsd`` do the same): it is *stable in frequency* when the
frequencies differ by at most ``frequency_tol`` (relative), *in damping* by ``damping_tol``
(relative), *in shape* when the MAC of the two z-domain residue vectors is at least ``mac_min``.
Only poles with a damping ratio in ``(0, max_damping)`` count as physical. A pole stable in all
three is *fully stable* (the "s" of the Testlab legend).

Automatic selection finds the diagram's stable columns:

1. the physical poles stable in frequency are grouped by frequency (average linkage on ``|f_i - f_j| / min(f_i, f_j)``,
   cut at ``cluster_distance``): a group is a column. Two poles of one order resolved from each
   other (``SPLIT_HALF_WIDTHS`` half-power half-widths apart or more) are never one column, as a
   cluster holds one pole per order in the automated clustering of Magalhaes et al. (2009) and
   Reynders et al. (2012): on real hits, modes at 3007 and 3035 Hz, 0.9 % apart and 0.02-0.13 %
   damped (7 half-widths), had been one column at 3007.5 Hz. Closer poles of one order are one
   resonance split over two (a dominant mode loaded differently at each roving point) and stay one
   column;
2. a column is *stable* when it holds poles stable in frequency at ``min_stable_orders`` orders
   at least and in at least ``min_cluster_fraction`` of the orders from its first appearance to the
   highest order. A true mode, once the model order can carry it, stays at every higher order; a
   noise pole comes and goes. Counting from the column's first order (not from order 2) keeps a
   weak mode that needs a high order to appear. Stability in damping and shape (the count of fully
   stable orders) is reported, not required: a weak mode's damping estimate wobbles by more than
   ``damping_tol`` between orders, so that count flipped between 2 and 3 with the last digits of
   the linear algebra (on the suite's weak mode beside a strong one), and whether the data confirm
   a column is decided on the data, with margins, by the confirmation below;
3. each column's frequency and damping are the medians over its fully stable poles of its
   upper half of orders (at low orders a weak mode's damping converges from above); their spread
   (standard deviation) is reported with them.

A stable column is a *candidate*: :mod:`ddfs.science.identification.mode_confirmation` then asks
the measured FRFs whether they confirm it as a mode (what it explains above the noise, its share of
the mode indicator, the coherence there, a stronger neighbour it is part of).

Nothing is ever dropped silently: every column that was stable somewhere but not kept, every
heavily damped or out-of-band resonance, and an empty result all produce a sentence in
:attr:`StabilisationDiagram.warnings` naming the frequencies and the setting to change.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Sequence

import numpy as np
import scipy.cluster.hierarchy
import scipy.spatial.distance

from ddfs.science.dynamics.mac import mac
from ddfs.science.identification.lscf import LscfError, OrderEstimate, check_fields, pole_frequency_damping


@dataclass(frozen=True)
class StabilityCriteria:
    """Thresholds of the stabilisation diagram and of the automatic pole selection.

    The defaults are Testlab's and ``modalsd``'s (1 % frequency, 5 % damping, MAC 0.98).

    Attributes
    ----------
    frequency_tol : float
        Relative frequency change from the previous order for a pole to be stable in frequency.
    damping_tol : float
        Relative damping change for stability in damping.
    mac_min : float
        Minimum MAC with the previous order's pole for stability in shape.
    max_damping : float
        Poles with a damping ratio outside ``(0, max_damping)`` are never stable (not physical).
    cluster_distance : float
        Width of a column: relative frequency distance (average linkage) up to which fully stable
        poles are one column.
    min_cluster_fraction : float
        A column is stable when it holds poles stable in frequency in at least this fraction of the
        orders from its first appearance to the highest order (default 0.5: every other order) ...
    min_stable_orders : int
        ... and at this many orders at least (default 3: a column, not a coincidence).
    """

    frequency_tol: float = 0.01
    damping_tol: float = 0.05
    mac_min: float = 0.98
    max_damping: float = 0.2
    cluster_distance: float = 0.01
    min_cluster_fraction: float = 0.5
    min_stable_orders: int = 3

    def __post_init__(self) -> None:
        check_fields(self, {"> 0": ("frequency_tol", "damping_tol", "max_damping", "cluster_distance"), "[0, 1]": ("mac_min",),
                            "(0, 1]": ("min_cluster_fraction",), ">= 1": ("min_stable_orders",)})

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass(frozen=True)
class OrderPoles:
    """Poles of one model order with their stability flags.

    Attributes
    ----------
    order : int
    poles : numpy.ndarray
        Complex, shape ``(n_p,)``, rad/s, window-corrected.
    shapes : numpy.ndarray
        Complex, shape ``(n_frf, n_p)``: z-domain residues, for MAC only.
    stable_frequency, stable_damping, stable_shape : numpy.ndarray
        Bool, shape ``(n_p,)``, against the nearest pole of the previous order (physical poles only).
    """

    order: int
    poles: np.ndarray
    shapes: np.ndarray
    stable_frequency: np.ndarray
    stable_damping: np.ndarray
    stable_shape: np.ndarray

    @property
    def stable(self) -> np.ndarray:
        return self.stable_frequency & self.stable_damping & self.stable_shape


@dataclass(frozen=True)
class Column:
    """Fully stable poles of several orders at one frequency.

    Attributes
    ----------
    members : tuple of (int, int)
        ``(index into orders, index into that order's poles)`` of the poles stable in frequency.
    representative : (int, int)
        The fully stable member of median frequency (any member when none is fully stable): the
        order at which the column is drawn as selected.
    n_orders : int
        Orders holding a member (a pole stable in frequency).
    n_full_orders : int
        Orders holding a fully stable member.
    span_orders : int
        Orders from the column's first order to the highest order of the diagram.
    frequency_hz, damping_ratio : float
        Medians over the fully stable members of the column's upper half of orders (over all
        members when none is fully stable): the mode.
    frequency_std_hz, damping_std : float
        Standard deviation over the same members.
    """

    members: tuple[tuple[int, int], ...]
    representative: tuple[int, int]
    n_orders: int
    n_full_orders: int
    span_orders: int
    frequency_hz: float
    damping_ratio: float
    frequency_std_hz: float
    damping_std: float

    @property
    def pole(self) -> complex:
        """``-zeta w + j w sqrt(1 - zeta^2)`` (rad/s) of the column's frequency and damping."""
        w = 2 * np.pi * self.frequency_hz
        return complex(-self.damping_ratio * w, w * np.sqrt(1 - self.damping_ratio**2))


@dataclass(frozen=True)
class StabilisationDiagram:
    """All orders' poles with their stability flags, the columns, and the poles selected as modes.

    Attributes
    ----------
    orders : tuple of OrderPoles
    criteria : StabilityCriteria
    columns : tuple of Column
        Every column of fully stable poles, kept or not, by frequency.
    selected : tuple of int
        Indices into ``columns`` of the stable columns (the candidates of
        :mod:`~ddfs.science.identification.mode_confirmation`), by frequency; empty when poles were
        picked by hand.
    near_misses : tuple of int
        Indices into ``columns`` of the columns that pass one of the two cluster rules and fail
        the other (named in ``warnings``).
    heavily_damped : tuple of (float, float)
        Resonances (Hz, damping ratio) stable in frequency over several orders but damped beyond
        ``max_damping`` (:meth:`damped_warning`).
    picked : numpy.ndarray or None
        Complex poles (rad/s, window-corrected) given by the user instead of the automatic selection.
    warnings : tuple of str
        Why columns or resonances were not reported, and any limit met.
    f_min_hz, f_max_hz : float
    window_tau_s : float or None
    """

    orders: tuple[OrderPoles, ...]
    criteria: StabilityCriteria
    columns: tuple[Column, ...]
    selected: tuple[int, ...]
    warnings: tuple[str, ...]
    f_min_hz: float
    f_max_hz: float
    window_tau_s: float | None
    picked: np.ndarray | None = None
    near_misses: tuple[int, ...] = ()
    heavily_damped: tuple[tuple[float, float], ...] = ()

    def damped_warning(self, modes_hz: Sequence[float]) -> str:
        """A sentence naming the resonances damped beyond ``max_damping`` that no mode stands for ('' when none)."""
        lone = [(f, z) for f, z in self.heavily_damped if not any(abs(m - f) <= 0.05 * f for m in modes_hz)]
        if not lone:
            return ""
        return ("the resonances at " + ", ".join(f"{f:.4g} Hz ({z * 100:.0f} % damping)" for f, z in lone)
                + f" are damped beyond max_damping = {self.criteria.max_damping:g}: not reported as modes; raise "
                "max_damping to keep them")

    def selected_poles(self) -> np.ndarray:
        """The modes' poles (rad/s, window-corrected): the picked ones, else the selected columns'."""
        if self.picked is not None:
            return self.picked
        return np.array([self.columns[c].pole for c in self.selected], dtype=np.complex128)

    def column_of(self, pole: complex) -> Column | None:
        """The column a pole belongs to: the nearest within ``cluster_distance`` in frequency."""
        f, _ = pole_frequency_damping(np.array([pole]))
        best, best_d = None, self.criteria.cluster_distance
        for col in self.columns:
            d = abs(col.frequency_hz - f[0]) / min(col.frequency_hz, f[0])
            if d <= best_d:
                best, best_d = col, d
        return best

    def to_dict(self) -> dict[str, Any]:
        """Data to draw the diagram: per order every pole with frequency, damping and flags."""
        orders = []
        for op in self.orders:
            f, z = pole_frequency_damping(op.poles)
            orders.append({
                "order": op.order,
                "poles": [
                    {
                        "frequency_hz": float(f[k]),
                        "damping_ratio": float(z[k]),
                        "stable_frequency": bool(op.stable_frequency[k]),
                        "stable_damping": bool(op.stable_damping[k]),
                        "stable_shape": bool(op.stable_shape[k]),
                    }
                    for k in range(op.poles.shape[0])
                ],
            })
        columns = [
            {
                "frequency_hz": c.frequency_hz,
                "damping_ratio": c.damping_ratio,
                "frequency_std_hz": c.frequency_std_hz,
                "damping_std": c.damping_std,
                "n_orders": c.n_orders,
                "n_full_orders": c.n_full_orders,
                "span_orders": c.span_orders,
                "order": self.orders[c.representative[0]].order,
                "selected": k in self.selected,
            }
            for k, c in enumerate(self.columns)
        ]
        if self.picked is not None:
            fp, zp = pole_frequency_damping(self.picked)
            selected = [{"order": None, "frequency_hz": float(a), "damping_ratio": float(b)} for a, b in zip(fp, zp)]
        else:
            selected = [{"order": columns[c]["order"], "frequency_hz": columns[c]["frequency_hz"],
                         "damping_ratio": columns[c]["damping_ratio"]} for c in self.selected]
        return {
            "method": "lscf",
            "f_min_hz": self.f_min_hz,
            "f_max_hz": self.f_max_hz,
            "window_tau_s": self.window_tau_s,
            "criteria": self.criteria.to_dict(),
            "orders": orders,
            "columns": columns,
            "selected": selected,
            "selection": "picked" if self.picked is not None else "automatic",
            "warnings": list(self.warnings),
        }


def stability_flags(orders: Sequence[OrderEstimate], criteria: StabilityCriteria) -> list[OrderPoles]:
    """Flags of every pole against the nearest-frequency pole of the previous order."""
    entries: list[OrderPoles] = []
    previous: OrderEstimate | None = None
    for est in orders:
        fn, zeta = pole_frequency_damping(est.poles)
        n_p = est.poles.shape[0]
        sf = np.zeros(n_p, dtype=bool)
        sd = np.zeros(n_p, dtype=bool)
        ss = np.zeros(n_p, dtype=bool)
        if previous is not None and previous.poles.size and n_p:
            pf, pz = pole_frequency_damping(previous.poles)
            nearest = np.argmin(np.abs(pf[None, :] - fn[:, None]), axis=1)
            sf = np.abs(fn - pf[nearest]) <= criteria.frequency_tol * pf[nearest]
            sd = (pz[nearest] > 0) & (np.abs(zeta - pz[nearest]) <= criteria.damping_tol * pz[nearest])
            shape_mac = mac(est.shapes, previous.shapes)[np.arange(n_p), nearest]
            ss = shape_mac >= criteria.mac_min
        physical = (zeta > 0) & (zeta < criteria.max_damping)
        entries.append(OrderPoles(est.order, est.poles, est.shapes, sf & physical, sd & physical, ss & physical))
        previous = est
    return entries


#: Two poles of one order this many half-power half-widths (``zeta f``, of the wider) apart or
#: more are resolved: two modes. Closer, one resonance split over two poles; the same width
#: as ``ConfirmationCriteria.merge_half_widths``' default, which merges such a split.
SPLIT_HALF_WIDTHS = 1.5
#: Distance given to two resolved poles of one order, times the number of poles squared: no average
#: over the pairs of two groups that holds such a pair can come under any ``cluster_distance`` (<= 0.2).
_APART = 1.0


def _columns(entries: Sequence[OrderPoles], criteria: StabilityCriteria) -> list[Column]:
    """Group the physical poles stable in frequency into columns; describe each by its fully stable members."""
    candidates = [(i, int(k)) for i, op in enumerate(entries) for k in np.flatnonzero(op.stable_frequency)]
    if not candidates:
        return []
    poles = np.array([entries[i].poles[k] for i, k in candidates])
    full = np.array([bool(entries[i].stable[k]) for i, k in candidates])
    freq, zeta = pole_frequency_damping(poles)
    if len(candidates) == 1:
        labels = np.array([1])
    else:
        # |f_i - f_j| / min(f_i, f_j) for every pair, in condensed form.
        f_col = freq[:, None]
        distance = np.abs(f_col - f_col.T) / np.minimum(f_col, f_col.T)
        # Two poles of one order resolved from each other (farther apart than SPLIT_HALF_WIDTHS of
        # the wider one's half-power half-widths) are two modes: never one column. Closer, they are
        # one resonance split over two poles (a roving mass, leakage), and stay one column.
        order_of = np.array([i for i, _ in candidates])
        same_order = order_of[:, None] == order_of[None, :]
        half_width = zeta * freq
        resolved = np.abs(f_col - f_col.T) > SPLIT_HALF_WIDTHS * np.maximum(half_width[:, None], half_width[None, :])
        distance[same_order & resolved] = _APART * len(candidates) ** 2
        tree = scipy.cluster.hierarchy.linkage(scipy.spatial.distance.squareform(distance, checks=False), "average")
        labels = scipy.cluster.hierarchy.fcluster(tree, criteria.cluster_distance, criterion="distance")
    top = entries[-1].order
    columns = []
    for label in np.unique(labels):
        members = np.flatnonzero(labels == label)
        described = members[full[members]] if full[members].any() else members
        # The upper half of those orders: at low orders a weak mode's pole also absorbs the residue
        # of modes the model cannot carry yet, and its damping converges from above.
        described_orders = np.array([entries[candidates[m][0]].order for m in described])
        described = described[described_orders >= np.median(described_orders)]
        ranked = described[np.argsort(freq[described])]
        rep = int(ranked[(ranked.size - 1) // 2])
        # Frequency and damping are the medians over the described members, each on its own: the
        # damping of a weak mode scatters more than its frequency, and one member's pair would
        # carry that scatter.
        f_med, z_med = float(np.median(freq[described])), float(np.median(zeta[described]))
        orders_in = sorted({entries[candidates[m][0]].order for m in members})
        columns.append(Column(
            members=tuple(candidates[m] for m in members),
            representative=candidates[rep],
            n_orders=len(orders_in),
            n_full_orders=len({entries[candidates[m][0]].order for m in members[full[members]]}),
            span_orders=(top - orders_in[0]) // 2 + 1,
            frequency_hz=f_med,
            damping_ratio=z_med,
            frequency_std_hz=float(np.std(freq[described])),
            damping_std=float(np.std(zeta[described])),
        ))
    columns.sort(key=lambda c: c.frequency_hz)
    return columns


def _is_stable(column: Column, criteria: StabilityCriteria) -> bool:
    return column.n_orders >= criteria.min_stable_orders and column.n_orders >= criteria.min_cluster_fraction * column.span_orders


def hz_list(values: Sequence[float], digits: int = 4) -> str:
    """Frequencies for a message: ``"300, 1800 Hz"`` (``digits`` significant digits)."""
    return ", ".join(f"{v:.{digits}g}" for v in values) + " Hz"


def _heavily_damped(entries: Sequence[OrderPoles], criteria: StabilityCriteria) -> list[tuple[float, float]]:
    """Resonances stable in frequency over several orders but damped beyond ``max_damping``."""
    found: list[tuple[float, float]] = []
    previous = None
    for op in entries:
        fn, zeta = pole_frequency_damping(op.poles)
        if previous is not None and previous[0].size and fn.size:
            pf, pz = previous
            nearest = np.argmin(np.abs(pf[None, :] - fn[:, None]), axis=1)
            steady = np.abs(fn - pf[nearest]) <= criteria.frequency_tol * pf[nearest]
            for k in np.flatnonzero(steady & (zeta >= criteria.max_damping) & (zeta < 1)):
                found.append((float(fn[k]), float(zeta[k])))
        previous = (fn, zeta)
    if not found:
        return []
    # One entry per resonance: group by frequency (within 5 %) and keep those seen at 3+ orders.
    found.sort()
    groups: list[list[tuple[float, float]]] = [[found[0]]]
    for item in found[1:]:
        if item[0] <= groups[-1][-1][0] * 1.05:
            groups[-1].append(item)
        else:
            groups.append([item])
    return [(float(np.median([g[0] for g in grp])), float(np.median([g[1] for g in grp]))) for grp in groups if len(grp) >= 3]


def stabilisation_diagram(
    orders: Sequence[OrderEstimate],
    *,
    criteria: StabilityCriteria,
    f_min: float,
    f_max: float,
    n_modes: int | None = None,
    window_tau_s: float | None = None,
    picked: np.ndarray | None = None,
) -> StabilisationDiagram:
    """Stability flags, columns and the automatic selection (or the user's picked poles).

    Parameters
    ----------
    orders : sequence of OrderEstimate
        Ascending even orders (:meth:`ddfs.science.identification.lscf.LscfEstimator.orders`).
    criteria : StabilityCriteria
    f_min, f_max : float
        Band, Hz.
    n_modes : int, optional
        Keep the columns held by the most orders, at most this many.
    window_tau_s : float, optional
    picked : numpy.ndarray, optional
        Complex poles (rad/s, window-corrected) chosen by the user: they are the modes, and the
        automatic selection only informs the warnings.

    Returns
    -------
    StabilisationDiagram
    """
    if not orders:
        raise LscfError("no model order to build a diagram from")
    entries = stability_flags(orders, criteria)
    columns = _columns(entries, criteria)
    warnings: list[str] = []
    modes = [k for k, c in enumerate(columns) if _is_stable(c, criteria)]
    # Near misses: columns that pass one of the two rules and fail the other (a column failing
    # both is a scatter of noise poles, not worth a sentence).
    near = [k for k, c in enumerate(columns) if not _is_stable(c, criteria) and c.n_orders >= 2
            and (c.n_orders >= criteria.min_stable_orders or c.n_orders >= criteria.min_cluster_fraction * c.span_orders)]
    rejected = [columns[k] for k in near]
    if rejected:
        warnings.append(
            f"columns at {hz_list([c.frequency_hz for c in rejected])} (present at "
            f"{', '.join(f'{c.n_orders} of {c.span_orders}' for c in rejected)} orders) were rejected by the "
            f"cluster rule (min_stable_orders = {criteria.min_stable_orders}, min_cluster_fraction = "
            f"{criteria.min_cluster_fraction:g}); lower them, raise max_order, or pick poles")
    if n_modes is not None and len(modes) > n_modes:
        modes = sorted(sorted(modes, key=lambda k: -columns[k].n_orders)[:n_modes])
    elif n_modes is not None and len(modes) < n_modes and picked is None:
        warnings.append(f"n_modes = {n_modes} asked for, but only {len(modes)} columns qualify as modes")
    damped = tuple(_heavily_damped(entries, criteria))
    if picked is None and not modes:
        if not any(c.n_full_orders for c in columns):
            warnings.append(
                f"no pole is stable in frequency ({criteria.frequency_tol:g}), damping ({criteria.damping_tol:g}) and shape "
                f"(MAC {criteria.mac_min:g}) between consecutive orders up to order {entries[-1].order}: no mode identified "
                "in the band")
    return StabilisationDiagram(tuple(entries), criteria, tuple(columns), tuple(modes) if picked is None else (),
                                tuple(warnings), float(f_min), float(f_max), window_tau_s,
                                None if picked is None else np.asarray(picked, dtype=np.complex128), tuple(near), damped)
