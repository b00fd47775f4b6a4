"""The compiled side of ``cvode-jit``: CVODE's callbacks as C functions, and its step loop.

SUNDIALS CVODE calls its right-hand side, Jacobian and root function through C function
pointers. scikit-sundae hands it Python wrappers, so every call crosses into Python (on Table I
about 4000 crossings a run, more than half of its time). Here the three callbacks are numba
``cfunc`` s, C functions whose pointers CVODE calls directly, running the same kernels as the
Python path (``forces.rhs_into``'s arithmetic as ``rhs_into_work``, with work arrays made
once per run; ``force_jacobian.dense_jac_into``, ``gaps.min_gap``), and the step
loop (:func:`cvode_steps`) is numba code that calls ``CVode`` itself, so a whole run is one call
from Python. The Python side (library loading, set-up, tear-down) is
:mod:`uavland.solvers.cvode_jit`.

How the callbacks find the model: CVODE passes a ``void *user_data`` through unchanged. It
points to a *head* of scalars holding the address of a *table* (:func:`model_table`), an int64
array whose row k holds the address and dimensions of the k-th model array. The callbacks
rebuild array views of the model from it (no copies), then call the kernels with exactly the
arguments the Python path gives them, so both give the same bits.

N_Vector and SUNMatrix data are reached through their structs, as SUNDIALS' own serial
macros (NV_DATA_S, SM_DATA_D) do: the content pointer is the first field of the object, the
data pointer the field at ``data_offset`` bytes into the content (8 for scikit-sundae's 32-bit
``sunindextype``). The Python side checks both offsets against ``N_VGetArrayPointer`` and
``SUNDenseMatrix_Data`` before a run (:func:`read_pointer` is callable from Python too).
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import carray, types
from numba.core import cgutils
from numba.extending import intrinsic

from uavland.compiled.force_jacobian import dense_jac_into
from uavland.compiled.forces import NO_ROWS, force_with_work, rhs_into_work
from uavland.compiled.gaps import min_gap
from uavland.compiled.held_rows import hold_rhs, hold_rows
from uavland.compiled.jit import cfunc, inline, jit
from uavland.compiled.kernels import EVENT_GAP_CAP

__all__ = [
    "model_table",
    "force_work",
    "cvode_steps",
    "read_pointer",
    "RHS",
    "JACOBIAN",
    "ROOT",
    "CV_ONE_STEP",
]

CV_ONE_STEP = 2  # CVode's itask: return after each internal step

# the head: n, law code, m = 12 n, planar flag, data offsets of N_Vector / SUNMatrix, table
_N, _CODE, _M, _PLANAR, _NV_OFFSET, _SM_OFFSET, _TABLE = range(7)
HEAD = 8
# the table's rows (address, rows, columns, ndim), in this order
_DELTA = 1  # delta (n, 6) or (2 n, 3) floats
_ARRS = 2  # the 12 ModelArrays, rows 2 .. 13
_PAIRS = 14  # the 6-slot pair list, rows 14 .. 19
_CUT = 20
_GAP_LISTS = 21  # (UAV pairs, platform pairs, cross pairs), rows 21 .. 23
_JWORK = 24  # (m, m) scratch: the Jacobian in C order before its column-major copy
_FWORK = 25  # the force's nine work arrays (forces.force_with_work), rows 25 .. 33
ROWS = 34


def force_work(n: int) -> tuple:
    """The RHS callback's work arrays, made once per run: ``forces.force_with_work(n)``, called
    from Python (f (2 n, 3), L's parts (9,), Ap, Av, Gp, Gv (n,), e, d (n, 3), scratch (6, n))."""
    return force_with_work(int(n))


def model_table(n, code, delta, arrs, pairs, cut, gap_lists, jwork, fwork, planar, offsets):
    """(head, table): the int64 arrays CVODE's user_data points to (head's address); keep
    them and every array in them alive while a run uses them.

    head (HEAD,): n, law code, m = 12 n, planar flag, the data offsets (bytes) of an N_Vector
    and a SUNMatrix in their content structs (``offsets``), and the table's address at _TABLE.
    table (ROWS, 4): row k >= 1 holds (address, rows, columns, ndim) of the k-th array:
    delta, the 12 model arrays (bundles.ModelArrays order), the 6-slot pair list, cut, the
    gap check's (UAV, platform, cross) pairs, jwork, a (12 n, 12 n) float64 scratch, and the
    nine arrays of :func:`force_work` (overwritten by every RHS call).
    """
    table = np.zeros((ROWS, 4), dtype=np.int64)
    arrays = [delta, *arrs, *pairs, cut, *gap_lists, jwork, *fwork]
    if len(arrays) != ROWS - 1:
        raise ValueError(f"model_table: {len(arrays)} arrays, expected {ROWS - 1}")
    for k, a in enumerate(arrays, start=1):
        if not a.flags.c_contiguous or a.ndim > 2:
            raise ValueError(f"model_table: array {k} must be C-contiguous with ndim <= 2")
        shape = a.shape + (1,) * (2 - a.ndim)
        table[k] = (a.ctypes.data, shape[0], shape[1], a.ndim)
    head = np.zeros(HEAD, dtype=np.int64)
    head[:6] = (n, code, 12 * n, int(planar), offsets[0], offsets[1])
    head[_TABLE] = table.ctypes.data
    return head, table


# -- pointers -------------------------------------------------------------------------------------
@intrinsic
def _as_pointer(typingctx, address):
    """void * from an integer address."""
    sig = types.voidptr(address)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return sig, codegen


@intrinsic
def _as_address(typingctx, pointer):
    """int64 address of a void *."""
    sig = types.int64(pointer)

    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], ir.IntType(64))

    return sig, codegen


