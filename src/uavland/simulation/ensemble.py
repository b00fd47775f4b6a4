"""simulate_many(scenarios, ...) -> list[Result]: many independent small runs in few calls.

The runs are split into chunks (about four per worker) and each chunk is simulated by one
call in a worker process (``concurrent.futures.ProcessPoolExecutor``; ``workers=0`` runs them
in this process), so a run costs no task of its own. The workers are forked from a fork
server (``multiprocessing``'s "forkserver") that has imported uavland and loaded Table I's
kernels once (:mod:`uavland.simulation._warm_worker`): the first call in a process pays about 1.3 s
for
that server, later calls start their workers in milliseconds (spawned where the platform has
no fork server: about 1-2 s each call). Inside a worker every run is
:func:`uavland.simulate` with the same options and the back-end ``solver`` (default ``"cvode"``,
simulate's own: on small scenarios CVODE calls compiled callbacks and a run makes no Python
call per step, see :mod:`uavland.solvers.cvode_jit`; ``"radau-jit"`` is the compiled Radau),
and numba's thread pool is held at one thread: on a machine whose cores are all busy with
workers, numba's threads only wait for each other (measured when the gain gathering was a
parallel kernel, Table I, 2 cores, load ~8: 36 ms a model with 2 threads, 0.012 ms with one),
and large runs would use them (the all-pairs row sums from 256 pairs, the cut kernels from
1000).

The main module: the workers import it again (as multiprocessing does) only when the call comes
from a script under ``if __name__ == "__main__":``; from a script without the guard or from
code read from stdin they start without it, which works unless the runs need something defined
there (then a one-line RuntimeError names the fix; :mod:`uavland.simulation._main_module`).
``python -c`` code and notebooks work as they are.

Light Results (what comes back from the workers): with ``max_points`` (default 200) each
Result keeps at most that many of its samples (evenly spread over the stored steps, the first
and the last always kept), no dense output and no compiled model, while its ``metrics`` were
computed in the worker from every step of the run (landing times, clearances, the rise of L
are those of the full run). ``Result.at`` then interpolates between the kept samples (cubic
Hermite, from the samples only). ``max_points=None`` returns full Results (every step, and the
solver's dense output).
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import os
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from typing import Any

import numpy as np

from uavland.scenario import Scenario
from uavland.simulation._main_module import (
    STDIN,
    UNGUARDED,
    check_main,
    defined_in_main,
    main_problem,
    worker_context,
)
from uavland.simulation.result import Result

__all__ = [
    "simulate_many",
    "light_result",
    "process_pool",
    "check_study",
    "single_threaded_numba",
    "DEFAULT_SOLVER",
]

DEFAULT_SOLVER = "cvode"


@contextlib.contextmanager
def single_threaded_numba() -> Iterator[None]:
    """Run numba's parallel kernels on one thread inside the block (restored after)."""
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)


def light_result(result: Result, max_points: int) -> Result:
    """``result`` with at most ``max_points`` samples (>= 2; first and last kept), no dense
    output and no compiled model, and the metrics of the full run."""
    if max_points < 2:
        raise ValueError(f"max_points: must be at least 2, got {max_points}")
    metrics = result.metrics  # from every step, before thinning
    size = result.t.size
    if size <= max_points:
        keep = np.arange(size)
    else:
        keep = np.unique(np.linspace(0, size - 1, max_points).round().astype(int))
    return replace(
        result,
        t=result.t[keep],
        y=result.y[keep],
        lyapunov=result.lyapunov[keep],
        lyapunov_rate=result.lyapunov_rate[keep],
        dissipation=result.dissipation[keep],
        breakdown={k: v[keep] for k, v in result.breakdown.items()},
        clearance={k: v[keep] for k, v in result.clearance.items()},
        accel=result.accel[keep],
        plant_rows=None if result.plant_rows is None else result.plant_rows[keep],
        dense=None,
        model=None,
        _metrics=metrics,
    )


WARM_MODULE = "uavland.simulation._warm_worker"


