"""Thousand-trial robustness studies, this tree against an older commit, side by side.

    python benchmarks/study_speed.py [--trials 1000] [--reps 1] [--base f8416e5]

Each case is ``uavland robustness FILE --trials N -q --workers 2`` run as a new user runs it
(a fresh process: imports and numba's cache load included), from a checkout of ``--base``
(``git archive``) and from this tree, interleaved ``--reps`` times, with one numba cache
folder warmed first for both. The cases:

* ``disturbed``: examples/paper-realizable-disturbed.yaml (issue 33: 400 s at 50 Hz, sensor
  noise and gusts, trials differing in their seeds);
* ``quadrotor``: examples/paper-realizable-quadrotor.yaml with initial positions jittered by
  0.2 m and gains within 5 % (issue 30's closed-loop study: two Crazyflies on two cars);
* ``quadrotor, stop at touchdown``: the same with ``landing.stop: touchdown`` (this tree only:
  the option is new), each trial ended at its last soft touchdown;
* ``quadrotor at 100 Hz, stop at touchdown``: that with the attitude loop at 100 Hz
  (``plant.uav.inner_rate: 100``, stable for the Crazyflie: docs/practice.md), this tree only.

``--cases NAME ...`` runs only those cases.

Where both trees run a case their tables must be equal (every column but wall_s; checked).
Prints the numbers and saves benchmarks/study_speed.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

import yaml

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from trial_cost import _checkout, _study, _table  # noqa: E402

QUAD = ROOT / "examples" / "paper-realizable-quadrotor.yaml"
JITTER = ["--jitter-uav", "0.2", "--jitter-platform", "0.2", "--gain-scale", "0.05"]


def _stopped_copy(where: Path, inner_rate: float | None = None) -> Path:
    """The quadrotor example with ``landing.stop: touchdown`` (and ``inner_rate``, if given)."""
    data = yaml.safe_load(QUAD.read_text())
    data["landing"]["stop"] = "touchdown"
    name = "paper-realizable-quadrotor-stop"
    if inner_rate is not None:
        data["plant"]["uav"]["inner_rate"] = inner_rate
        name += f"-{inner_rate:g}hz"
    path = where / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--reps", type=int, default=1)
    parser.add_argument("--base", default="f8416e5", help="commit of the old path")
    parser.add_argument("--json", default="study_speed", help="benchmarks/NAME.json")
    parser.add_argument("--cases", nargs="*", help="only these cases (default: all)")
    args = parser.parse_args()
    result: dict = {"cpu_count": os.cpu_count(), "trials": args.trials, "base": args.base}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp / "numba"))
        trees = {"old": _checkout(args.base, tmp), "new": ROOT / "src"}
        cases = {
            "disturbed": (ROOT / "examples" / "paper-realizable-disturbed.yaml", [], trees),
            "quadrotor": (QUAD, JITTER, trees),
            "quadrotor, stop at touchdown": (_stopped_copy(tmp), JITTER, {"new": trees["new"]}),
            "quadrotor at 100 Hz, stop at touchdown": (
                _stopped_copy(tmp, 100.0),
                JITTER,
                {"new": trees["new"]},
            ),
        }
        if args.cases:
            cases = {name: cases[name] for name in args.cases}
        for c, (scenario, flags, where) in enumerate(cases.values()):
            for name, src in where.items():  # compile / load the kernels into the shared cache
                _study(src, tmp / f"warm-{c}-{name}", 4, env, scenario, flags)
        runs: dict = {case: {name: [] for name in where} for case, (_, _, where) in cases.items()}
        for rep in range(args.reps):
            for c, (case, (scenario, flags, where)) in enumerate(cases.items()):
                names = list(where) if rep % 2 == 0 else list(where)[::-1]
                for name in names:
                    out = tmp / f"{c}-{name}-{rep}"
                    runs[case][name].append(
                        _study(where[name], out, args.trials, env, scenario, flags)
                    )
                    print(f"  {case}, {name}, rep {rep}: {runs[case][name][-1]}", flush=True)
        equal = {
            case: _table(tmp / f"{c}-old-0" / "trials.csv")
            == _table(tmp / f"{c}-new-0" / "trials.csv")
            for c, (case, (_, _, where)) in enumerate(cases.items())
            if "old" in where
        }
        statuses = {}
        for c, case in enumerate(cases):
            rows = _table(tmp / f"{c}-new-0" / "trials.csv")
            counts: dict = {}
            for row in rows:
                counts[row["status"]] = counts.get(row["status"], 0) + 1
            statuses[case] = counts
    result["runs"] = runs
    result["tables_equal"] = equal
    result["status_counts_new"] = statuses
    for case, by_tree in runs.items():
        for name, reps in by_tree.items():
            walls = [r["wall_s"] for r in reps]
            print(f"{case}, {name}: {args.trials} trials, wall {min(walls):.1f}-{max(walls):.1f} s")
    print("tables equal:", equal)
    (HERE / f"{args.json}.json").write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
