"""CVODE's Newton systems solved on the per-pair blocks alone (``linear="blocks"``,
backends/cvode_krylov.BlockSolve): the accuracy it promises, the run GMRES with the same
block Jacobian takes, the contact it stops at, and where the "cvode" backend picks it.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from conftest import COLLIDE

import uavland
from uavland.compiled import Kernels
from uavland.solvers import cvode, cvode_jit, cvode_krylov
from uavland.solvers.cvode import default_linear, integrate_cvode

if not cvode_jit.available():
    if os.environ.get("CI") == "true":  # CI installs scikit-sundae's wheels: they must be found
        raise RuntimeError("SUNDIALS libraries of scikit-sundae not found in CI")
    pytest.skip("scikit-sundae's SUNDIALS shared libraries not found", allow_module_level=True)

T_END = 20.0


@pytest.fixture(scope="module")
def threaded_model():
    """40 random pairs with R = 60 m, forced onto the threaded kernels (the models that get
    the block solve by default)."""
    sc = uavland.scenarios.random(40, 10, seed=2, avoid_other_platforms=True)
    return sc, Kernels(sc.params, "exact", interaction_radius=60.0, threaded=True)


@pytest.fixture(scope="module")
def counted(threaded_model):
    """A blocks run at rtol 1e-8 with the calls it made to the model, and GMRES's run with the
    same block Jacobian (jv="blocks") at the same tolerances."""
    sc, model = threaded_model
    x0 = sc.initial_state()
    kwargs = dict(rtol=1e-8, atol=1e-10, max_points=50)
    calls = {"psolve": 0, "jtimes": 0}
    originals = {name: getattr(cvode_krylov.KrylovCalls, name) for name in calls}

    def counting(name):
        def call(self, *args):
            calls[name] += 1
            return originals[name](self, *args)

        return call

    mp = pytest.MonkeyPatch()
    for name in calls:
        mp.setattr(cvode_krylov.KrylovCalls, name, counting(name))
    try:
        blocks = integrate_cvode(x0, model, T_END, linear="blocks", **kwargs)
    finally:
        mp.undo()
    gmres = integrate_cvode(x0, model, T_END, linear="krylov", jv="blocks", **kwargs)
    return blocks, gmres, calls


def test_blocks_meet_the_tolerance(threaded_model):
    sc, model = threaded_model
    x0, t_eval = sc.initial_state(), np.linspace(0.0, T_END, 6)
    ref = integrate_cvode(
        x0, model, T_END, linear="krylov", jv="dq", rtol=1e-10, atol=1e-12, t_eval=t_eval
    )
    out = integrate_cvode(x0, model, T_END, linear="blocks", rtol=1e-6, atol=1e-8, t_eval=t_eval)
    assert out.success and out.solver == "cvode-blocks"
    np.testing.assert_array_equal(out.t, ref.t)
    # global error in units of (rtol |x| + atol), the bound test_krylov_jv sets for GMRES
    # (measured: 0.93; GMRES with jv="blocks" 1.33, with "dq" 3.83)
    err = np.abs(out.y - ref.y) / (1e-6 * np.abs(ref.y) + 1e-8)
    assert err.max() <= 10.0, err.max()


def test_blocks_take_the_run_of_gmres_with_the_same_blocks(counted):
    """The same run as GMRES on the same block Jacobian, and no J v products and no GMRES
    iterations: one preconditioner solve a Newton iteration, each Newton iteration one RHS
    call (plus CVODE's first evaluation). One test: the fixture's calls are made in it."""
    blocks, gmres, calls = counted
    assert blocks.message == gmres.message and blocks.t[-1] == gmres.t[-1] == T_END
    assert abs(blocks.steps - gmres.steps) <= 0.05 * gmres.steps
    y, ref = blocks.y[-1], gmres.y[-1]
    err = np.abs(y - ref) / (1e-8 * np.abs(ref) + 1e-10)
    assert err.max() < 20.0, err.max()  # 0.78 measured (1135 and 1133 steps)
    assert calls["jtimes"] == 0
    assert blocks.steps <= calls["psolve"] <= blocks.nfev - 1
    assert gmres.solver == "cvode-krylov" and blocks.solver == "cvode-blocks"


def test_blocks_stop_at_the_contact():
    sc = uavland.Scenario.from_yaml(COLLIDE)
    model = Kernels(sc.params, "exact", interaction_radius=60.0, threaded=True)
    kwargs = dict(rtol=1e-8, atol=1e-10)
    runs = {lin: integrate_cvode(sc.initial_state(), model, 10.0, linear=lin, **kwargs)
            for lin in ("krylov", "blocks")}  # fmt: skip
    ours, theirs = runs["blocks"], runs["krylov"]
    assert ours.contact is not None and theirs.contact is not None
    assert ours.message.split(" at t")[0] == theirs.message.split(" at t")[0]
    assert abs(ours.contact_time - theirs.contact_time) <= 1e-6 * theirs.contact_time


def test_the_cvode_backend_picks_blocks_for_threaded_models(threaded_model, monkeypatch, paper):
    sc, model = threaded_model
    assert default_linear(model) == "blocks"
    assert default_linear(Kernels(sc.params, "exact", interaction_radius=60.0)) == "krylov"
    small = uavland.scenarios.random(cvode.KRYLOV_MIN_N - 1, 5, seed=0)
    assert default_linear(Kernels(small.params, "exact", interaction_radius=60.0)) == "dense"
    monkeypatch.setattr(cvode_jit, "available", lambda: False)
    assert default_linear(model) == "krylov"
    needs = "^linear: 'blocks' needs the SUNDIALS libraries that scikit-sundae ships$"
    with pytest.raises(ValueError, match=needs):
        integrate_cvode(sc.initial_state(), model, 1.0, linear="blocks")
    # the other linear solvers still run without them, through scikit-sundae's callbacks
    few = Kernels(paper.params, "exact")
    for linear in ("dense", "krylov"):
        out = integrate_cvode(paper.initial_state(), few, 1.0, linear=linear)
        assert out.success and out.t[-1] == 1.0 and out.solver == f"cvode-{linear}"


def test_an_unknown_linear_solver_is_refused(threaded_model):
    sc, model = threaded_model
    with pytest.raises(ValueError, match="linear: 'dense', 'krylov' or 'blocks'"):
        integrate_cvode(sc.initial_state(), model, 1.0, linear="lu")


def test_a_solver_that_is_not_spgmr_is_refused(threaded_model):
    """BlockSolve finds its slots by SPGMR's function addresses: a dense solver's table has
    none of them, and is refused before anything is written into it."""
    import ctypes

    lib = cvode_jit._sundials()
    ctx = ctypes.c_void_p()
    lib.check(lib.SUNContext_Create(0, ctypes.byref(ctx)), "SUNContext_Create")
    y = lib.N_VNew_Serial(4, ctx)
    A = lib.SUNDenseMatrix(4, 4, ctx)
    LS = lib.SUNLinSol_Dense(y, A, ctx)
    try:
        calls = cvode_krylov.KrylovCalls(threaded_model[1], "blocks")
        with pytest.raises(OSError, match="SUNLinearSolver layout not recognised"):
            cvode_krylov.BlockSolve(lib, LS, None, calls, [])
    finally:
        lib.SUNLinSolFree(LS)
        lib.SUNMatDestroy(A)
        lib.N_VDestroy(y)
        lib.SUNContext_Free(ctypes.byref(ctx))


@pytest.mark.parametrize("where", ["psetup", "psolve"])
def test_an_error_in_the_preconditioner_is_raised_not_swallowed(threaded_model, monkeypatch, where):
    sc, model = threaded_model
    original = getattr(cvode_krylov.KrylovCalls, where)
    seen = []

    def failing(self, *args):
        seen.append(1)
        if len(seen) == 3:
            raise RuntimeError(f"{where} failed here")
        return original(self, *args)

    monkeypatch.setattr(cvode_krylov.KrylovCalls, where, failing)
    with pytest.raises(RuntimeError, match=f"{where} failed here"):
        integrate_cvode(sc.initial_state(), model, T_END, linear="blocks", max_points=10)
