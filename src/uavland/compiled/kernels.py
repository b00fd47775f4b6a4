"""Kernels: the compiled model of one scenario and law, as callables over state vectors."""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from uavland.compiled.bundles import PLATFORM, UAV, ModelArrays, pair_list
from uavland.compiled.force_jacobian import _block_jac, _block_jac_par, _force_jac, dense_jac_into
from uavland.compiled.forces import _force, _rhs_into_rows, relative_kinetic, rhs_into
from uavland.compiled.gaps import _diagnostics, _gaps, _gaps_arg, _min_gap_par, min_gap
from uavland.compiled.held_rows import (
    hold_block_rows,
    hold_rhs,
    hold_rows,
    planar_preconditioner,
)
from uavland.compiled.huber import relative_mix, shaping_blocks
from uavland.compiled.local import LocalPairs
from uavland.compiled.pairs import (
    _two_largest_moves,
    _two_largest_moves_par,
    all_cross,
    all_pairs,
    off_diagonal_value,
    pair_gains,
    verlet_lists,
)
from uavland.compiled.precond import (
    block_apply,
    block_apply_par,
    block_schur_apply,
    block_schur_apply_par,
    block_schur_factor,
    block_schur_factor_par,
)
from uavland.compiled.threaded import (
    PAIR_CHUNKS,
    PARALLEL_MIN_N,
    ROWS_THREADED_MIN_N,
    _pair_rows_par,
    _rhs_into_par,
)
from uavland.model.control import ExactGradientLaw, PaperLaw, RelativeLaw
from uavland.model.params import Params
from uavland.model.planar import law_refused
from uavland.model.potentials import BREAKDOWN_KEYS

# Code 2, the relative law, is the exact gradient (code 0) assembled into its own closed loop
# (forces.rhs_row_relative, force_jacobian._relative_rows); its L is L_rel (gaps._relative_rate).
LAW_CODES = {"exact": 0, "paper": 1, "relative": 2}

# The collision root function is min(gap, EVENT_GAP_CAP) (metres): see Kernels.event_gap.
EVENT_GAP_CAP = 1.0
EVENT_SKIN = 10.0  # metres of Verlet skin for the event's pair list
# Kernels.event_gap answers EVENT_GAP_CAP without the gap kernel while it provably is that; this
# much of the margin (metres) is kept back, far above the rounding of a gap (~1e-13 m)
EVENT_CLEAR_SLACK = 1e-6
# Kernels.diagnostics without a cut (n > 64) takes each sample's pair gaps from a cell list of
# the centres closer than this (metres) where that provably holds the smallest gap
DIAG_GAP_RADIUS = 50.0
# the threaded RHS's pairs: those of the cut's list closer than R (1 + NEAR_SKIN), filtered again
# once the two largest displacements add up to NEAR_SKIN R (see Kernels.local_pairs)
NEAR_SKIN = 0.05


