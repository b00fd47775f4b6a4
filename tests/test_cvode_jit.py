"""CVODE with compiled callbacks (backends/cvode_jit.py) against scikit-sundae's Python ones.

Both drive the same SUNDIALS CVODE with the same settings, and the callbacks run the same
kernels, so every run must be the same to the bit: steps, counts, every recorded state, the
contact. Also: the callbacks alone against the bound Python kernels, the scope (what falls
back to scikit-sundae, and ``compiled=True`` refusing it), and ``simulate()`` using it.
"""

from __future__ import annotations

import ctypes
import os
import re

import numpy as np
import pytest
from conftest import COLLIDE, grid_scenario

import uavland
from uavland.compiled import compiled_model
from uavland.compiled.pairs import all_pairs
from uavland.model.control import get_law
from uavland.scenario import builtins as scenarios
from uavland.solvers import cvode, cvode_calls, cvode_jit
from uavland.solvers.cvode import compiled_applies, integrate_cvode

if not cvode_jit.available():
    if os.environ.get("CI") == "true":  # CI installs scikit-sundae's wheels: they must be found
        raise RuntimeError("SUNDIALS libraries of scikit-sundae not found in CI")
    pytest.skip("scikit-sundae's SUNDIALS shared libraries not found", allow_module_level=True)


def with_motion(scenario, motion):
    return uavland.Scenario.model_validate({**scenario.model_dump(), "platform_motion": motion})


def both(scenario, law="exact", t_end=None):
    model = compiled_model(scenario.params, get_law(law))
    x0 = scenario.initial_state()
    t_end = scenario.simulation.t_end if t_end is None else t_end
    fast = integrate_cvode(x0, model, t_end, compiled=True)
    slow = integrate_cvode(x0, model, t_end, compiled=False)
    return fast, slow


def assert_same(fast, slow):
    assert (fast.steps, fast.nfev, fast.njev) == (slow.steps, slow.nfev, slow.njev)
    assert fast.success == slow.success and fast.message == slow.message
    np.testing.assert_array_equal(fast.t, slow.t)
    np.testing.assert_array_equal(fast.y, slow.y)
    assert fast.contact_time == slow.contact_time


@pytest.mark.parametrize("law", ["exact", "paper", "relative"])
def test_table1_bit_for_bit(paper, law):
    fast, slow = both(paper, law)
    assert fast.message == "reached t_end" and fast.steps > 1000
    assert_same(fast, slow)


def test_contact_bit_for_bit():
    fast, slow = both(uavland.Scenario.from_yaml(COLLIDE))
    assert fast.contact is not None and "uav" in fast.message
    assert_same(fast, slow)


def test_planar_and_more_pairs_bit_for_bit(paper):
    planar = with_motion(paper, "planar")
    assert planar.params.planar
    assert_same(*both(planar, t_end=600.0))
    assert_same(*both(grid_scenario(6, with_obstacles=True), t_end=100.0))


