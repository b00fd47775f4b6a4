"""The vectorised kernels of issue 15 against the loops they replace, side by side in one process.

    python benchmarks/vector_kernels.py   # prints a table, writes benchmarks/vector_kernels.json

* all-pairs pair terms (no cut), both body kinds, at the initial state of
  ``random(1000, 20, seed=0)`` with its gains: ``allpairs._pair_forces_all`` (one visit per
  pair, scattering into both bodies: the compiler does not vectorise it) against
  ``allpairs._pair_forces_rows`` (one sum per body over all the others: twice the terms, but
  vectorised), the kernel of the all-pairs RHS from ``ROW_SUM_MIN_N`` pairs;
* wall and obstacle terms of every body (q = 20) at the initial state of
  ``random(10000, 20, seed=0)``: ``forces._body_field`` in a loop over the 20,000 bodies against
  ``forces._body_fields_fast`` (the threaded RHS's, here on one thread over all rows).

Best and mean of repeated calls (benchmarks/timing.py), the two alternated in rounds so both
see the same load; the load average is recorded. Also prints the largest difference of the
results relative to their largest entry (rounding: the order of the additions differs).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numba as nb
import numpy as np

import uavland
from uavland.compiled import forces

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from timing import best_mean_ms, save_json  # noqa: E402


@nb.njit(cache=False, nogil=True, error_model="numpy")
def _fields_loop(x, n, rp, rv, eta, oc, ro, be, ga, al, vs, G, out):
    for row in range(2 * n):
        i = row % n
        base, r = (12 * i, rp[i]) if row < n else (12 * i + 6, rv[i])
        wg, og = (be[i], al[i]) if row < n else (ga[i], vs[i])
        a, f0, f1, f2, _, _ = forces._body_field(x, base, r, eta, oc, ro, wg, og, G[row], False)
        out[row, 0], out[row, 1], out[row, 2], out[row, 3] = a, f0, f1, f2


def _fields_fast(x, n, rp, rv, eta, oc, ro, be, ga, al, vs, G, out):
    centres = (oc[:, 0].copy(), oc[:, 1].copy(), oc[:, 2].copy())  # as the threaded RHS does
    forces._body_fields_fast(x, n, 0, 2 * n, rp, rv, eta, *centres, ro, be, ga, al, vs, G, out)


def _rel(a, b) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _pairs_case(rounds: int) -> list[dict]:
    sc = uavland.scenarios.random(1000, 20, seed=0)
    p, x, n = sc.params, sc.initial_state(), sc.n
    G = np.empty(2 * n)
    blocks = x.reshape(n, 4, 3)
    G[:n] = 0.5 * np.sum((blocks[:, 0] - blocks[:, 2] - [0, 0, 5.0]) ** 2, axis=1)
    G[n:] = 0.5 * np.sum((blocks[:, 2] - p.target) ** 2, axis=1)
    zeta, psi = np.ascontiguousarray(p.zeta), np.ascontiguousarray(p.psi)
    zt, pt = np.ascontiguousarray(zeta.T), np.ascontiguousarray(psi.T)
    rp, rv = np.ascontiguousarray(p.uav_radius), np.ascontiguousarray(p.platform_radius)
    results = {}

    def call(kernel):
        A, f, parts = np.zeros(n), np.zeros((2 * n, 3)), np.zeros(9)
        scratch = (np.empty((6, n)),) if kernel is forces._pair_forces_all else ()
        kernel(x, n, 0, 0, rp, zeta, zt, G[:n], A, f, parts, *scratch)
        kernel(x, n, 0, 1, rv, psi, pt, G[n:], A, f, parts, *scratch)
        results[kernel] = f

    return _rounds(
        "all-pairs pair terms, n = 1000 (both kinds)",
        {"pair loop (before)": lambda: call(forces._pair_forces_all),
         "row sums (after)": lambda: call(forces._pair_forces_rows)},
        rounds, 20,
        lambda: _rel(results[forces._pair_forces_rows], results[forces._pair_forces_all]),
    )  # fmt: skip


def _fields_case(rounds: int) -> list[dict]:
    sc = uavland.scenarios.random(10000, 20, seed=0)
    p, x, n = sc.params, sc.initial_state(), sc.n
    G = np.random.default_rng(0).uniform(1e3, 1e6, 2 * n)
    c = np.ascontiguousarray
    args = (x, n, c(p.uav_radius), c(p.platform_radius), c(p.workspace, dtype=float),
            c(p.obstacle_center).reshape(-1, 3), c(p.obstacle_radius), c(p.beta), c(p.gamma),
            c(p.alpha).reshape(n, -1), c(p.varsigma).reshape(n, -1), G)  # fmt: skip
    outs = {name: np.empty((2 * n, 4)) for name in ("loop", "fast")}
    return _rounds(
        "wall + obstacle terms, 20,000 bodies, q = 20",
        {"_body_field (before)": lambda: _fields_loop(*args, outs["loop"]),
         "_body_fields_fast (after)": lambda: _fields_fast(*args, outs["fast"])},
        rounds, 50, lambda: _rel(outs["fast"], outs["loop"]),
    )  # fmt: skip


def _rounds(case, fns, rounds, repeat, diff) -> list[dict]:
    rows = []
    for k in range(rounds):
        for name, fn in fns.items():
            best, mean = best_mean_ms(fn, repeat)
            rows.append({"case": case, "kernel": name, "round": k, "best_ms": best,
                         "mean_ms": mean, "load_average": os.getloadavg()})  # fmt: skip
    d = diff()
    for r in rows:
        r["max_rel_diff"] = d
    return rows


def main() -> int:
    rows = _pairs_case(3) + _fields_case(3)
    print(f"{'case':46} {'kernel':26} {'best ms':>8} {'mean ms':>8}  load")
    for r in rows:
        print(
            f"{r['case']:46} {r['kernel']:26} {r['best_ms']:8.3f} {r['mean_ms']:8.3f}"
            f"  {r['load_average'][0]:.2f}"
        )
    for case in dict.fromkeys(r["case"] for r in rows):
        best = {}
        for r in rows:
            if r["case"] == case:
                best[r["kernel"]] = min(best.get(r["kernel"], np.inf), r["best_ms"])
        (b, before), (a, after) = best.items()
        diff = next(r["max_rel_diff"] for r in rows if r["case"] == case)
        print(f"{case}: {before / after:.2f}x (best of rounds); max rel. diff {diff:.1e}")
    out = {
        "generated": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "cpus": os.cpu_count(),
        "rows": rows,
    }
    save_json(HERE / "vector_kernels.json", out, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
