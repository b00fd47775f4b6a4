"""The compiled hot paths without small allocations, this tree against an older commit, side by
side in one run.

    python benchmarks/work_arrays.py [--repeat 5] [--base 727e7fa] [--base-dir DIR]

What changed (results bit for bit the same): the all-pairs terms of the law (below 64 pairs)
wrote six arrays they allocated at every call; they now use a scratch array of the force's work
set (``forces.force_with_work``: made once a run by CVODE's RHS callback, the sampled loop and
the diagnostics). The quadrotors' work arrays are made once a run (in the sampled loop's
PlantState), not once a control sample, and a car step takes its heading's cos and sin from
the step before.

Cases, each timed in a fresh interpreter per tree (best of ``--repeat``), the trees one after
the other for every case so both see the same machine load:

* ``law``: the sampled loop's law at one state (force and L's parts; ``sampled_loop._law``),
  us, over the 20,000 recorded states of one trial of examples/paper-realizable-disturbed.yaml;
* ``rhs``: the closed loop's right-hand side at one state with its work arrays made once
  (``forces.rhs_into_work``, what CVODE's compiled callback calls), us, over the states of
  Table I's run;
* ``table1``, ``disturbed``, ``quadrotor``, ``random8``: ``simulate()`` of Table I (paper), of
  examples/paper-realizable-disturbed.yaml, of examples/paper-realizable-quadrotor.yaml and of
  ``random(8, 3)`` to 300 s, ms.

The base tree is ``git archive BASE src`` into ``--base-dir`` (kept: its numba cache is made
once, minutes, then reused). Prints the table and saves benchmarks/work_arrays.json.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from timing import machine_header, save_json  # noqa: E402
from trial_cost import _checkout, _timed, law_harness  # noqa: E402

CASES = ("law", "rhs", "table1", "disturbed", "quadrotor", "random8")


def _states(scenario):
    """The run's recorded states (T, 12 n) and its compiled model."""
    import numpy as np

    from uavland.compiled import compiled_model
    from uavland.model.control import get_law
    from uavland.simulation.simulate import simulate

    res = simulate(scenario, max_points=None)
    model = compiled_model(scenario.params, get_law("exact"), None)
    return np.ascontiguousarray(res.y[:-1]), model


def _per_state(fn, Y, *args, repeat: int) -> float:
    fn(Y[:4], *args)
    best = min(_timed(fn, Y, *args) for _ in range(repeat))
    return 1e6 * best / Y.shape[0]


def child(case: str, repeat: int) -> float:
    """One case in this interpreter (sources from PYTHONPATH): us a state or ms a run."""
    import numba
    import numpy as np

    from uavland.compiled import forces
    from uavland.compiled.forces import NO_ROWS
    from uavland.scenario import builtins, load_scenario
    from uavland.simulation.simulate import simulate

    disturbed = load_scenario(ROOT / "examples" / "paper-realizable-disturbed.yaml")
    if case == "law":
        from uavland.analysis.metrics import LandingCriteria
        from uavland.solvers import sampled as sm

        Y, model = _states(disturbed)
        inputs = sm._Inputs(disturbed, model, 400.0, None, LandingCriteria())
        code, args, pairs, cut, delta, held, _, _ = inputs.law
        laws = law_harness()
        return _per_state(laws, Y, inputs.n, code, args, pairs, cut, delta, held, repeat=repeat)
    if case == "rhs":
        Y, model = _states(builtins.paper())
        code, arrs, pairs, cut = model.kernel_arguments()
        delta = np.ascontiguousarray(model.delta)
        rhs, work_of = forces.rhs_into_work, forces.force_with_work

        @numba.njit
        def rhss(Y, n, code, delta, a, pairs, cut):
            out, s = np.empty(Y.shape[1]), 0.0
            work = work_of(n)
            for k in range(Y.shape[0]):
                rhs(Y[k], out, n, code, delta, a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7],
                    a[8], a[9], a[10], a[11], pairs, cut, NO_ROWS, work)  # fmt: skip
                s += out[3]
            return s

        return _per_state(rhss, Y, model.n, code, delta, arrs, pairs, cut, repeat=repeat)
    run = {
        "table1": (builtins.paper(), None),
        "disturbed": (disturbed, None),
        "quadrotor": (load_scenario(ROOT / "examples" / "paper-realizable-quadrotor.yaml"), None),
        "random8": (builtins.random(8, 3), 300.0),
    }[case]
    simulate(run[0], t_end=run[1])  # numba's cache loaded
    return 1e3 * min(_timed(simulate, run[0], run[1]) for _ in range(repeat))


def _base_src(commit: str, where: Path) -> Path:
    """``commit``'s src under where/commit, unpacked once (kept with its numba cache)."""
    src = where / commit / "old" / "src"
    if not src.exists():
        (where / commit).mkdir(parents=True, exist_ok=True)
        _checkout(commit, where / commit)
    return src


def _in_child(src: Path, case: str, repeat: int) -> float:
    argv = [sys.executable, __file__, "--child", case, "--repeat", str(repeat)]
    env = dict(os.environ, PYTHONPATH=str(src))
    out = subprocess.run(argv, env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-2000:])
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--base", default="727e7fa", help="commit of the old path")
    ap.add_argument("--base-dir", default="/tmp/uavland-bench-base", help="where it is unpacked")
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--json", default="work_arrays", help="benchmarks/NAME.json")
    args = ap.parse_args()
    if args.child:
        print(child(args.child, args.repeat))
        return
    trees = {"base": _base_src(args.base, Path(args.base_dir)), "this": ROOT / "src"}
    for src in trees.values():  # numba's caches made or loaded (not timed)
        _in_child(src, "law", 1)
        _in_child(src, "quadrotor", 1)
    rows = {}
    for case in args.cases:
        rows[case] = {name: _in_child(src, case, args.repeat) for name, src in trees.items()}
        base, this = rows[case]["base"], rows[case]["this"]
        unit = "us" if case in ("law", "rhs") else "ms"
        print(f"{case:10s} base {base:9.3f} {unit}   this {this:9.3f} {unit}   x{base / this:.2f}")
    result = {**machine_header(), "base_commit": args.base, "repeat": args.repeat, "cases": rows}
    save_json(HERE / f"{args.json}.json", result)


if __name__ == "__main__":
    main()