def test_callbacks_equal_the_bound_kernels(paper):
    """Each C callback, called through ctypes on N_Vector-shaped structs, gives the bits of
    Kernels.bound()'s rhs, jacobian and event gap on states along a run."""
    model = compiled_model(paper.params, get_law("exact"))
    rhs, jac, gap = model.bound()
    lib = cvode_jit._sundials()
    nv_off, sm_off = lib.offsets
    m = 12 * model.n
    code, arrs, pairs, cut = model.kernel_arguments()
    every = all_pairs(model.n)
    delta, jwork = np.ascontiguousarray(model.delta), np.zeros((m, m))
    lists = (every, every, model._all_cross)
    fwork = cvode_calls.force_work(model.n)
    head, table = cvode_calls.model_table(
        model.n, code, delta, arrs, pairs, cut, lists, jwork, fwork, False, lib.offsets
    )

    def struct(data, offset):  # an object whose content's field at offset points to data
        content = np.zeros(4, dtype=np.int64)
        content[offset // 8] = data.ctypes.data
        return np.array([content.ctypes.data], dtype=np.int64), content

    run = integrate_cvode(paper.initial_state(), model, 300.0)
    for x in run.y[:: max(1, run.y.shape[0] // 25)]:
        x = x.copy()
        out, J, g = np.zeros(m), np.zeros((m, m)), np.zeros(1)
        objects = [struct(x, nv_off), struct(out, nv_off), struct(J, sm_off)]  # kept alive
        xs, os_, js = (obj for obj, _content in objects)
        ud = head.ctypes.data
        assert cvode_calls.RHS.ctypes(0.0, xs.ctypes.data, os_.ctypes.data, ud) == 0
        assert cvode_calls.JACOBIAN.ctypes(0.0, xs.ctypes.data, 0, js.ctypes.data, ud, 0, 0, 0) == 0
        assert cvode_calls.ROOT.ctypes(0.0, xs.ctypes.data, g.ctypes.data, ud) == 0
        np.testing.assert_array_equal(out, rhs(x, np.zeros(m)))
        np.testing.assert_array_equal(J.T, jac(x, np.zeros((m, m))))  # CVODE's is column-major
        assert g[0] == gap(x)


def test_struct_offsets_found():
    """The data offsets read from the structs agree with SUNDIALS' own accessors (checked at
    load; here once more on a fresh vector)."""
    lib = cvode_jit._sundials()
    ctx = ctypes.c_void_p()
    assert lib.SUNContext_Create(0, ctypes.byref(ctx)) == 0
    v = lib.N_VNew_Serial(7, ctx)
    try:
        content = cvode_calls.read_pointer(v, 0)
        assert cvode_calls.read_pointer(content, lib.offsets[0]) == lib.N_VGetArrayPointer(v)
    finally:
        lib.N_VDestroy(v)
        lib.SUNContext_Free(ctypes.byref(ctx))


def test_scope_and_refusals(paper):
    law = get_law("exact")
    model = compiled_model(paper.params, law)
    assert compiled_applies(model)
    assert not compiled_applies(compiled_model(paper.params, law, interaction_radius=50.0))
    avoiding = scenarios.overfly(avoid_other_platforms=True)
    assert not compiled_applies(compiled_model(avoiding.params, law))
    x0 = paper.initial_state()
    refusal = re.escape(
        "compiled CVODE callbacks: only the dense run that keeps every step (no t_eval or "
        f"max_points; n <= {cvode.COMPILED_MAX_N}; all pairs, no shaping, threads or "
        "avoid_other_platforms) with scikit-sundae's SUNDIALS libraries found"
    )
    with pytest.raises(ValueError, match=f"^{refusal}$"):
        integrate_cvode(x0, model, 10.0, compiled=True, max_points=50)
    with pytest.raises(ValueError, match=f"^{refusal}$"):
        integrate_cvode(x0, model, 10.0, compiled=True, linear="krylov")


def test_simulate_uses_it_and_table1_is_unchanged(paper):
    r = uavland.simulate(paper)
    assert r.stats.solver == "cvode" and r.stats.steps == 1937 and r.stats.nfev == 2142
    np.testing.assert_allclose(
        [p.landing_time for p in r.metrics.pairs], [1227.105024, 1508.046134], atol=1e-6
    )


def test_solver_failure_is_reported(paper):
    """A CVODE failure flag ends the run with scikit-sundae's message for it, on both paths,
    and nothing is printed (rtol 1e-17: too much accuracy requested at t = 0)."""
    model = compiled_model(paper.params, get_law("exact"))
    x0 = paper.initial_state()
    fast, slow = (
        integrate_cvode(x0, model, 100.0, rtol=1e-17, atol=1e-19, compiled=c) for c in (True, False)
    )
    assert not fast.success and fast.message == slow.message
    assert fast.message == "solver failed at t = 0: " + (
        "Could not satisfy demanded accuracy for an internal step."
    )
    np.testing.assert_array_equal(fast.y, slow.y)
    r = uavland.simulate(paper, t_end=100.0, rtol=1e-17, atol=1e-19)
    assert r.status is uavland.Status.SOLVER_FAILED and "demanded accuracy" in r.message


def lagrange_reference(t, y, degree, tq):
    """StepLagrange's polynomial written with numpy (nodes, weights, a dot product)."""
    k = int(np.clip(np.searchsorted(t, tq, side="right") - 1, 0, t.size - 2))
    lo = int(np.clip(k - (degree - 1) // 2, 0, t.size - 1 - degree))
    nodes = t[lo : lo + degree + 1]
    if np.any(nodes == tq):
        return y[lo + int(np.argmax(nodes == tq))]
    w = [np.prod([(tq - b) / (a - b) for b in nodes if b != a]) for a in nodes]
    return np.asarray(w) @ y[lo : lo + degree + 1]


def test_compiled_step_lagrange_equals_numpy(table1_exact):
    """The dense output of CVODE's steps (compiled) against the numpy polynomial: equal to
    rounding (1e-14 of each component's range) between steps, in the first and last, and exact
    at the steps."""
    from uavland.solvers.step_dense import StepLagrange

    t, y = table1_exact.t, table1_exact.y
    dense = StepLagrange(t, y)
    scale = np.abs(y).max(axis=0)
    rng = np.random.default_rng(3)
    for tq in np.concatenate([rng.uniform(0.0, t[-1], 300), [0.5 * t[1], t[-1] - 1e-3]]):
        error = np.abs(dense(tq) - lagrange_reference(t, y, 5, tq))
        assert np.all(error <= 1e-14 * scale), (tq, float(np.max(error / scale)))
    for k in (0, 1, 7, t.size - 1):
        np.testing.assert_array_equal(dense(t[k]), y[k])
    assert dense(np.array([10.0, 20.0])).shape == (y.shape[1], 2)


def assert_same_acceleration(got, expected):
    """Equal to rounding: 1e-12 relative plus 1e-10 m/s^2 (the pair sums of the kernels'
    specialisations may be reassociated differently, fastmath reassoc, and a command is a
    difference of terms up to delta |v| ~ 1e3 m/s^2 at t = 0; measured: <= 6e-14 m/s^2)."""
    assert np.all(np.abs(got - expected) <= 1e-12 * np.abs(expected) + 1e-10)


@pytest.mark.parametrize(
    "law, motion",  # planar with the relative law is refused (platform_motion.py)
    [
        ("exact", "free"),
        ("paper", "free"),
        ("relative", "free"),
        ("exact", "planar"),
        ("paper", "planar"),
    ],
)
def test_diagnostics_accelerations_equal_law_rows(paper, law, motion):
    """The commanded accelerations that come with the compiled diagnostics (what simulate()
    stores) are law_rows' (feasibility.commanded_acceleration) to rounding, with the held z
    command of planar platforms exactly zero."""
    from uavland.analysis.feasibility import commanded_acceleration
    from uavland.analysis.metrics import evaluate_trajectory

    sc = with_motion(paper, motion)
    assert sc.params.planar == (motion == "planar")
    control = get_law(law)
    model = compiled_model(sc.params, control)
    run = integrate_cvode(sc.initial_state(), model, 300.0)
    diag = evaluate_trajectory(run.y, sc.params, control, model=model)
    expected = commanded_acceleration(run.y, sc.params, control, model=model)
    assert_same_acceleration(diag.accel, expected)
    if motion == "planar":
        assert np.all(diag.accel[:, 2:, 2] == 0.0)
    r = uavland.simulate(sc, law=law, t_end=300.0)
    assert_same_acceleration(r.accel, commanded_acceleration(r.y, sc.params, control))


def test_progress_runs_compiled_in_chunks_with_the_same_bits(paper):
    """With progress the compiled loop returns every PROGRESS_CHUNK steps: progress sees every
    step's time once, in order, and the run is the one without progress, bit for bit."""
    model = compiled_model(paper.params, get_law("exact"))
    x0 = paper.initial_state()
    seen = []
    with_progress = integrate_cvode(x0, model, 2200.0, compiled=True, progress=seen.append)
    plain = integrate_cvode(x0, model, 2200.0, compiled=True)
    assert_same(with_progress, plain)
    assert seen == plain.t[1:].tolist()
    assert plain.steps > 10 * cvode_jit.PROGRESS_CHUNK
