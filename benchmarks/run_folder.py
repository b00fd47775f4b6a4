"""What `uavland run` costs beyond the simulation: the run folder (figures and report) of Table
I, this tree against an older commit side by side, and the first run on a cold numba cache.

    python benchmarks/run_folder.py [--repeat 3] [--base 4517a96] [--base-dir DIR] [--cold]

* ``folder``: ``runfolder.write_run`` of Table I's result (result.npz, trajectory files, the
  seven figures at 200 dpi, report.html), s, best of ``--repeat``, each tree in a fresh
  interpreter, one after the other. The report used to draw every figure again (at 130 dpi);
  it now embeds the PNG files the folder has just written.
* ``--cold`` (this tree only): ``uavland run --no-figures --no-report`` with
  ``NUMBA_CACHE_DIR`` an empty folder, then again warm: wall s and summary.json's
  ``compile_time_s``.

The base tree is ``git archive BASE src`` into ``--base-dir`` (kept with its numba cache).
Prints the table and saves benchmarks/run_folder.json.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from timing import machine_header, save_json  # noqa: E402
from work_arrays import _base_src  # noqa: E402


def child(repeat: int) -> float:
    """Best seconds of write_run of Table I in this interpreter (sources from PYTHONPATH)."""
    from uavland.output import runfolder
    from uavland.scenario import builtins
    from uavland.simulation.simulate import simulate

    result = simulate(builtins.paper())
    best = float("inf")
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeat + 1):  # the first one imports matplotlib and plotly: not timed
            start = time.perf_counter()
            runfolder.write_run(result, Path(tmp) / f"run{k}")
            if k:
                best = min(best, time.perf_counter() - start)
    return best


def _in_child(src: Path, repeat: int) -> float:
    argv = [sys.executable, __file__, "--child", "--repeat", str(repeat)]
    env = dict(os.environ, PYTHONPATH=str(src), MPLBACKEND="Agg")
    out = subprocess.run(argv, env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-2000:])
    return float(out.stdout.strip().splitlines()[-1])


def cold_and_warm() -> dict:
    """`uavland run` of Table I on an empty numba cache, then warm: wall and compile seconds."""
    uavland = Path(sys.executable).parent / "uavland"
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "numba"))
        for name in ("cold", "warm"):
            out = Path(tmp) / name
            start = time.perf_counter()
            argv = [str(uavland), "run", "--out", str(out), "--no-figures", "--no-report", "-q"]
            subprocess.run(argv, env=env, check=True, capture_output=True)
            summary = json.loads((out / "summary.json").read_text())
            rows[name] = {
                "command_s": time.perf_counter() - start,
                "simulate_s": summary["wall_time_s"],
                "compile_s": summary["compile_time_s"],
            }
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--base", default="4517a96", help="commit of the old path")
    ap.add_argument("--base-dir", default="/tmp/uavland-bench-base", help="where it is unpacked")
    ap.add_argument("--cold", action="store_true", help="also the first run on a cold cache")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(child(args.repeat))
        return
    trees = {"base": _base_src(args.base, Path(args.base_dir)), "this": ROOT / "src"}
    folder = {name: _in_child(src, args.repeat) for name, src in trees.items()}
    print(
        f"folder     base {folder['base']:7.2f} s   this {folder['this']:7.2f} s   "
        f"x{folder['base'] / folder['this']:.2f}"
    )
    result = {**machine_header(), "base_commit": args.base, "repeat": args.repeat}
    result["folder_s"] = folder
    if args.cold:
        result["first_run"] = rows = cold_and_warm()
        for name, row in rows.items():
            print(
                f"{name:10s} command {row['command_s']:6.1f} s   simulate {row['simulate_s']:6.2f}"
                f" s   compiling {row['compile_s']:6.2f} s"
            )
    save_json(HERE / "run_folder.json", result)


if __name__ == "__main__":
    main()