@intrinsic
def _call_cvode(typingctx, fn, mem, tout, yout, tret, itask):
    """CVode(mem, tout, yout, tret, itask) through its address ``fn`` (int64 addresses)."""
    sig = types.int32(fn, mem, tout, yout, tret, itask)

    def codegen(context, builder, signature, args):
        fn_, mem_, tout_, yout_, tret_, itask_ = args
        i8p = cgutils.voidptr_t
        fnty = ir.FunctionType(
            ir.IntType(32),
            [i8p, ir.DoubleType(), i8p, ir.DoubleType().as_pointer(), ir.IntType(32)],
        )
        ptr = builder.inttoptr(fn_, fnty.as_pointer())
        return builder.call(
            ptr,
            [
                builder.inttoptr(mem_, i8p),
                tout_,
                builder.inttoptr(yout_, i8p),
                builder.inttoptr(tret_, ir.DoubleType().as_pointer()),
                builder.trunc(itask_, ir.IntType(32)),
            ],
        )

    return sig, codegen


@jit
def read_pointer(address, offset):
    """The pointer stored at ``address + offset`` (bytes), as an int64 address."""
    return carray(_as_pointer(address + offset), (1,), np.int64)[0]


@inline
def _data(obj, offset):
    """The data address of an N_Vector or SUNMatrix: content = first field, data at offset."""
    return read_pointer(read_pointer(_as_address(obj), 0), offset)


@inline
def _f1(table, k):
    return carray(_as_pointer(table[k, 0]), (table[k, 1],), np.float64)


@inline
def _f2(table, k):
    return carray(_as_pointer(table[k, 0]), (table[k, 1], table[k, 2]), np.float64)


@inline
def _i2(table, k):
    return carray(_as_pointer(table[k, 0]), (table[k, 1], table[k, 2]), np.int64)


@inline
def _arrays(table):
    """(delta, the 12 model arrays, the pair list, cut) as the kernels take them."""
    a = _ARRS
    arrs = (
        _f1(table, a),
        _f1(table, a + 1),
        _f2(table, a + 2),
        _f1(table, a + 3),
        _f2(table, a + 4),
        _f1(table, a + 5),
        _f2(table, a + 6),
        _f2(table, a + 7),
        _f2(table, a + 8),
        _f2(table, a + 9),
        _f2(table, a + 10),
        _f2(table, a + 11),
    )
    p = _PAIRS
    pairs = (
        _i2(table, p),
        _f2(table, p + 1),
        _i2(table, p + 2),
        _f2(table, p + 3),
        _f2(table, p + 4),
        _f2(table, p + 5),
    )
    return _f2(table, _DELTA), arrs, pairs, _f1(table, _CUT)


@inline
def _header(ud):
    """(scalars row, table) from CVODE's user_data (the address of scalars, then table)."""
    head = carray(ud, (HEAD,), np.int64)
    table = carray(_as_pointer(head[_TABLE]), (ROWS, 4), np.int64)
    return head, table


# -- the callbacks --------------------------------------------------------------------------------
_RHS_SIG = types.intc(types.double, types.voidptr, types.voidptr, types.voidptr)
_JAC_SIG = types.intc(
    types.double,
    types.voidptr,
    types.voidptr,
    types.voidptr,
    types.voidptr,
    types.voidptr,
    types.voidptr,
    types.voidptr,
)
_ROOT_SIG = types.intc(types.double, types.voidptr, types.voidptr, types.voidptr)


