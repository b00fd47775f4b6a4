"""CVODE with GMRES driven through ctypes, with its vector operations on numba's threads.

The ``cvode-krylov`` run of a large model spends a third of its time inside CVODE itself:
the Nordsieck history, the error test and GMRES are operations on vectors of 12 n entries
(~4 ms a step at n = 10,000, perf), on one thread in SUNDIALS' serial N_Vector, and its norms
are one chain of dependent additions. scikit-sundae makes CVODE's vectors inside its Cython
object, where Python cannot reach them. This module makes the vectors, the GMRES solver
(SPGMR, left preconditioning, the same Krylov dimension) and the CVODE object itself through
ctypes, from the SUNDIALS libraries scikit-sundae ships
(:func:`uavland.solvers.cvode_jit.library_folder`), with scikit-sundae's solver settings, and
hands CVODE Python callbacks (ctypes ``CFUNCTYPE``) for the RHS, the root function, the
preconditioner and J v: the same :class:`KrylovCalls` that the scikit-sundae path calls.

With ``threaded_ops`` the state vector's ops table gets the C functions of
:mod:`uavland.solvers.nvector_ops` in place of the serial ones before anything clones
it, so every vector of CVODE and GMRES runs them: the element-wise operations give the same
bits (but for a linear sum with a = +-b: see there), the norms and dot products differ at
rounding level (another order of the sums), so the steps differ from scikit-sundae's there.
Without it the run is scikit-sundae's step by step (the same steps and bits; tested).

With ``block_solve`` the SPGMR solver's operations are replaced by :class:`BlockSolve`'s:
each Newton system is solved by one preconditioner application, without GMRES.

Used by ``integrate_cvode`` for a threaded model's Krylov run stepped from Python
(``vector_threads``) and for every ``linear="blocks"`` run, when
:func:`uavland.solvers.cvode_jit.available`.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable

import numpy as np

from uavland.solvers import cvode_jit
from uavland.solvers.base import Outcome
from uavland.solvers.recorder import Recorder

__all__ = [
    "BlockSolve",
    "KrylovCalls",
    "run_krylov",
    "step_loop",
    "install_threaded_ops",
    "SUN_PREC_LEFT",
]

SUN_PREC_LEFT = 1  # SUNDIALS' preconditioning side (scikit-sundae's CVODEPrecond default)
CV_ONE_STEP = 2  # CVode's itask: return after each internal step
_OPS_SLOTS = 64  # function pointers of N_Vector_Ops searched (SUNDIALS 7.x has 57)
_LS_SLOTS = 24  # and of SUNLinearSolver_Ops (16 in the SUNDIALS that scikit-sundae ships)

_d, _i, _p = ctypes.c_double, ctypes.c_int, ctypes.c_void_p
_RHS = ctypes.CFUNCTYPE(_i, _d, _p, _p, _p)
_ROOT = ctypes.CFUNCTYPE(_i, _d, _p, ctypes.POINTER(_d), _p)
_PSETUP = ctypes.CFUNCTYPE(_i, _d, _p, _p, _i, ctypes.POINTER(_i), _d, _p)
_PSOLVE = ctypes.CFUNCTYPE(_i, _d, _p, _p, _p, _p, _d, _d, _i, _p)
_JTIMES = ctypes.CFUNCTYPE(_i, _p, _p, _d, _p, _p, _p, _p)
# a SUNLinearSolver's operations that BlockSolve replaces, and the CVLS calls it is handed
_LS_SETPREC = ctypes.CFUNCTYPE(_i, _p, _p, _p, _p)  # (LS, P_data, pset, psolve)
_LS_SETUP = ctypes.CFUNCTYPE(_i, _p, _p)  # (LS, A)
_LS_SOLVE = ctypes.CFUNCTYPE(_i, _p, _p, _p, _p, _d)  # (LS, A, x, b, tol)
_LS_ITERS = ctypes.CFUNCTYPE(_i, _p)
_LS_RESNORM = ctypes.CFUNCTYPE(_d, _p)
_PSET = ctypes.CFUNCTYPE(_i, _p)  # SUNPSetupFn(P_data)
_PSOL = ctypes.CFUNCTYPE(_i, _p, _p, _p, _d, _i)  # SUNPSolveFn(P_data, r, z, tol, lr)
SUNLS_PSOLVE_FAIL_UNREC = -808  # sundials_errors.h
SUNLS_CONV_FAIL = 802  # a recoverable failure: CVODE retries the step


class KrylovCalls:
    """What CVODE calls on the model: the RHS (counted), the collision root function, the
    dense Jacobian (counted; the dense solver), and for GMRES the block preconditioner's
    set-up and solve and J v from the block Jacobian (``jv`` "blocks"; with "dq" CVODE forms
    difference quotients of the RHS itself).

    ``psetup`` keeps the blocks while CVODE says they are still good (``jok``), and returns
    whether it made new ones; ``nfev`` and ``njev`` count the RHS calls and the block
    Jacobians."""

    def __init__(self, model, jv: str):
        self.model, self.jv = model, jv
        self._rhs, self._jac, self._gap = model.bound()
        self.nfev = self.njev = 0
        self.blocks = self.product = self.apply = None
        self.gamma = 0.0  # the gamma of the preconditioner's last set-up

    def rhs(self, y: np.ndarray, yp: np.ndarray) -> None:
        self.nfev += 1
        self._rhs(y, yp)

    def gap(self, y: np.ndarray) -> float:
        return self._gap(y)

    def jacobian(self, y: np.ndarray, J: np.ndarray) -> None:
        self.njev += 1
        self._jac(y, J)

    def psetup(self, y: np.ndarray, jok: bool, gamma: float) -> bool:
        new = not (jok and self.blocks is not None)
        if new:
            self.blocks = self.model.block_jacobian(y)
            self.product = self.model.block_product(self.blocks)
            self.njev += 1
        # (I - gamma J_ii)^-1 through the 6 x 6 Schur complement (exact; see kernels)
        self.apply = self.model.block_preconditioner(self.blocks, gamma)
        self.gamma = gamma
        return new

    def psolve(self, r: np.ndarray, z: np.ndarray) -> None:
        self.apply(r, z)

    def jtimes(self, v: np.ndarray, jv: np.ndarray) -> None:
        # J v ~ blockdiag(J_ii) v with the blocks of the last psetup (CVODE calls it before
        # the first solve, and again with jok False when a Newton iteration fails)
        self.product(v, jv)


class _Views:
    """numpy views (m,) of N_Vectors' data, made once per vector (CVODE keeps its vectors for
    the whole run)."""

    def __init__(self, lib, m: int):
        self._data, self._m, self._made = lib.N_VGetArrayPointer, m, {}

    def __call__(self, nv) -> np.ndarray:
        address = self._data(nv)
        view = self._made.get(address)
        if view is None:
            view = np.ctypeslib.as_array((ctypes.c_double * self._m).from_address(address))
            self._made[address] = view
        return view


class BlockSolve:
    """CVODE's Newton systems (I - gamma J) x = b solved with the block-diagonal Jacobian
    alone, by one application of the preconditioner: x = (I - gamma_p J_ii)^-1 b, scaled by
    2 / (1 + gamma / gamma_p) when gamma has changed since the set-up (gamma_p), as CVODE
    scales a direct solver's correction. This is the solution that GMRES converges to with
    ``jv="blocks"`` (the same block Jacobian as the operator and the preconditioner), without
    its Krylov vectors, J v products and second preconditioner solve.

    Made of an SPGMR solver (Krylov dimension 1) whose ops table gets these functions in
    place of its set-up, solve, preconditioner set-up, iteration count and residual norm:
    the slots are found by the SPGMR functions' addresses, not by a struct layout. CVODE's
    linear-solver interface still calls the preconditioner through its own functions, which
    pass the Jacobian-reuse hint (jok) and gamma as they do for GMRES."""

    # SPGMR's function -> the C callback (an attribute made in __init__) that replaces it
    _REPLACED = {
        "SUNLinSolSetPreconditioner_SPGMR": "_c_setprec",
        "SUNLinSolSetup_SPGMR": "_c_setup",
        "SUNLinSolSolve_SPGMR": "_c_solve",
        "SUNLinSolNumIters_SPGMR": "_c_iters",
        "SUNLinSolResNorm_SPGMR": "_c_resnorm",
    }

    def __init__(self, lib, LS, mem, calls: KrylovCalls, raised: list) -> None:
        from uavland.solvers.cvode_calls import read_pointer

        self.lib, self.mem, self.calls = lib, mem, calls
        self.pdata = self.pset = self.psol = None
        self._gamma = ctypes.c_double()
        self._c_setprec = _LS_SETPREC(self._setprec)
        self._c_setup = _LS_SETUP(_guarded(self._setup, raised))
        self._c_solve = _LS_SOLVE(_guarded(self._solve, raised, SUNLS_PSOLVE_FAIL_UNREC))
        self._c_iters = _LS_ITERS(lambda _ls: 0)
        self._c_resnorm = _LS_RESNORM(lambda _ls: 0.0)
        spgmr = lib.sunlinsolspgmr
        ours = {
            ctypes.cast(getattr(spgmr, name), _p).value: ctypes.cast(getattr(self, attr), _p).value
            for name, attr in self._REPLACED.items()
        }
        # the ops table: the field of LS (after its content) whose first slot is gettype
        gettype = ctypes.cast(spgmr.SUNLinSolGetType_SPGMR, _p).value
        tables = [read_pointer(LS, 8 * k) for k in (1, 2)]
        tables = [t for t in tables if t and read_pointer(t, 0) == gettype]
        if not tables:
            raise OSError("SUNLinearSolver layout not recognised: its ops table")
        free = ctypes.cast(spgmr.SUNLinSolFree_SPGMR, _p).value  # the table's last slot
        _replace_slots(tables[0], _LS_SLOTS, free, ours, "SUNLinearSolver")

    def _setprec(self, _ls, pdata, pset, psol) -> int:
        self.pdata = pdata
        self.pset = _PSET(pset) if pset else None
        self.psol = _PSOL(psol) if psol else None
        return 0

    def _setup(self, _ls, _A) -> int:
        return self.pset(self.pdata)

    def _solve(self, _ls, _A, x, b, tol) -> int:
        flag = self.psol(self.pdata, b, x, tol, SUN_PREC_LEFT)
        if flag < 0:
            return SUNLS_PSOLVE_FAIL_UNREC
        if flag > 0:
            return SUNLS_CONV_FAIL
        self.lib.CVodeGetCurrentGamma(self.mem, ctypes.byref(self._gamma))
        ratio = self._gamma.value / self.calls.gamma
        if ratio != 1.0:  # as cvLsSolve scales a direct solver's x: N_VScale (threaded or not)
            self.lib.N_VScale(2.0 / (1.0 + ratio), x, x)
        return 0


def _guarded(fn, raised: list, failed: int = -1):
    """fn as a C callback body: its flag (None for 0), or, if it raises, the exception kept in
    raised and CVODE told ``failed`` (an unrecoverable failure, so it returns at once);
    run_krylov raises it again."""

    def call(*args):
        try:
            return fn(*args) or 0
        except BaseException as exc:  # noqa: BLE001 (KeyboardInterrupt too: raised again)
            raised.append(exc)
            return failed

    return call


def _replace_slots(table: int, size: int, last: int, replacements: dict, what: str) -> int:
    """In the ops table at address ``table`` (at most ``size`` function pointers, ending with
    the one whose address is ``last``), every slot holding a key of ``replacements`` (function
    addresses) gets its value; returns how many functions were replaced, and raises OSError
    unless all of them were found (a function may fill more than one slot)."""
    slots = (_p * size).from_address(table)
    found = [k for k in range(size) if slots[k] == last]
    if not found:
        raise OSError(f"{what} ops table: its last operation not found")
    replaced = set()
    for k in range(found[0]):
        address = replacements.get(slots[k])
        if address is not None:
            replaced.add(slots[k])
            slots[k] = address
    if len(replaced) != len(replacements):
        raise OSError(f"{what} ops table: found {len(replaced)} of {len(replacements)} operations")
    return len(replaced)


def run_krylov(
    calls: KrylovCalls,
    x0: np.ndarray,
    t_end: float,
    rtol: float,
    atol: float,
    save,
    progress: Callable[[float], None] | None = None,
    krylov_dim: int = 12,
    threaded_ops: bool = True,
    block_solve: bool = False,
) -> dict:
    """CVODE BDF with SPGMR from x0 (m,) to t_end, stepped from Python: the run dict of
    ``cvode._solve_step_by_step`` (samples as ``save``, a
    :class:`~uavland.solvers.base.SaveAt`, asks). rtol, atol: as CVODE takes them (already
    scaled). threaded_ops: the vector operations on numba's threads (see the module docstring);
    block_solve: the Newton systems solved by :class:`BlockSolve` instead of GMRES."""
    lib = cvode_jit._sundials()
    check = lib.check
    m = x0.size
    view = _Views(lib, m)
    raised: list = []

    def rhs(_t, y, yp, _data):
        calls.rhs(view(y), view(yp))

    def root(_t, y, g, _data):
        g[0] = calls.gap(view(y))

    def psetup(_t, y, _fy, jok, jcur, gamma, _data):
        jcur[0] = 1 if calls.psetup(view(y), bool(jok), gamma) else 0

    def psolve(_t, _y, _fy, r, z, _gamma, _delta, _lr, _data):
        calls.psolve(view(r), view(z))

    def jtimes(v, jv, _t, _y, _fy, _data, _tmp):
        calls.jtimes(view(v), view(jv))

    # the C callbacks: locals, alive until CVODE is freed below
    c_rhs = _RHS(_guarded(rhs, raised))
    c_root = _ROOT(_guarded(root, raised))
    c_psetup = _PSETUP(_guarded(psetup, raised))
    c_psolve = _PSOLVE(_guarded(psolve, raised))
    c_jtimes = _JTIMES(_guarded(jtimes, raised)) if calls.jv == "blocks" else None
    ctx, mem = _p(), _p()
    yy = dky = LS = None
    try:
        check(lib.SUNContext_Create(0, ctypes.byref(ctx)), "SUNContext_Create")
        lib.SUNContext_ClearErrHandlers(ctx)  # flags are returned; nothing printed
        yy = lib.N_VNew_Serial(m, ctx)
        if threaded_ops:  # before anything clones yy: CVODE's and SPGMR's vectors inherit it
            install_threaded_ops(lib, yy, m)
        dky = lib.N_VNew_Serial(m, ctx)
        y_view, dky_view = view(yy), view(dky)
        y_view[:] = x0
        mem.value = lib.CVodeCreate(cvode_jit.CV_BDF, ctx)
        check(lib.CVodeInit(mem, c_rhs, 0.0, yy), "CVodeInit")
        check(lib.CVodeSStolerances(mem, rtol, atol), "CVodeSStolerances")
        LS = lib.SUNLinSol_SPGMR(yy, SUN_PREC_LEFT, 1 if block_solve else krylov_dim, ctx)
        if not LS:
            raise MemoryError("SUNLinSol_SPGMR returned NULL")
        if block_solve:
            block = BlockSolve(lib, LS, mem, calls, raised)  # noqa: F841 (alive while CVODE runs)
        check(lib.CVodeSetLinearSolver(mem, LS, None), "CVodeSetLinearSolver")
        check(lib.CVodeSetPreconditioner(mem, c_psetup, c_psolve), "CVodeSetPreconditioner")
        if c_jtimes is not None and not block_solve:
            check(lib.CVodeSetJacTimes(mem, None, c_jtimes), "CVodeSetJacTimes")
        cvode_jit.scikit_sundae_settings(lib, mem, c_root, t_end)
        views = (y_view, dky, dky_view)
        return _steps(lib, mem, yy, x0, t_end, save, progress, views, raised)
    finally:
        if mem.value:
            lib.CVodeFree(ctypes.byref(mem))
        if LS:
            lib.SUNLinSolFree(LS)
        for v in (yy, dky):
            if v:
                lib.N_VDestroy(v)
        if ctx.value:
            lib.SUNContext_Free(ctypes.byref(ctx))


def install_threaded_ops(lib, nv, m: int) -> int:
    """Put the C functions of :mod:`uavland.solvers.nvector_ops` into the ops table of
    the serial N_Vector nv (m entries) in place of the serial operations they replace; returns
    how many. The table's slots are found by the serial functions' addresses (not by a struct
    layout), and the length and data pointer that the C functions read are checked first."""
    from uavland.solvers import nvector_ops
    from uavland.solvers.cvode_calls import read_pointer

    content = read_pointer(nv, 0)
    length = ctypes.c_int32.from_address(content).value
    if length != m or lib.N_VGetLength(nv) != m:
        raise OSError("N_Vector layout not recognised: its length")
    if read_pointer(content, nvector_ops.DATA_OFFSET) != lib.N_VGetArrayPointer(nv):
        raise OSError("N_Vector layout not recognised: its data pointer")
    table_address = read_pointer(nv, 8)  # N_Vector: content, ops, sunctx
    serial = {
        ctypes.cast(getattr(lib.nvecserial, name), _p).value: fn.address
        for name, fn in nvector_ops.OPS.items()
    }
    last = ctypes.cast(lib.nvecserial.N_VPrintFile_Serial, _p).value  # the table's last slot
    # (the local reductions hold some serial functions a second time: both slots replaced)
    return _replace_slots(table_address, _OPS_SLOTS, last, serial, "N_Vector")


def step_loop(x0, t_end: float, save, progress, advance, interpolate) -> dict:
    """CVODE stepped from Python to t_end, samples kept as ``save`` (a
    :class:`~uavland.solvers.base.SaveAt`) asks, ``progress`` called after every step: the run
    dict of ``cvode.integrate_cvode``. advance(): one step, (t, y (a fresh array), stopped at
    the root?), or CVODE's failure text (str); interpolate(ts): the states (k, m) at times ts
    within the last step."""
    rec = Recorder(x0, save)
    keep_steps = save.max_points is None  # the dense output needs every step
    steps_t, steps_y = [0.0], [x0.copy()]
    t_prev, steps, outcome, message, hit = 0.0, 0, Outcome.REACHED_END, "", False
    y_prev = x0
    while True:
        out = advance()
        if isinstance(out, str):
            outcome, message = Outcome.SOLVER_FAILED, f"solver failed at t = {t_prev:.6g}: {out}"
            rec.end(t_prev, y_prev)
            break
        t_now, y, hit = out
        if not np.all(np.isfinite(y)):
            outcome, message, hit = Outcome.DIVERGED, f"non-finite state at t = {t_now:.6g}", False
            rec.end(t_prev, y_prev)
            break
        steps += 1
        y_prev = y
        rec.step(t_prev, t_now, y, interpolate, stopped=hit)
        if keep_steps:
            steps_t.append(t_now)
            steps_y.append(y)
        if progress is not None:
            progress(t_now)
        t_prev = t_now
        if hit or t_now >= t_end:
            break
    t, ys = rec.arrays()
    return {
        "t": t,
        "y": ys,
        "steps_t": np.asarray(steps_t) if keep_steps else None,
        "steps_y": np.asarray(steps_y) if keep_steps else None,
        "outcome": outcome,
        "message": message,
        "hit": hit,
        "steps": steps,
    }


def _steps(lib, mem, yy, x0, t_end, save, progress, views, raised) -> dict:
    """The step loop of :func:`run_krylov` (CVODE set up): one CV_ONE_STEP call a step,
    samples from CVODE's own interpolant (CVodeGetDky into the vector views[1])."""
    y_view, dky, dky_view = views
    t_ret = ctypes.c_double()

    def advance():
        flag = lib.CVode(mem, float(t_end), yy, ctypes.byref(t_ret), CV_ONE_STEP)
        if raised:
            raise raised[0]
        if flag < 0:
            return cvode_jit.flag_message(flag)
        return t_ret.value, y_view.copy(), flag == cvode_jit.CV_ROOT_RETURN

    def interpolate(ts):
        rows = []
        for tq in ts:
            lib.check(lib.CVodeGetDky(mem, float(tq), 0, dky), "CVodeGetDky")
            rows.append(dky_view.copy())
        return np.stack(rows)

    return step_loop(x0, t_end, save, progress, advance, interpolate)
