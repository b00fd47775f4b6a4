"""simulate_many: the same runs as simulate(), in input order, light Results as documented."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import COLLIDE
from python_runs import MAIN_LAW, run_python

import uavland
from uavland import scenarios
from uavland.simulation.ensemble import light_result
from uavland.studies import sweep


@pytest.fixture(scope="module")
def three():
    """Three short Table I variants and one collision, in this order."""
    grid = sweep.grid(scenarios.paper(), {"gains.zeta": [1, 5, 25]})
    return [r.scenario for r in grid] + [uavland.Scenario.from_yaml(COLLIDE)]


def test_results_equal_simulates_in_input_order(three):
    many = uavland.simulate_many(three, workers=0, t_end=60.0, max_points=None)
    assert [r.scenario.name for r in many] == [s.name for s in three]
    for scenario, got in zip(three, many, strict=True):
        one = uavland.simulate(scenario, t_end=60.0)  # the default solver of both
        assert got.status is one.status and got.message == one.message
        np.testing.assert_array_equal(got.t, one.t)
        np.testing.assert_array_equal(got.y, one.y)
        assert got.metrics == one.metrics
    assert many[-1].status is uavland.Status.COLLISION


def test_light_results_keep_the_full_runs_metrics(paper):
    full = uavland.simulate(paper, solver="radau-jit")
    light = light_result(full, 50)
    assert light.t.size <= 50 and light.t[0] == 0.0 and light.t[-1] == full.t[-1]
    assert set(light.t.tolist()) <= set(full.t.tolist())
    assert light.metrics == full.metrics  # landing times from every step, not from 50
    assert light.dense is None and light.model is None
    k = np.searchsorted(full.t, light.t)
    np.testing.assert_array_equal(light.lyapunov, full.lyapunov[k])
    np.testing.assert_array_equal(
        light.clearance["uav_obstacle"], full.clearance["uav_obstacle"][k]
    )
    with pytest.raises(ValueError, match="max_points"):
        light_result(full, 1)


@pytest.mark.slow  # ~45 s with a cold cache: the workers compile or load the kernels
def test_a_process_pool_gives_the_same_results(three):
    """Two workers (forked from the warm fork server), chunks of one run: the same Results
    as in this process."""
    here = uavland.simulate_many(three, workers=0, t_end=20.0, max_points=30)
    pool = uavland.simulate_many(three, workers=2, chunk_size=1, t_end=20.0, max_points=30)
    for a, b in zip(here, pool, strict=True):
        np.testing.assert_array_equal(a.y, b.y)
        assert a.metrics == b.metrics and a.status is b.status


def test_bad_calls_fail_before_running(three):
    with pytest.raises(ValueError, match="progress"):
        uavland.simulate_many(three, progress=print)
    with pytest.raises(TypeError, match="no option 'rtoll'"):
        uavland.simulate_many(three, rtoll=1e-6)
    with pytest.raises(ValueError, match="unknown solver"):
        uavland.simulate_many(three, solver="euler")
    with pytest.raises(TypeError, match=r"scenarios\[1\]"):
        uavland.simulate_many([three[0], "paper"])
    assert uavland.simulate_many([]) == []


def test_the_fork_server_warm_up_starts_no_numba_threads():
    """simulate_many's workers are forked from a server that imported
    uavland.simulation._warm_worker:
    that import must not start numba's (OpenMP) thread pool, which a fork would break. In a
    fresh interpreter, as the server imports it."""
    import subprocess
    import sys

    code = "import uavland.simulation._warm_worker as w; print(w.THREADS_STARTED)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_a_pickled_result_rebuilds_its_views(three):
    """Results cross process boundaries pickled: the (T, n, 3) fields are not sent (views of
    y, rebuilt), every field comes back equal, and the metrics are kept."""
    import pickle

    full = uavland.simulate_many(three[:1], workers=0, t_end=20.0, max_points=None)[0]
    light = light_result(full, 30)
    for result in (full, light):
        data = pickle.dumps(result)
        back = pickle.loads(data)
        assert np.shares_memory(back.uav_pos, back.y)
        for name in ("t", "y", "uav_pos", "uav_vel", "platform_pos", "platform_vel", "accel"):
            np.testing.assert_array_equal(getattr(back, name), getattr(result, name))
        assert back.metrics == result.metrics and back.status is result.status
        assert len(data) < len(pickle.dumps(result.__dict__))  # the four views were left out


# -- the main module: scripts without the guard, python -c, stdin, notebooks ----------------
RUNS = """
from uavland import scenarios, simulate_many
results = simulate_many([scenarios.paper()] * 3, workers=2, chunk_size=1, t_end=2.0)
print("done", len(results), results[0].status.value)
"""


@pytest.mark.parametrize("how", ["script", "stdin", "-c", "notebook"])
def test_simulate_many_works_without_the_main_guard(tmp_path, how):
    """Before: a script without `if __name__ == "__main__":` re-ran itself in every worker and
    code from stdin made the workers look for a file named <stdin>: a 60-line traceback ending
    in BrokenProcessPool. Now their workers start without the main module."""
    proc = run_python(tmp_path, how, RUNS)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == ["done 3 max_time"]


@pytest.mark.parametrize(
    ("how", "fix"),
    [
        ("script", 'put the call under `if __name__ == "__main__":`'),
        ("stdin", "save the code to a file and run that"),
        ("notebook", "define it in a module file and import it"),
    ],
)
def test_runs_that_need_the_main_module_fail_at_once_naming_the_fix(tmp_path, how, fix):
    """A law registered in __main__ (by name) cannot reach workers that cannot import it: one
    line that names the fix, before any worker starts (no BrokenProcessPool)."""
    code = MAIN_LAW + RUNS.replace("t_end=2.0", "t_end=2.0, law='mine', solver='radau'")
    proc = run_python(tmp_path, how, code)
    assert proc.returncode == 1
    last = proc.stderr.strip().splitlines()[-1]
    assert last == (
        "RuntimeError: simulate_many: the runs need the law 'mine' (registered in __main__), "
        + {
            "script": "and each worker would run this script again; ",
            "stdin": "which worker processes cannot import from code read from stdin; ",
            "notebook": "which worker processes cannot import from python -c code or a notebook; ",
        }[how]
        + fix
        + " (or pass workers=0 to run in this process)"
    )
    assert "BrokenProcessPool" not in proc.stderr and "done" not in proc.stdout


def test_a_guarded_script_still_gives_its_workers_the_main_module(tmp_path):
    """Under the guard the workers import the script (as multiprocessing does), so a law it
    registers at its top level reaches them."""
    body = RUNS.replace("t_end=2.0", "t_end=2.0, law='mine', solver='radau'")
    guarded = "".join(f"    {line}\n" for line in body.splitlines())
    code = MAIN_LAW + "if __name__ == '__main__':\n" + guarded
    proc = run_python(tmp_path, "script", code)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == ["done 3 max_time"]
