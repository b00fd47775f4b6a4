"""The back-end contract, the output spec, the frozen Result and the run-folder module."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from conftest import grid_scenario

import uavland
from uavland.compiled import Kernels
from uavland.compiled import kernels as facade
from uavland.model.control import get_law
from uavland.output import runfolder
from uavland.solvers import BACKENDS, Backend, Outcome, RunOutput, SaveAt, get_backend
from uavland.solvers.integrate import integrate


def test_registry_holds_every_documented_back_end():
    assert set(BACKENDS) == {
        "cvode",
        "cvode-dense",
        "cvode-krylov",
        "cvode-blocks",
        "radau",
        "radau-jit",
        "bdf",
        "lsoda",
        "bdf-sparse",
        "sampled",
    }
    assert all(issubclass(cls, Backend) and cls.name == name for name, cls in BACKENDS.items())


def test_unknown_back_end_is_a_clear_error():
    with pytest.raises(ValueError, match=r"unknown solver 'rk4'; choose one of \['cvode'"):
        get_backend("rk4")


def test_dispatcher_substitutes_nothing_for_a_user_law(paper):
    class Scaled(uavland.model.control.ExactGradientLaw):
        name = "scaled-contract-test"

    x0 = paper.initial_state()
    with pytest.raises(ValueError, match="solver 'cvode': law 'scaled-contract-test' has no"):
        integrate(x0, paper.params, Scaled(), 1.0, solver="cvode")
    # the rule for user laws lives in simulate() and says which back-end ran
    assert uavland.simulate(paper, law=Scaled(), t_end=1.0).stats.solver == "radau"


def test_save_at_rejects_what_it_cannot_mean():
    with pytest.raises(ValueError, match="max_points: must be at least 2"):
        SaveAt(max_points=1)
    with pytest.raises(ValueError, match="^SaveAt: give t_eval or max_points, not both$"):
        SaveAt(t_eval=np.array([0.0, 1.0]), max_points=5)
    assert SaveAt().every_step and not SaveAt(max_points=3).every_step
    times = SaveAt(t_eval=[0, 1, 2]).t_eval  # any sequence: kept as a float array
    assert isinstance(times, np.ndarray) and times.dtype == np.float64
    np.testing.assert_array_equal(times, [0.0, 1.0, 2.0])


@pytest.mark.parametrize("solver", ["cvode", "radau", "radau-jit"])
def test_every_back_end_returns_one_output_type_with_one_dense_form(paper, solver):
    law = get_law("exact")
    saves = (SaveAt(), SaveAt(t_eval=np.linspace(0.0, 5.0, 6)), SaveAt(max_points=4))
    for save in (*saves, SaveAt(max_points=10**6)):  # more than the steps: every one kept
        out = integrate(paper.initial_state(), paper.params, law, 5.0, solver=solver, save=save)
        assert isinstance(out, RunOutput) and out.outcome is Outcome.REACHED_END
        assert out.message == "reached t_end" and out.t[0] == 0.0 and out.t[-1] == 5.0
        counts = (out.steps, out.nfev, out.njev, out.nlu)
        assert all(isinstance(c, int) and c >= 0 for c in counts), counts
        assert out.nfev >= out.steps >= 1 and out.njev >= 1
        assert np.all(np.diff(out.t) > 0) and out.y.shape == (out.t.size, 12 * paper.n)
        if save.t_eval is not None:
            np.testing.assert_array_equal(out.t, save.t_eval)
        if save.max_points is not None:
            assert out.t.size <= save.max_points and out.dense is None
        else:
            # the dense output covers the run and agrees with the stored samples: exactly at
            # the steps, to the tolerance at t_eval times (the solver's own interpolation)
            x = np.asarray(out.dense(out.t[-2])).reshape(-1)
            bound = 1e-8 * np.abs(out.y[-2]) + 1e-10  # simulate's default rtol, atol
            exact = save.every_step
            assert np.all(np.abs(x - out.y[-2]) <= (1e-14 * np.abs(x) if exact else bound))
            # scipy's OdeSolution form: one time gives (m,), K times (m, K), a column each
            m = 12 * paper.n
            assert np.shape(out.dense(out.t[-2])) == (m,)
            both = np.asarray(out.dense(out.t[-3:-1]))
            assert both.shape == (m, 2)
            np.testing.assert_allclose(both[:, 1], x, rtol=1e-15, atol=0.0)


def test_integrate_keywords_mean_their_save_at(paper):
    """integrate(t_eval=..., max_points=...) stores what the same SaveAt stores, bit for bit."""
    law, x0 = get_law("exact"), paper.initial_state()
    for keywords in ({"t_eval": np.linspace(0.0, 5.0, 6)}, {"max_points": 4}):
        by_keyword = integrate(x0, paper.params, law, 5.0, **keywords)
        by_save = integrate(x0, paper.params, law, 5.0, save=SaveAt(**keywords))
        np.testing.assert_array_equal(by_keyword.t, by_save.t)
        np.testing.assert_array_equal(by_keyword.y, by_save.y)
    assert by_keyword.t.size <= 4


def test_result_is_frozen(paper):
    r = uavland.simulate(paper, t_end=5.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.status = uavland.Status.LANDED
    assert r.status is uavland.Status.MAX_TIME


def test_kernels_are_built_once_per_run(monkeypatch, paper):
    built = []
    original = facade.Kernels.__post_init__

    def counting(self):
        built.append(self)
        original(self)

    monkeypatch.setattr(facade.Kernels, "__post_init__", counting)
    uavland.simulate(paper, t_end=5.0, max_points=10)
    assert len(built) == 1


def test_at_of_a_cut_run_uses_the_cut_model():
    sc = grid_scenario(8, True, seed=9)
    r = uavland.simulate(sc, t_end=10.0, rtol=1e-7, atol=1e-9, interaction_radius=45.0)
    assert r.interaction_radius == 45.0
    for k in (0, r.t.size // 2, r.t.size - 1):
        assert r.at(r.t[k]).lyapunov == pytest.approx(r.lyapunov[k], rel=1e-12)
    uncut = Kernels(sc.params, "exact").lyapunov(r.y[0])
    assert abs(uncut - r.lyapunov[0]) > 1e-6 * uncut  # the test can tell the two apart


def test_cut_run_survives_save_and_load(tmp_path):
    sc = grid_scenario(8, True, seed=9)
    r = uavland.simulate(sc, t_end=5.0, rtol=1e-7, atol=1e-9, interaction_radius=45.0)
    loaded = uavland.Result.load(r.save(tmp_path / "cut.npz"))
    assert loaded.interaction_radius == 45.0
    t = 0.5 * (r.t[1] + r.t[2])
    assert loaded.at(t).lyapunov == pytest.approx(r.at(t).lyapunov, rel=1e-9)


def test_write_run_and_load_run_round_trip(tmp_path, paper):
    r = uavland.simulate(paper, t_end=5.0)
    folder = tmp_path / "run"
    written = runfolder.write_run(r, folder, figures=False, report=False, wall_time_s=1.5)
    assert written.path == folder and written.warnings == []
    names = {p.name for p in folder.iterdir()}
    assert {"scenario.yaml", "result.npz", "trajectory.csv", "summary.json"} <= names
    run = runfolder.load_run(folder)
    np.testing.assert_array_equal(run.result.y, r.y)
    assert run.summary["status"] == r.status.value and run.summary["wall_time_s"] == 1.5
    assert json.loads((folder / "summary.json").read_text()) == run.summary
    with pytest.raises(FileExistsError):
        runfolder.write_run(r, folder, figures=False, report=False)


def test_write_run_leaves_nothing_when_aborted(tmp_path, paper):
    r = uavland.simulate(paper, t_end=5.0)

    def abort():
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        runfolder.write_run(r, tmp_path / "run", figures=False, report=False, before_commit=abort)
    assert list(tmp_path.iterdir()) == []


def _record(save, t_steps, stop=False):
    """A Recorder fed steps 0 -> t_steps[0] -> ... of the line y(t) = (t, 2 t, -t) (so every
    interpolation of it is exact); the run stops at the last step when ``stop``."""
    from uavland.solvers.recorder import Recorder

    def line(ts):
        ts = np.asarray(ts, dtype=float)
        return np.stack([ts, 2 * ts, -ts], axis=-1)

    rec = Recorder(line(0.0), save)
    t_old = 0.0
    for k, t_new in enumerate(t_steps):
        last = k == len(t_steps) - 1
        rec.step(t_old, float(t_new), line(t_new), line, stopped=stop and last)
        t_old = float(t_new)
    t, y = rec.arrays()
    np.testing.assert_array_equal(y, line(t))  # each row is the state at its time
    return t


@pytest.mark.parametrize("max_points", [2, 3, 4, 7])
def test_recorder_thins_evenly(max_points):
    """SaveAt(max_points=m): at most m samples, t = 0 first, the others every s-th step for one
    stride s (the decimation keeps them evenly spread), each the state at its time."""
    for steps in range(1, 40):
        t = _record(SaveAt(max_points=max_points), np.arange(1, steps + 1, dtype=float))
        assert t[0] == 0.0 and t.size <= max_points and np.all(np.diff(t) > 0), (steps, t)
        if t.size >= 3:
            stride = t[1] - t[0]
            assert np.all(np.diff(t[:-1]) == stride) and t[-1] - t[-2] <= stride, (steps, t)


@pytest.mark.parametrize("max_points", [2, 4])
def test_recorder_keeps_the_last_state(max_points):
    """SaveAt promises the first and the last state of every run, also when the last step is
    the one that fills the buffer (steps = (m - 1) 2^k) and the decimation drops it."""
    for steps in range(1, 40):
        t = _record(SaveAt(max_points=max_points), np.arange(1, steps + 1, dtype=float))
        assert t[-1] == steps, (steps, t)


def test_recorder_keeps_every_step_or_exactly_the_t_eval_times():
    steps = np.array([0.3, 1.1, 2.0, 2.6, 4.0])
    np.testing.assert_array_equal(_record(SaveAt(), steps), np.concatenate([[0.0], steps]))
    t_eval = np.array([0.0, 0.5, 1.1, 3.0, 4.0])
    np.testing.assert_array_equal(_record(SaveAt(t_eval=t_eval), steps), t_eval)
    # t_eval without t = 0, and a run stopped early (at 2.6): the times reached, then the stop
    got = _record(SaveAt(t_eval=t_eval[1:]), steps[:4], stop=True)
    np.testing.assert_array_equal(got, [0.5, 1.1, 2.6])


@pytest.mark.parametrize("with_second", [False, True])
def test_hermite_dense_is_exact_for_polynomials_of_its_degree(with_second):
    """Cubic Hermite (y, y') reproduces cubics, quintic Hermite (y, y', y'') quintics: to
    rounding (1e-12 of the values' scale) at points inside every uneven interval, at the
    nodes, scalar and vector queries alike."""
    from uavland.solvers.recorder import HermiteDense

    degree = 5 if with_second else 3
    rng = np.random.default_rng(4)
    coef = rng.normal(size=(degree + 1, 3))  # three components
    p = [np.polynomial.Polynomial(coef[:, j]) for j in range(3)]

    def values(ts, d=0):
        return np.stack([q.deriv(d)(ts) if d else q(ts) for q in p], axis=-1)

    t = np.cumsum(rng.uniform(0.2, 1.0, size=9)) - 0.5
    dense = HermiteDense(t, values(t), values(t, 1), values(t, 2) if with_second else None)
    tq = np.concatenate([rng.uniform(t[0], t[-1], 200), t])
    scale = np.abs(values(tq)).max()
    got = dense(tq)
    assert got.shape == (3, tq.size)
    assert np.max(np.abs(got - values(tq).T)) <= 1e-12 * scale
    for x in tq[::37]:
        np.testing.assert_allclose(dense(x), values(x), rtol=0, atol=1e-12 * scale)
    one = HermiteDense(t[:1], values(t[:1]), values(t[:1], 1), None)
    np.testing.assert_array_equal(one(t[0] + 1.0), values(t[0]))  # one sample: a constant


@pytest.mark.parametrize("with_second", [False, True])
def test_hermite_dense_error_meets_its_bound_on_a_sine(with_second):
    """sin through h-spaced samples: error <= h^4 / 384 max|f''''| (cubic), h^6 / 46080
    max|f^(6)| (quintic), the Hermite remainders, and it falls as h^4 or h^6."""
    from uavland.solvers.recorder import HermiteDense

    tq = np.linspace(0.0, 3.0, 601)
    errors = []
    for h in (0.2, 0.1):
        t = np.arange(0.0, 3.0 + h / 2, h)
        ypp = -np.sin(t)[:, None] if with_second else None
        dense = HermiteDense(t, np.sin(t)[:, None], np.cos(t)[:, None], ypp)
        error = np.max(np.abs(dense(tq)[0] - np.sin(tq)))
        bound = h**6 / 46080 if with_second else h**4 / 384
        assert error <= bound, (h, error, bound)
        errors.append(error)
    order = 6 if with_second else 4
    assert errors[0] / errors[1] >= 0.7 * 2**order


def test_recorder_end_adds_the_stop_time_once():
    """A run that fails at t keeps its last good state as the stop time's sample, unless t is
    the last sample's time already (no time twice); only with t_eval (the other modes hold
    every state they were given)."""
    from uavland.solvers.recorder import Recorder

    def fed(save, steps, t_end):
        rec = Recorder(np.zeros(3), save)
        t_old = 0.0
        for t_new in steps:
            rec.step(t_old, t_new, np.full(3, t_new), lambda ts: np.outer(ts, np.ones(3)))
            t_old = t_new
        rec.end(t_end, np.full(3, t_end))
        return rec.arrays()

    t_eval = SaveAt(t_eval=[1.0, 2.0, 3.0, 9.0])
    t, y = fed(t_eval, [1.0, 2.0, 3.0], 3.0)  # stopped at the last sample's time
    np.testing.assert_array_equal(t, [1.0, 2.0, 3.0])
    t, y = fed(t_eval, [1.0, 2.0, 3.0, 4.0], 3.5)  # stopped between two samples
    np.testing.assert_array_equal(t, [1.0, 2.0, 3.0, 3.5])
    np.testing.assert_array_equal(y[-1], np.full(3, 3.5))
    t, _ = fed(SaveAt(), [1.0, 2.0], 2.0)  # every step kept: nothing added
    np.testing.assert_array_equal(t, [0.0, 1.0, 2.0])


@pytest.mark.parametrize("solver", ["cvode", "radau", "bdf", "radau-jit"])
def test_t_eval_gives_exactly_its_times_and_the_contact_time(solver):
    """With t_eval a run's samples are the t_eval times it reaches, plus the contact time when
    it stops at a contact: its last sample is the state just before the touch (the same as the
    run that keeps every step); a run that reaches t_end adds no time of its own."""
    from conftest import COLLIDE

    from uavland.model.contact import min_gap

    sc = uavland.Scenario.from_yaml(COLLIDE)
    full = uavland.simulate(sc, solver=solver)
    assert full.status is uavland.Status.COLLISION and full.t[-1] == full.contact_time
    before = np.linspace(0.0, full.contact_time, 5)[:-1]
    times = np.append(before, full.contact_time + 1.0)  # the last one is never reached
    r = uavland.simulate(sc, solver=solver, t_eval=times)
    assert r.status is uavland.Status.COLLISION and r.contact_time == full.contact_time
    np.testing.assert_array_equal(r.t, np.append(before, full.contact_time))
    np.testing.assert_allclose(r.y[-1], full.y[-1], rtol=1e-12, atol=1e-12)
    assert abs(min_gap(full.y[-1], sc.params)) <= 1e-6  # at the touch (the numpy gap: rounding)
    # each step's state is the dense solution at its time (no step's state replaced)
    steps = uavland.simulate(sc, solver=solver, t_eval=full.t[1:-1])
    np.testing.assert_allclose(steps.y[:-1], full.y[1:-1], rtol=1e-9, atol=1e-9)
    # no t_eval time before the contact: the contact time is the one sample
    late = uavland.simulate(sc, solver=solver, t_eval=[full.contact_time + 1.0])
    np.testing.assert_array_equal(late.t, [full.contact_time])
    np.testing.assert_allclose(late.y[-1], full.y[-1], rtol=1e-12, atol=1e-12)
    early = uavland.simulate(sc, solver=solver, t_end=0.5 * full.contact_time, t_eval=before[:2])
    assert early.status.ok and early.message.startswith("reached t_end")
    np.testing.assert_array_equal(early.t, before[:2])


def test_just_before_contact_steps_back_1_2_4_ulps():
    """A state whose gap is exactly 0 is replaced by the latest one tried 1, 2, 4, ... ulps of
    t_hit earlier whose gap is not; none before t_lo; a non-zero gap is kept as it is."""
    from uavland.solvers.base import just_before_contact

    t_hit = 10.0
    ulp = np.spacing(t_hit)

    def state_at(t):
        return np.array([t])

    def gap(x):  # exactly zero less than 4 ulps before t_hit
        return 0.0 if x[0] > t_hit - 4 * ulp else t_hit - x[0]

    t, x = just_before_contact(t_hit, state_at(t_hit), 0.0, state_at, gap)
    assert t == t_hit - 4 * ulp and x[0] == t  # tried 1, 2, then 4 ulps back
    t, x = just_before_contact(t_hit, state_at(t_hit), t_hit - 2 * ulp, state_at, gap)
    assert t == t_hit - 2 * ulp  # 4 ulps back is before t_lo: the last one tried
    t, x = just_before_contact(t_hit, np.array([3.0]), 0.0, state_at, lambda x: 1e-3)
    assert t == t_hit and x[0] == 3.0


def test_step_loop_ends_diverged_at_a_non_finite_state():
    """CVODE's step loop (Python side): a step to a non-finite state ends the run DIVERGED at
    the last finite step, never as a contact, also when CVODE reports its root there."""
    from uavland.solvers.cvode_krylov import step_loop

    for root_flag in (False, True):
        steps = iter(
            [(1.0, np.array([1.0, 2.0]), False), (2.0, np.array([np.nan, 2.0]), root_flag)]
        )
        run = step_loop(np.zeros(2), 10.0, SaveAt(), None, lambda steps=steps: next(steps), None)
        assert run["outcome"] is Outcome.DIVERGED and run["hit"] is False
        assert run["message"] == "non-finite state at t = 2" and run["steps"] == 1
        np.testing.assert_array_equal(run["t"], [0.0, 1.0])
        np.testing.assert_array_equal(run["steps_t"], [0.0, 1.0])