@dataclass
class Kernels:
    """The compiled model of one scenario and law, as callables over state vectors.

    params: the scenario's :class:`~uavland.model.params.Params`; law: "exact", "paper" or
    "relative" (then :meth:`lyapunov` and :meth:`breakdown` are those of L_rel);
    interaction_radius: None (all pairs interact, the paper) or R in metres: two bodies
    whose centres are farther apart than R feel no mutual repulsion, with the term faded out
    smoothly from ``cut_start * R`` to R (see the module docstring). threaded: run the RHS,
    block Jacobian, preconditioner and gap checks on numba's threads (``NUMBA_NUM_THREADS``; the
    displacement checks of the Verlet lists stay on one thread, which is faster); None
    does so with an interaction radius from ``PARALLEL_MIN_N`` pairs. The threaded RHS adds the
    pair terms in a fixed chunk order: the same to the last bit on any thread count, equal to
    the serial one to rounding. With ``params.planar`` (``platform_motion: planar``) the
    platform z rows of :meth:`rhs`, :meth:`jacobian` and :meth:`block_jacobian` are zero and
    :meth:`block_preconditioner` inverts those masked blocks (:mod:`.planar`); :meth:`force`
    and :meth:`force_jacobian` stay the law's f and df/dq.
    """

    params: Params
    law: str = "exact"
    interaction_radius: float | None = None
    cut_start: float = 0.5
    threaded: bool | None = None

    def __post_init__(self):
        if self.law not in LAW_CODES:
            raise ValueError(f"law: no compiled kernel for {self.law!r}; one of {list(LAW_CODES)}")
        p = self.params
        if p.planar and self.law == "relative":
            raise ValueError(law_refused(self.law))
        self.planar = bool(p.planar)
        self.n = p.n
        self.code = LAW_CODES[self.law]
        c = np.ascontiguousarray
        self.delta = np.array(p.delta)  # writable: numba types read-only arrays apart
        # attraction shaping rides on the target rows: (n, 7) = tau_i, w, R, w, R
        self.shaped = p.attraction is not None
        if self.shaped and self.law == "paper":
            raise ValueError("attraction: the printed law (paper) has no attraction shaping")
        target = np.hstack([p.target, p.attraction]) if self.shaped else p.target
        # read-only as the other model arrays (Params' own): numba types read-only and writable
        # arrays apart, and every kernel would compile twice, once for each
        target.flags.writeable = False
        self._args = ModelArrays(  # the kernels take these unpacked, in this order
            uav_radius=c(p.uav_radius, dtype=float),
            platform_radius=c(p.platform_radius, dtype=float),
            target=c(target, dtype=float),
            workspace=c(p.workspace, dtype=float),
            obstacle_center=c(p.obstacle_center, dtype=float).reshape(-1, 3),
            obstacle_radius=c(p.obstacle_radius, dtype=float),
            beta=c(p.beta, dtype=float),
            gamma=c(p.gamma, dtype=float),
            alpha=c(p.alpha, dtype=float).reshape(p.n, -1),
            varsigma=c(p.varsigma, dtype=float).reshape(p.n, -1),
            zeta=c(p.zeta, dtype=float),
            psi=c(p.psi, dtype=float),
        )
        # avoid_other_platforms (not the paper): kappa_ij of UAV i against platform j != i,
        # carried by the pair lists' CROSS slots (a list without them when None: the paper)
        self._kappa = None if p.kappa is None else c(p.kappa, dtype=float)
        self._small_pairs = None
        # (state x_ref, margin m, event lists) where every listed gap exceeded the cap by more
        # than margin: see event_gap; None when unknown
        self._clear: tuple | None = None
        self.event_calls = 0  # event_gap calls, and those that ran the gap kernel
        self.event_kernel_calls = 0
        self._max_reach = 2.0 * max(p.uav_radius.max(), p.platform_radius.max())
        R = self.interaction_radius
        # each gain matrix's one off-diagonal value (Table I's gains) or NaN: a cut's lists are
        # rebuilt often, and filling their gains is cheaper than gathering them (pair_gains)
        gains = (self._args.zeta, self._args.psi, self._kappa)
        self._gain_values = [
            np.nan if g is None or R is None else off_diagonal_value(g) for g in gains
        ]
        if R is None:
            self.cut = np.array([-1.0, -1.0])
            every = all_pairs(self.n)
            self._all_cross = all_cross(self.n)
            self._all = self._with_gains(every, every, self._all_cross)
        else:
            R = float(R)
            if not (np.isfinite(R) and R > 0):
                raise ValueError(f"interaction_radius: must be a positive number, got {R}")
            rmax = 2.0 * max(p.uav_radius.max(), p.platform_radius.max())
            if self.cut_start * R <= rmax:
                raise ValueError(
                    f"interaction_radius: must exceed {rmax / self.cut_start:g} m "
                    f"(the cut must start beyond contact distance {rmax:g} m)"
                )
            self.cut = np.array([(self.cut_start * R) ** 2, R**2])
            self._all = None
            self._all_cross = None
        self._skin = 0.25 * (R or 0.0)
        self._list = None
        self._verlet_lists: dict = {}
        # numba threads for the RHS, the block Jacobian and preconditioner and the event's gap
        # kernel (see _rhs_into_par); by default with a cut from PARALLEL_MIN_N pairs
        self._cross = None  # (UAV i, platform j != i) pairs within R of the cut list
        if self.threaded is None:
            self.threaded = R is not None and self.n >= PARALLEL_MIN_N
        elif self.threaded and R is None:
            raise ValueError("threaded: the threaded kernels need an interaction_radius")
        self._chunks = np.empty((PAIR_CHUNKS, self.n, 8)) if self.threaded else None
        self._moves = _two_largest_moves_par if self.threaded else _two_largest_moves
        # the threaded event kernel's per-body references: a state (its centres), obstacle gaps
        rows = 2 * self.n if self.threaded else 0
        self._obstacle_refs = (np.zeros(6 * rows), np.full(rows, -np.inf))
        self._local = None  # the threaded RHS's pairs (see local_pairs)
        self._jac_chunks = None
        self._rows = None  # the all-pairs row sums' buffer (see _pair_rows)

    # -- what solver kernels take (the compiled loops call the kernels, not these methods) --
    @property
    def arrays(self) -> tuple:
        """The model's constant arrays as a plain tuple in :class:`ModelArrays` order (numba
        types a NamedTuple argument more slowly, see :mod:`~uavland.compiled.bundles`)."""
        return tuple(self._args)

    def kernel_arguments(self) -> tuple:
        """(law code, :attr:`arrays`, the all-pairs list or None, cut): what the solvers'
        kernels take to evaluate this model's law."""
        every = self.all_pairs
        return self.code, self.arrays, None if every is None else every[0], self.cut

    @property
    def all_pairs(self) -> tuple | None:
        """(pair list, (UAV i, platform j != i) pairs (K, 2)) of every pair, with their gains;
        None with an interaction radius (the lists then follow the state: :meth:`pair_lists`)."""
        if self._all is None:
            return None
        return self._all, self._all_cross

    @property
    def paper_pair_list(self) -> bool:
        """True when the pair list has the paper's 6 slots (no avoid_other_platforms)."""
        return self._kappa is None

    def pair_lists(self, x: np.ndarray) -> tuple:
        """(pairs, cross, reference, limit) for a loop that checks its own displacements at
        state x: every pair (reference empty, limit inf); with an interaction radius the cut's
        Verlet lists rebuilt at x, valid while no body is more than skin / 2 from ``reference``
        (12 n,) (limit = (skin / 2)^2, squared metres)."""
        if self._all is not None:
            return self._all, self._all_cross, np.empty(0), np.inf
        self._verlet_lists.pop("cut", None)
        pairs = self.pairs(x)
        reference = self._verlet_lists["cut"][1]
        return pairs, self.cross(x), reference, (0.5 * self._skin) ** 2

    def _with_gains(self, uav: np.ndarray, platform: np.ndarray, cross: np.ndarray) -> tuple:
        """The pair list (slots in :mod:`~uavland.compiled.bundles`) with contiguous
        per-pair gains; the transposes zeta^T, psi^T only without a cut (all-pairs loop);
        the (UAV i, platform j != i) pairs ``cross`` (K, 2) and their kappa_ij only with
        avoid_other_platforms (else the list has no CROSS slots)."""
        zeta, psi = self._args.zeta, self._args.psi
        if self.interaction_radius is None:
            zt = np.ascontiguousarray(zeta.T, dtype=float)
            pt = np.ascontiguousarray(psi.T, dtype=float)
        else:
            zt = pt = np.zeros((1, 1))
        if self._kappa is None:  # the paper: the 6-slot list (bundles.pair_list)
            cross = kappa = None
        else:
            cross = np.ascontiguousarray(cross, dtype=np.int64)
            kappa = pair_gains(self._kappa, cross, self._gain_values[2], both=False)
        gz = pair_gains(zeta, uav, self._gain_values[0])
        gp = pair_gains(psi, platform, self._gain_values[1])
        return pair_list(uav, gz, platform, gp, zt, pt, cross, kappa)

    # the pairs that interact at state x: all of them, or the neighbours within R
    def pairs(self, x: np.ndarray):
        """The pairs (i < j) that may interact at x, per body kind, with their gains (see
        :meth:`_with_gains`): all pairs, or with a cut a Verlet list per kind.

        The Verlet list of a kind holds the pairs of its bodies (UAVs, or platforms) closer
        than R + skin when it was built, and is rebuilt once the two largest displacements of
        any centres since add up to skin (no pair distance has shrunk by more); the terms of
        listed pairs beyond R are exactly zero, so the result is exact.
        """
        if self._all is not None:
            return self._all
        return self._cut_list(x, self._skin)

    def _cut_list(self, x: np.ndarray, keep: float):
        """The cut's Verlet list with its gains (see :meth:`pairs`), kept while the two
        largest displacements since it was built add up to less than ``keep``."""
        lists, fresh = self._verlet(x, "cut", self.interaction_radius, self._skin, keep)
        if fresh or self._list is None:
            self._list = self._with_gains(*lists)
            self._cross = lists[2]
        return self._list

    def local_pairs(self, x: np.ndarray) -> LocalPairs:
        """The threaded RHS's pairs at x (:class:`~uavland.compiled.local.LocalPairs`):
        those of :meth:`pairs` closer than R + near skin (``NEAR_SKIN`` R) where they were last
        filtered, in a local numbering made where the cut's list was built.

        Filtered again once the two largest displacements of any centres since add up to the
        near skin (no pair distance has shrunk by more), which keeps the RHS exact: a pair left
        out was at least R + near skin apart there (or, not in the cut's list, at least R +
        skin apart where that was built), so it is still beyond R, where its terms are zero.
        For the second case the cut's list is rebuilt before filtering once the two largest
        displacements since it was built add up to skin - near skin.
        """
        x = np.asarray(x, dtype=float)
        near = NEAR_SKIN * self.interaction_radius
        held = self._local
        if held is not None and self._moves(x, held.near_at) < near:
            return held
        pl = self._cut_list(x, self._skin - near)
        if held is None or held.cut_list is not pl:
            a = self._args[:10]
            held = LocalPairs(x, self.n, pl, a, self.delta, self.interaction_radius)
        held.filter(x, self.interaction_radius + near)
        self._local = held
        return held

    def cross(self, x: np.ndarray) -> np.ndarray:
        """The (UAV i, platform j != i) pairs (K, 2) whose contact :meth:`gaps` checks at x:
        all of them, or with a cut those of the cut's Verlet list."""
        if self._all_cross is not None:
            return self._all_cross
        self.pairs(x)
        return self._cross

    def _verlet(self, x: np.ndarray, key: str, radius: float, skin: float, keep=None):
        """((UAV pairs, platform pairs, (UAV i, platform j != i) pairs) (K, 2) each that may be
        closer than radius at x, rebuilt?).

        The lists hold the pairs closer than radius + skin where they were built and are
        kept while the two largest displacements of any centres since add up to less than
        ``keep`` (default skin): no distance between two centres has shrunk by more, so no
        pair outside them can have come within radius.
        """
        x = np.asarray(x, dtype=float)
        held = self._verlet_lists.get(key)
        keep = skin if keep is None else keep
        if held is not None and self._moves(x, held[1]) < keep:
            return held[0], False
        blocks = x.reshape(self.n, 4, 3)
        lists = verlet_lists(blocks[:, 0], blocks[:, 2], radius + skin, bool(self.threaded))
        self._verlet_lists[key] = (lists, x.copy())
        return lists, True

    def force(self, x: np.ndarray) -> np.ndarray:
        """The law's f, shape (2 n, 3)."""
        x = np.ascontiguousarray(x, dtype=float)
        if self.law == "relative":  # (2 g_p + g_v, g_p + g_v) from the exact gradient g
            g = _force(x, self.n, 0, *self._args, self.pairs(x), self.cut)[0]
            gp, gv = g[: self.n], g[self.n :]
            return np.concatenate([2.0 * gp + gv, gp + gv], axis=0)
        return _force(x, self.n, self.code, *self._args, self.pairs(x), self.cut)[0]

    def rhs(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """dx/dt (12 n,) at state x (12 n,)."""
        x = np.asarray(x, dtype=float)
        if out is None:
            out = np.empty_like(x)
        if self.threaded:
            lp = self.local_pairs(x)
            head = (x, out, lp.order, lp.xs, lp.outs, self.n, self.code, lp.delta, *lp.arrays)
            _rhs_into_par(*head, lp.near, self.cut, self._chunks)
        elif self._threaded_rows():
            rows = self._pair_rows(x)
            head = (x, out, self.n, self.code, self.delta, *self._args)
            _rhs_into_rows(*head, self._all, self.cut, rows)
        else:
            rhs_into(x, out, self.n, self.code, self.delta, *self._args, self.pairs(x), self.cut)
        if self.planar:
            hold_rhs(out, self.n)
        return out

    def _threaded_rows(self) -> bool:
        """Whether :meth:`rhs` takes the all-pairs row sums from numba's threads: no cut, from
        ``ROWS_THREADED_MIN_N`` pairs, and more than one numba thread (``simulate_many``'s
        workers run on one)."""
        return self._all is not None and self.n >= ROWS_THREADED_MIN_N and nb.get_num_threads() > 1

    def _pair_rows(self, x: np.ndarray) -> np.ndarray:
        """Both kinds' all-pairs row sums at x (2, n, 4) on numba's threads (read-only view,
        the type of ``forces.NO_ROWS``: the serial kernels take it as their ``rows``), for this
        law's force (the relative law's is the exact one's, as in ``forces.rhs_into``)."""
        if self._rows is None:
            self._rows = np.empty((2, self.n, 4))
        a = self._args
        code = 0 if self.law == "relative" else self.code
        _pair_rows_par(x, self.n, code, a.uav_radius, a.platform_radius, a.target, a.zeta,
                       a.psi, self._all, self._rows)  # fmt: skip
        view = self._rows.view()
        view.flags.writeable = False
        return view

    def bound(self):
        """(rhs(x, out), jacobian(x, J), event_gap(x)) with every constant argument bound.

        The same as :meth:`rhs`, :meth:`jacobian`, :meth:`event_gap`, minus the per-call Python
        work (argument checks, the pair list) where the pair list is constant (no cut, and
        n <= 64 for the event): solvers call these thousands of times.
        """
        if self._all is None or self.n > 64 or self.shaped:
            return self.rhs, self.jacobian, self.event_gap
        n, planar = self.n, self.planar
        head = (n, self.code, self.delta)
        rest = (*self._args, self._all, self.cut)
        every = all_pairs(n)
        gap_args = (n, *self._gap_args(), every, every, self._all_cross)
        rhs_kernel, jac_kernel, gap_kernel = rhs_into, dense_jac_into, min_gap

        def rhs(x, out):
            rhs_kernel(x, out, *head, *rest)
            if planar:
                hold_rhs(out, n)
            return out

        def jacobian(x, out):
            jac_kernel(x, out, *head, *rest)
            if planar:
                hold_rows(out, n)
            return out

        def event_gap(x):
            return min(gap_kernel(x, *gap_args), EVENT_GAP_CAP)

        return rhs, jacobian, event_gap

    def breakdown(self, x: np.ndarray) -> dict[str, float]:
        """L split into the parts of ``BREAKDOWN_KEYS`` (as potentials.lyapunov_breakdown)."""
        return dict(zip(BREAKDOWN_KEYS, self._parts(x).tolist(), strict=True))

    def _parts(self, x: np.ndarray) -> np.ndarray:
        """(9,) the parts of L (L_rel for the relative law) at x, in ``BREAKDOWN_KEYS`` order."""
        x = np.ascontiguousarray(x, dtype=float)
        parts = _force(x, self.n, 0, *self._args, self.pairs(x), self.cut)[1]
        if self.law == "relative":
            relative_kinetic(x, self.n, parts)
        return parts

    def lyapunov(self, x: np.ndarray) -> float:
        """L(x) of eq. (14) (with the pair cut if an interaction radius is set); L_rel(x) for
        the relative law."""
        return float(self._parts(x).sum())

    def force_jacobian(self, x: np.ndarray) -> np.ndarray:
        """d f / d positions, shape (2 n, 2 n, 3, 3) (dense; small n only)."""
        x = np.ascontiguousarray(x, dtype=float)
        relative = self.law == "relative"  # (2 dg_p + dg_v, dg_p + dg_v) from the exact one
        code = 0 if relative else self.code
        df = _force_jac(x, self.n, code, *self._args, self.pairs(x), self.cut, True)[1]
        if relative:
            dp, dv = df[: self.n].copy(), df[self.n :].copy()
            df[: self.n], df[self.n :] = 2.0 * dp + dv, dp + dv
        if self.shaped:
            n, i = self.n, np.arange(self.n)
            B = self._shaping_blocks(x)
            for lb in range(2):
                for lc in range(2):
                    df[i + lb * n, i + lc * n] += B[:, lb, lc]
        return df

    def _shaping_blocks(self, x: np.ndarray) -> np.ndarray:
        """The attraction shaping's share of df/dq per pair (n, 2, 2, 3, 3) under this law
        (the relative law's is the exact law's, mixed: ``huber.relative_mix``)."""
        B = shaping_blocks(x, self.n, *self._args[:10], self.pairs(x), self.cut)
        return relative_mix(B) if self.law == "relative" else B

    def jacobian(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Dense closed-loop Jacobian (12 n, 12 n)."""
        x = np.asarray(x, dtype=float)
        if out is None:
            out = np.empty((12 * self.n, 12 * self.n))
        pr = self.pairs(x)
        dense_jac_into(x, out, self.n, self.code, self.delta, *self._args, pr, self.cut)
        if self.shaped:  # velocity rows hold -df/dq
            B = self._shaping_blocks(np.ascontiguousarray(x))
            for i in range(self.n):
                for lb in range(2):
                    for lc in range(2):
                        r, c = 12 * i + 6 * lb + 3, 12 * i + 6 * lc
                        out[r : r + 3, c : c + 3] -= B[i, lb, lc]
        if self.planar:
            hold_rows(out, self.n)
        return out

    def block_jacobian(self, x: np.ndarray) -> np.ndarray:
        """Per-pair diagonal 12 x 12 blocks (n, 12, 12) of the closed-loop Jacobian."""
        x = np.asarray(x, dtype=float)
        if self.threaded:
            if self._jac_chunks is None:
                self._jac_chunks = np.empty((PAIR_CHUNKS, self.n, 2, 2, 3, 3))
            head = (x, self.n, self.code, self.delta, *self._args[:10])
            blocks = _block_jac_par(*head, self.pairs(x), self.cut, self._jac_chunks)
        else:
            pr = self.pairs(x)
            blocks = _block_jac(x, self.n, self.code, self.delta, *self._args, pr, self.cut)
        if self.shaped:  # velocity rows hold -df/dq
            B = self._shaping_blocks(np.ascontiguousarray(x))
            for lb in range(2):
                for lc in range(2):
                    r, c = 6 * lb + 3, 6 * lc
                    blocks[:, r : r + 3, c : c + 3] -= B[:, lb, lc]
        if self.planar:
            hold_block_rows(blocks)
        return blocks

    def block_preconditioner(self, blocks: np.ndarray, gamma: float):
        """(I - gamma J_ii)^-1 of the blocks (n, 12, 12) as an apply(r, z) function (of the
        blocks as given: with planar, those of :meth:`block_jacobian`, held rows zero)."""
        if self.planar:
            if self.threaded:
                pair = (block_schur_factor_par, block_schur_apply_par)
            else:
                pair = (block_schur_factor, block_schur_apply)
            return planar_preconditioner(blocks, gamma, *pair)
        if self.threaded:
            sinv, cvp = block_schur_factor_par(blocks, gamma)
            return lambda r, z: block_schur_apply_par(sinv, cvp, gamma, r, z)
        sinv, cvp = block_schur_factor(blocks, gamma)
        return lambda r, z: block_schur_apply(sinv, cvp, gamma, r, z)

    def block_product(self, blocks: np.ndarray):
        """blockdiag(blocks) (n, 12, 12) times a vector, as a product(v, out) function (out
        (12 n,) written): CVODE-Krylov's Jacobian-vector product with ``jv="blocks"``."""
        apply = block_apply_par if self.threaded else block_apply
        return lambda v, out: apply(blocks, v, out)

    def min_gap(self, x: np.ndarray) -> float:
        """The smallest surface gap (m) of state x (walls, obstacles, other bodies)."""
        x = np.asarray(x, dtype=float)
        pr = self.pairs(x)
        cross = self.cross(x)
        return float(min_gap(x, self.n, *self._gap_args(), pr[UAV], pr[PLATFORM], cross))

    def event_gap(self, x: np.ndarray) -> float:
        """min(smallest surface gap, EVENT_GAP_CAP): the solvers' collision root function.

        Equal to :meth:`min_gap` wherever that is below the cap, so it has the same zero
        crossings, but it needs only the pairs of bodies closer than contact + cap: a Verlet
        list (cell list, EVENT_SKIN) for n > 64; capping keeps it continuous as pairs enter
        and leave the list.

        For n > 64 it also skips the gap kernel while the answer is provably the cap. Every gap
        (wall, obstacle, body pair, the own-platform side gap) moves by at most the sum d of
        the two largest displacements of any centres. So once the smallest listed gap at x_ref
        exceeds the cap by m, every listed gap at x is above the cap while d < m (less
        EVENT_CLEAR_SLACK), and the pairs not listed are beyond contact + cap while the list
        holds: the value is exactly EVENT_GAP_CAP, as the kernel would give. No contact can be
        missed; ``event_calls`` and ``event_kernel_calls`` count the calls and the kernel runs.
        The threaded kernel also skips each body's obstacle gaps while they are provably above
        the cap (``gaps._min_gap_par``): the same value.
        """
        x = np.asarray(x, dtype=float)
        self.event_calls += 1
        if self.n <= 64:  # all pairs are cheaper than building a cell list
            if self._small_pairs is None:
                self._small_pairs = (*(all_pairs(self.n),) * 2, all_cross(self.n))
            lists = self._small_pairs
        else:
            lists = self._verlet(x, "event", self._max_reach + EVENT_GAP_CAP, EVENT_SKIN)[0]
            clear = self._clear
            if clear is not None and clear[2] is lists:
                if self._moves(x, clear[0]) < clear[1]:
                    return EVENT_GAP_CAP
        self.event_kernel_calls += 1
        if self.threaded:  # each body's obstacle gaps skipped while above the cap (see there)
            above = (*self._obstacle_refs, EVENT_GAP_CAP + EVENT_CLEAR_SLACK)
            g = float(_min_gap_par(x, self.n, *self._gap_args(), *lists, *above))
        else:
            g = float(min_gap(x, self.n, *self._gap_args(), *lists))
        margin = g - EVENT_GAP_CAP - EVENT_CLEAR_SLACK
        self._clear = (x.copy(), margin, lists) if self.n > 64 and margin > 0 else None
        return min(g, EVENT_GAP_CAP)

    def gaps(self, x: np.ndarray) -> np.ndarray:
        """Smallest gap of each clearance kind, (8,), order of metrics.CLEARANCE_KINDS."""
        x = np.asarray(x, dtype=float)
        pr = self.pairs(x)
        return _gaps(x, self.n, *self._gap_args(), pr[UAV], pr[PLATFORM], self.cross(x))

    def gaps_where(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`gaps` and where each smallest gap is, (8, 2) (see ``_gaps_arg``)."""
        x = np.asarray(x, dtype=float)
        pr = self.pairs(x)
        return _gaps_arg(x, self.n, *self._gap_args(), pr[UAV], pr[PLATFORM], self.cross(x))

    def _gap_args(self):
        a = self._args
        rp, rv, eta, oc, ro = (
            a.uav_radius,
            a.platform_radius,
            a.workspace,
            a.obstacle_center,
            a.obstacle_radius,
        )
        return rp, rv, eta, oc, ro

    def diagnostics(self, Y: np.ndarray):
        """(parts (T, 9), rate (T,), dissipation (T,), gaps (T, 8), commanded accelerations
        (T, 2 n, 3)) for states Y (T, 12 n). The accelerations are those of
        :func:`uavland.analysis.feasibility.commanded_acceleration` to rounding (another
        specialisation of the same force kernel, with the same pairs)."""
        Y = np.ascontiguousarray(Y, dtype=float)
        if self._all is not None and self.n > 64:
            *head, accel = self._diagnostics_listed(Y)
        elif self._all is not None:
            head = (Y, self.n, self.code, self.delta, *self._args)
            *head, accel = _diagnostics(*head, self._all, self.cut, self._all_cross)
        else:  # with a cut: each sample on the cut's Verlet list
            out = [[], [], [], [], []]
            for x in Y:
                args = (x[None, :], self.n, self.code, self.delta, *self._args)
                r = _diagnostics(*args, self.pairs(x), self.cut, self.cross(x))
                for lst, v in zip(out, r, strict=True):
                    lst.append(v)
            *head, accel = (np.concatenate(v) for v in out)
        if self.planar:
            accel[:, self.n :, 2] = 0.0  # the held z command (law_rows' held)
        return (*head, accel)

    def _diagnostics_listed(self, Y: np.ndarray):
        """:meth:`diagnostics` without a cut for n > 64: L, its rate and the force from every
        pair, as before, but each sample's pair gaps (UAV pairs, platform pairs, UAV i -
        platform j) from cell lists instead of all O(n^2) pairs: of the centres closer than
        r = DIAG_GAP_RADIUS, then 2 r, 4 r, 8 r for a kind not yet settled, then all pairs.
        Exact: a pair left out of a list of radius r has its centres at least r apart, so its
        gap is at least r - (largest radius sum); a kind is settled once its smallest listed
        gap is below that bound (less EVENT_CLEAR_SLACK). The same numbers as the all-pairs
        loop (a minimum is exact)."""
        n = self.n
        no_gain = np.zeros((0, 2))
        slack = self._max_reach + EVENT_CLEAR_SLACK
        kinds = (2, 5, 6)  # uav_uav, platform_platform, uav_platform (metrics.CLEARANCE_KINDS)
        out = [[], [], [], [], []]
        for x in Y:
            blocks = x.reshape(n, 4, 3)
            radius = DIAG_GAP_RADIUS
            uu, vv, cross = verlet_lists(blocks[:, 0], blocks[:, 2], radius, False)
            listed = (uu, no_gain, vv, no_gain, *self._all[4:])  # force: the ZETA_T/PSI_T loop
            head = (x[None, :], n, self.code, self.delta, *self._args)
            r = _diagnostics(*head, listed, self.cut, cross)
            gaps = r[3][0]
            open_kinds = [k for k in kinds if gaps[k] > radius - slack]
            while open_kinds:
                if radius < 8 * DIAG_GAP_RADIUS:
                    radius *= 2
                    lists = verlet_lists(blocks[:, 0], blocks[:, 2], radius, False)
                else:  # all pairs: every kind settles
                    radius = np.inf
                    lists = (self._all[UAV], self._all[PLATFORM], self._all_cross)
                wider = _gaps(x, n, *self._gap_args(), *lists)
                bound = radius - slack
                for k in list(open_kinds):
                    if wider[k] <= bound or radius == np.inf:
                        gaps[k] = wider[k]
                        open_kinds.remove(k)
            for lst, v in zip(out, r, strict=True):
                lst.append(v)
        return tuple(np.concatenate(v) for v in out)  # the force is every pair's: as law_rows


def has_kernel(law) -> bool:
    """True if the law has compiled kernels: the built-in "exact", "paper" and "relative"
    classes (a subclass may change ``force``, so it has none)."""
    return type(law) in (ExactGradientLaw, PaperLaw, RelativeLaw)


def compiled_model(params: Params, law, interaction_radius: float | None = None) -> Kernels | None:
    """The compiled kernels for this law, or None if the law has none (a user-defined law).

    law: a :class:`uavland.model.control.ControlLaw`; only the built-in "exact", "paper" and
    "relative" classes have kernels (a subclass may change ``force``, so it gets none).
    """
    if not has_kernel(law):
        if interaction_radius is not None:
            raise ValueError(
                "interaction_radius: only the built-in 'exact', 'paper' and 'relative' laws"
            )
        return None
    return Kernels(params, law.name, interaction_radius)