@cfunc(_RHS_SIG, nopython=True, error_model="numpy")
def _rhs_callback(t, y, ydot, ud):
    """CVRhsFn: ydot = f(y) (the Python path's model.bound() rhs)."""
    head, table = _header(ud)
    n, m = head[_N], head[_M]
    x = carray(_as_pointer(_data(y, head[_NV_OFFSET])), (m,), np.float64)
    out = carray(_as_pointer(_data(ydot, head[_NV_OFFSET])), (m,), np.float64)
    delta, arrs, pairs, cut = _arrays(table)
    w = _FWORK
    work = (
        _f2(table, w), _f1(table, w + 1), _f1(table, w + 2), _f1(table, w + 3),
        _f1(table, w + 4), _f1(table, w + 5), _f2(table, w + 6), _f2(table, w + 7),
        _f2(table, w + 8),
    )  # fmt: skip
    # forces.rhs_into's arithmetic with this run's work arrays (no allocation per call)
    # (an inlined kernel: its arguments written out, numba inlines no *args call)
    a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11 = arrs
    rhs_into_work(x, out, n, head[_CODE], delta, a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10,
                   a11, pairs, cut, NO_ROWS, work)  # fmt: skip
    if head[_PLANAR]:
        hold_rhs(out, n)
    return 0


@cfunc(_JAC_SIG, nopython=True, error_model="numpy")
def _jac_callback(t, y, fy, jac, ud, tmp1, tmp2, tmp3):
    """CVLsJacFn: the dense analytic Jacobian, copied column-major into CVODE's matrix (as
    scikit-sundae's np2smat_dense)."""
    head, table = _header(ud)
    n, m = head[_N], head[_M]
    x = carray(_as_pointer(_data(y, head[_NV_OFFSET])), (m,), np.float64)
    cols = carray(_as_pointer(_data(jac, head[_SM_OFFSET])), (m, m), np.float64)
    work = _f2(table, _JWORK)
    delta, arrs, pairs, cut = _arrays(table)
    dense_jac_into(x, work, n, head[_CODE], delta, *arrs, pairs, cut)
    if head[_PLANAR]:
        hold_rows(work, n)
    for j in range(m):
        for i in range(m):
            cols[j, i] = work[i, j]
    return 0


@cfunc(_ROOT_SIG, nopython=True, error_model="numpy")
def _root_callback(t, y, gout, ud):
    """CVRootFn: g = min(smallest surface gap, EVENT_GAP_CAP) (compiled.Kernels.event_gap)."""
    head, table = _header(ud)
    n, m = head[_N], head[_M]
    x = carray(_as_pointer(_data(y, head[_NV_OFFSET])), (m,), np.float64)
    g = carray(gout, (1,), np.float64)
    a = _ARRS
    rp, rv, eta, oc, ro = (
        _f1(table, a),
        _f1(table, a + 1),
        _f1(table, a + 3),
        _f2(table, a + 4),
        _f1(table, a + 5),
    )
    k = _GAP_LISTS
    gap = min_gap(x, n, rp, rv, eta, oc, ro, _i2(table, k), _i2(table, k + 1), _i2(table, k + 2))
    g[0] = min(gap, EVENT_GAP_CAP)
    return 0


RHS, JACOBIAN, ROOT = _rhs_callback, _jac_callback, _root_callback


# -- the step loop --------------------------------------------------------------------------------
@jit
def cvode_steps(cvode, mem, yy, y_data, m, t_end, max_steps, with_start):
    """Step CVODE (``cvode``: the address of CVode; mem, yy: its memory and output N_Vector;
    y_data: yy's data) with CV_ONE_STEP until its stop time, a root, a failure or max_steps
    steps, recording every returned (t, y) as scikit-sundae's one-call solve does; with_start:
    row 0 is the state CVODE starts this call from (t = 0 on the first call).

    Returns (last flag, t (S,), y (S, m)). Flags: 0 max_steps taken (call again to go on),
    1 stop time reached (CV_TSTOP_RETURN), 2 root found (the last row is at the root), < 0
    failure (the last row is CVODE's last time and state).
    """
    y = carray(_as_pointer(y_data), (m,), np.float64)
    tret = np.zeros(1)
    cap = 1024
    ts = np.empty(cap)
    ys = np.empty((cap, m))
    k = 0
    if with_start:
        ts[0] = 0.0
        ys[0] = y
        k = 1
    for _ in range(max_steps):
        flag = _call_cvode(cvode, mem, t_end, yy, tret.ctypes.data, CV_ONE_STEP)
        if k == cap:
            cap *= 2
            ts2 = np.empty(cap)
            ys2 = np.empty((cap, m))
            ts2[:k] = ts[:k]
            ys2[:k] = ys[:k]
            ts, ys = ts2, ys2
        ts[k] = tret[0]
        ys[k] = y
        k += 1
        if flag != 0:
            return flag, ts[:k].copy(), ys[:k].copy()
    return 0, ts[:k].copy(), ys[:k].copy()