def _pool_context():
    """The workers' start method: "forkserver", its server preloading :data:`WARM_MODULE`
    (uavland imported, Table I's kernels loaded: each worker is forked from it warm; the server
    lives as long as this process, so later calls start their workers in milliseconds), where
    the platform has it; else "spawn". Never a plain fork of this process: a forked child of
    a process whose numba runs OpenMP threads hangs or aborts."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload([WARM_MODULE])
    return context


def process_pool(workers: int, problem: str | None = None) -> ProcessPoolExecutor:
    """``workers`` processes forked from the warm fork server (:func:`_pool_context`), started
    without the main module where a worker could not import it: ``problem``
    (:func:`~uavland.simulation._main_module.main_problem`, found here when None) is a script
    calling this outside ``if __name__ == "__main__":`` or code read from stdin."""
    problem = main_problem() if problem is None else problem
    context = worker_context(_pool_context(), import_main=problem not in (STDIN, UNGUARDED))
    return ProcessPoolExecutor(max_workers=workers, mp_context=context)


def _check_workers(who: str, scenarios: Sequence[Scenario], options: dict, instead: str) -> str:
    """:func:`main_problem`, after the one-line RuntimeError of ``check_main`` when the
    ``scenarios``, run with ``options`` (a ``law`` there overrides each scenario's), need
    something of ``__main__`` that the workers cannot import."""
    problem = main_problem()
    laws = {options.get("law") or s.simulation.law for s in scenarios}
    laws = {law for law in laws if isinstance(law, str)}
    check_main(problem, defined_in_main(options, laws, {type(s) for s in scenarios}), who, instead)
    return problem


def check_study(who: str, scenarios: Sequence[Scenario], options: dict) -> None:
    """For a study about to run on :func:`process_pool`'s workers (the "processes" scheduler):
    simulate_many's check of what the runs need of ``__main__``; ``who`` names the study."""
    _check_workers(who, scenarios, options, 'pass scheduler="synchronous" to run in this process')


def _run_chunk(scenarios: list[Scenario], max_points: int | None, options: dict) -> list[Result]:
    from uavland.simulation.simulate import simulate

    out = []
    with single_threaded_numba():
        for scenario in scenarios:
            result = simulate(scenario, **options)
            out.append(result if max_points is None else light_result(result, max_points))
    return out


def simulate_many(
    scenarios: Sequence[Scenario],
    *,
    workers: int | None = None,
    chunk_size: int | None = None,
    max_points: int | None = 200,
    solver: str = DEFAULT_SOLVER,
    **options: Any,
) -> list[Result]:
    """Simulate every scenario (independent runs) and return their Results in input order.

    scenarios: any sequence of :class:`~uavland.scenario.Scenario`; options: those of
    :func:`uavland.simulate` (t_end, law, rtol, atol, landing, interaction_radius ...; not
    ``progress``, ``t_eval`` or ``throw``), the same for every run. solver: the back-end
    (default ``"cvode"``, simulate's default, so each run is the Result simulate gives).
    workers: processes (default ``os.cpu_count()``; 0 runs everything in this process);
    chunk_size: runs per call into a worker (default: about four chunks per worker).
    max_points: the light Results of the module docstring (None: full Results). A failed run
    is a Result with its status, as from simulate; an option simulate does not take is a
    TypeError here, a bad value the ValueError simulate raises (from the worker).
    """
    for name in ("progress", "t_eval", "throw"):
        if name in options:
            raise ValueError(f"{name}: not taken by simulate_many (each run is a plain call)")
    if max_points is not None and int(max_points) < 2:
        raise ValueError(f"max_points: must be at least 2, got {max_points}")
    items = list(scenarios)
    for k, item in enumerate(items):
        if not isinstance(item, Scenario):
            raise TypeError(f"scenarios[{k}]: a Scenario, got {type(item).__name__}")
    if not items:
        return []
    options = {**options, "solver": solver}
    import inspect

    from uavland.simulation.simulate import simulate
    from uavland.solvers.base import get_backend

    taken = inspect.signature(simulate).parameters
    for name in options:
        if name not in taken or name == "scenario":
            raise TypeError(f"simulate_many: simulate() takes no option {name!r}")

    get_backend(solver)  # an unknown name fails here, before any process starts
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if workers <= 0 or len(items) == 1:
        return _run_chunk(items, max_points, options)
    size = chunk_size or max(1, math.ceil(len(items) / (4 * workers)))
    chunks = [items[k : k + size] for k in range(0, len(items), size)]
    # the workers import the main module only from a script that calls this under the guard
    problem = _check_workers(
        "simulate_many", items, options, "pass workers=0 to run in this process"
    )
    with process_pool(min(workers, len(chunks)), problem) as pool:
        futures = [pool.submit(_run_chunk, chunk, max_points, options) for chunk in chunks]
        return [result for future in futures for result in future.result()]
