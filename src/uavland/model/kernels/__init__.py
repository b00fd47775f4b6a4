"""Compiled (numba, ``cache=True``) kernels of the model: RHS, L and its breakdown, Jacobian.

Files by role: ``_jit`` (decorators; the cache keyed by a hash of every file here, so a
changed helper can never leave its callers' cache stale), ``cut`` (the smooth pair cut),
``pairs`` (all pairs, cell-list neighbours, Verlet checks), ``forces`` (f, L and the RHS on one
thread), ``threaded`` (the RHS on numba threads), ``jacobian`` (dense and block Jacobians),
``precond`` (the block preconditioner), ``gaps`` (surface gaps, events, diagnostics),
``shaping`` (the attraction shaping's owner prologue and Jacobian share, uavland.shaping),
``sampled`` (the sampled-data loop of uavland.sampled), ``planar`` (the held platform z
rows of ``platform_motion: planar``), ``radau`` and ``radau_linalg`` (the compiled Radau
IIA 5 loop of the ``radau-jit`` back-end), ``cvode_calls`` (CVODE's callbacks as C functions
and its compiled step loop: the ``cvode`` back-end's compiled path; imported on first use),
``steppoly`` (the dense output of CVODE's steps) and ``facade`` (:class:`Kernels`,
the one object the rest of uavland calls).

These compute exactly what :mod:`uavland.model.potentials`, :mod:`uavland.model.control` and
:mod:`uavland.model.jacobian` compute (tests compare the two to rounding); the numpy modules
stay the readable reference, these are what the solvers call.

Every term of eq. (14) is c * G * phi(H): G an owner auxiliary function (Gp_i or Gv_i), H an
avoidance function (W, F or M) and phi(H) = 1 / H. With an *interaction radius* (see
:class:`Kernels`) the pair terms use phi(M) = s(M) / M instead, where s is a C^5 (degree 11)
smoothstep falling from 1 to 0 as the centre distance of the two bodies goes from
``r_in = cut_start * R`` to ``R``, so L stays C^5 and the exact law is still its gradient.
That cut is a departure from the paper (docs/performance.md).

For one term the force (gradient) and its derivative, with slots X, Y over the bodies that G
and H depend on, are::

    f_X  += c phi dGp_X  + [X in hrow] m c G phi' dH_X
    J_XY += c phi d2G_XY + c phi' dGp_X dH_Y'
            + [X in hrow] m (c phi' dH_X dG_Y' + c G phi'' dH_X dH_Y' + c G phi' d2H_XY)

The exact law has dGp = dG, hrow = every slot, m = 1 (the Hessian of L). The printed law
(``PaperLaw``) has dGp = the printed platform weight (zp - zv instead of the landing offset),
hrow = the owner body only, m = 2 for pair terms (see :class:`uavland.model.control.PaperLaw`).

State layout (:mod:`uavland.model.state`): x[12 i + 0:3] uav_pos_i, 3:6 uav_vel_i,
6:9 platform_pos_i, 9:12 platform_vel_i. Body numbering as in potentials: UAV i -> i,
platform i -> n + i.
"""

from __future__ import annotations

from uavland.model.kernels import _jit
from uavland.model.kernels import radau as radau  # defined under the keyed cache too
from uavland.model.kernels import sampled as sampled
from uavland.model.kernels import steppoly as steppoly
from uavland.model.kernels.cut import _pair_phi
from uavland.model.kernels.facade import (
    EVENT_GAP_CAP,
    EVENT_SKIN,
    LAW_CODES,
    Kernels,
    compiled_model,
)
from uavland.model.kernels.pairs import neighbour_pairs
from uavland.model.kernels.precond import (
    block_apply,
    block_apply_par,
    block_inverse,
    block_schur_apply,
    block_schur_apply_par,
    block_schur_factor,
    block_schur_factor_par,
)
from uavland.model.kernels.threaded import PAIR_CHUNKS, PARALLEL_MIN_N
from uavland.model.potentials import BREAKDOWN_KEYS

_jit.restore_cache_dir()  # every kernel is defined: numba's own setting back for other code

__all__ = [
    "Kernels",
    "compiled_model",
    "LAW_CODES",
    "BREAKDOWN_KEYS",
    "EVENT_GAP_CAP",
    "EVENT_SKIN",
    "PAIR_CHUNKS",
    "PARALLEL_MIN_N",
    "neighbour_pairs",
    "block_inverse",
    "block_apply",
    "block_apply_par",
    "block_schur_factor",
    "block_schur_apply",
    "block_schur_factor_par",
    "block_schur_apply_par",
    "_pair_phi",
]
