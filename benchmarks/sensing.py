"""Landing on what the UAVs can sense (issue 31): delay compensation and the fix rate x latency
study of examples/paper-realizable-sensing.yaml.

    python benchmarks/sensing.py                       # both parts, benchmarks/sensing.json
    python benchmarks/sensing.py --trials 200 --grid-trials 20
    python benchmarks/sensing.py --part delay          # only the delay comparison
    python benchmarks/sensing.py --part nees --out benchmarks/sensing_nees.json

Delay compensation: the example's trials (disturbance and sensing seeds 0 .. trials - 1, the
same seeds for both arms, so the comparison is paired) with the filter fusing every fix at its
capture time (``ignore_latency: false``, the example) and at its arrival time as if captured
then (``ignore_latency: true``). Per arm: landed trials (Wilson 95 % interval), the touchdown
offset (horizontal distance of the UAV from its deck's centre at touchdown, m) per pair and
pooled: median, p95, max; the estimate's position error RMS and NEES per pair.

Fix rate x latency: the same example with the fix's rate and fixed latency set per cell (the
other fix settings as in the example), ``grid-trials`` seeds per cell; success rate and p95
touchdown offset per cell, drawn as two heat maps into docs/img/sensing_rate_latency.png.

NEES: the platform filter's NEES (full state, 9 dof for the example's ca filter, and
position, 3 dof) time-averaged while tracking (the phases after the first 5 s), then averaged
over ``nees-trials`` trials (seeds 0 ..), per pair, over the whole run, the approach (to
touchdown) and the landed time (from touchdown + 5 s), with the chi-square 95 % band of that
mean; then the whole-run NEES per dof of the filter re-run open loop
(:func:`uavland.analysis.estimates.platform_estimates`) on the same trajectories with other
models and process noises (``sweep-trials`` trials).

Trials run in a process pool (``--workers``, default 2); each is ``uavland.simulate`` of the
scenario with that seed (``max_points=2``: the metrics do not depend on the recorded rows).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
EXAMPLE = ROOT / "examples" / "paper-realizable-sensing.yaml"
FIGURE = ROOT / "docs" / "img" / "sensing_rate_latency.png"
RATES = (1.0, 2.0, 5.0, 10.0, 20.0)  # Hz
LATENCIES = (0.05, 0.1, 0.2, 0.4, 0.8)  # s


def _scenario(ignore_latency: bool = False, rate: float | None = None, latency=None):
    import uavland

    sc = uavland.Scenario.from_file(EXAMPLE)
    sensing = sc.sensing.model_dump()
    sensing["filter"]["ignore_latency"] = bool(ignore_latency)
    if rate is not None:
        sensing["fix"]["rate"] = float(rate)
    if latency is not None:
        sensing["fix"]["latency"] = float(latency)
    return sc.with_updates(sensing=sensing)


def _trial(job) -> dict:
    """One seeded run: its status and per pair the touchdown offset and estimate numbers."""
    import uavland

    key, seed, settings = job
    r = uavland.simulate(_scenario(**settings), seed=seed, max_points=2)
    pairs = [
        {
            "offset": p.touchdown_offset,
            "kind": p.touchdown_kind,
            "position_rms": p.estimate_position_rms,
            "nees": p.estimate_nees,
            "time_without_fix": p.estimate_time_without_fix,
        }
        for p in r.metrics.pairs
    ]
    return {"key": key, "seed": seed, "landed": r.status is uavland.Status.LANDED, "pairs": pairs}


def _run(jobs, workers: int) -> list[dict]:
    if workers <= 1:
        return [_trial(j) for j in jobs]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(_trial, jobs, chunksize=4))


def _wilson(k: int, n: int) -> tuple[float, float]:
    from uavland.studies.study_report import wilson_interval

    return wilson_interval(k, n)


def _pct(values, q: float) -> float | None:
    v = [x for x in values if x is not None and np.isfinite(x)]
    return float(np.percentile(v, q)) if v else None


def _summary(trials: list[dict]) -> dict:
    n = len(trials)
    k = sum(t["landed"] for t in trials)
    out = {"trials": n, "landed": k, "wilson_95": _wilson(k, n)}
    out["not_landed"] = [t["seed"] for t in trials if not t["landed"]]
    npairs = len(trials[0]["pairs"])
    pooled = []
    for i in range(npairs):
        offs = [t["pairs"][i]["offset"] for t in trials]
        pooled += offs
        out[f"pair{i}"] = {
            "offset_median": _pct(offs, 50),
            "offset_p95": _pct(offs, 95),
            "offset_max": _pct(offs, 100),
            "position_rms_mean": float(np.mean([t["pairs"][i]["position_rms"] for t in trials])),
            "nees_mean": float(np.mean([t["pairs"][i]["nees"] for t in trials])),
        }
    out["pooled"] = {
        "offset_median": _pct(pooled, 50),
        "offset_p95": _pct(pooled, 95),
        "offset_max": _pct(pooled, 100),
    }
    return out


def delay(trials: int, workers: int) -> dict:
    jobs = [
        (arm, s, {"ignore_latency": arm == "ignored"})
        for arm in ("compensated", "ignored")
        for s in range(trials)
    ]
    done = _run(jobs, workers)
    res = {
        arm: _summary([t for t in done if t["key"] == arm]) for arm in ("compensated", "ignored")
    }
    print(f"\ndelay compensation, {trials} trials per arm (seeds 0..{trials - 1}):")
    print(f"{'arm':12s} {'landed':>9s} {'Wilson 95 %':>15s}  offset p95 pair0 / pair1 / pooled (m)")
    for arm, s in res.items():
        lo, hi = s["wilson_95"]
        p = [s["pair0"]["offset_p95"], s["pair1"]["offset_p95"], s["pooled"]["offset_p95"]]
        print(
            f"{arm:12s} {s['landed']:>4d}/{s['trials']:<4d} [{lo:.3f}, {hi:.3f}]    "
            + " / ".join("-" if v is None else f"{v:.3f}" for v in p)
        )
    return res


def grid(trials: int, workers: int) -> dict:
    jobs = [
        ((rate, lat), s, {"rate": rate, "latency": lat})
        for rate in RATES
        for lat in LATENCIES
        for s in range(trials)
    ]
    done = _run(jobs, workers)
    cells = []
    for rate in RATES:
        for lat in LATENCIES:
            ts = [t for t in done if tuple(t["key"]) == (rate, lat)]
            offs = [p["offset"] for t in ts for p in t["pairs"]]
            k = sum(t["landed"] for t in ts)
            cells.append(
                {
                    "rate": rate,
                    "latency": lat,
                    "trials": len(ts),
                    "landed": k,
                    "wilson_95": _wilson(k, len(ts)),
                    "offset_p95": _pct(offs, 95),
                    "offset_median": _pct(offs, 50),
                    "not_landed": [t["seed"] for t in ts if not t["landed"]],
                }
            )
    print(f"\nfix rate x latency, {trials} trials per cell: landed / p95 touchdown offset (m)")
    print("rate \\ latency " + "".join(f"{lat:>14g}" for lat in LATENCIES))
    for rate in RATES:
        row = [c for c in cells if c["rate"] == rate]
        print(
            f"{rate:>8g} Hz    "
            + "".join(
                f"{c['landed']:>5d}/{c['trials']:<2d} "
                + ("   -  " if c["offset_p95"] is None else f"{c['offset_p95']:.3f}")
                for c in row
            )
        )
    return {"rates": RATES, "latencies": LATENCIES, "cells": cells}


def _nees_trial(job) -> dict:
    """One seeded run recorded at every sample: per pair its NEES by phase, and the whole-run
    NEES of the filter variants re-run on its trajectory."""
    import uavland
    from uavland.analysis.estimates import platform_estimates

    seed, variants = job
    sc = _scenario()
    r = uavland.simulate(sc, seed=seed, max_points=int(sc.simulation.t_end * sc.control.rate) + 2)
    phases = []
    for e, pm in zip(platform_estimates(r.scenario, r.t, r.y), r.metrics.pairs, strict=True):
        tracked = e.tracking & np.isfinite(e.nees)
        ok = tracked & (e.t > 5.0)
        sel = {
            "whole": tracked,  # the loop's estimate_nees
            "approach": ok & (e.t < pm.touchdown_time),
            "landed": ok & (e.t > pm.touchdown_time + 5.0),
        }
        phases.append(
            {k: [float(e.nees[m].mean()), float(e.nees_pos[m].mean())] for k, m in sel.items()}
        )
    sweep = {}
    for model, q in variants:
        sensing = r.scenario.sensing.model_dump()
        sensing["filter"].update(model=model, process_noise=q)
        traces = platform_estimates(r.scenario.with_updates(sensing=sensing), r.t, r.y)
        dof = 9 if model == "ca" else 6
        sweep[f"{model} {_q_text(q)}"] = [
            float(np.nanmean(np.where(e.tracking, e.nees, np.nan))) / dof for e in traces
        ]
    return {"seed": seed, "phases": phases, "sweep": sweep}


def _q_text(q) -> str:
    return " / ".join(f"{v:g}" for v in q) if isinstance(q, tuple) else f"{q:g}"


# q per pair (a tuple) as well as one for both
SWEEP = (
    ("ca", 1e-4),
    ("ca", 3e-4),
    ("ca", 1e-3),
    ("ca", 1e-2),
    ("cv", 3e-3),
    ("cv", 1e-1),
    ("ca", (1.5e-4, 1e-3)),
    ("ca", (1.2e-4, 8e-4)),
    ("ca", (1.2e-4, 7e-4)),
    ("ca", (1e-4, 7e-4)),
    ("ca", (1.2e-4, 6e-4)),
)


def nees(trials: int, sweep_trials: int, workers: int) -> dict:
    from scipy.stats import chi2

    jobs = [(s, SWEEP if s < sweep_trials else ()) for s in range(trials)]
    if workers <= 1:
        done = [_nees_trial(j) for j in jobs]
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            done = list(pool.map(_nees_trial, jobs))
    out = {"trials": trials, "bands": {}, "phases": {}, "sweep_trials": sweep_trials}
    for dof in (9, 3):
        out["bands"][dof] = list(chi2.ppf([0.025, 0.975], dof * trials) / trials)
    print(f"\nNEES, {trials} trials: pair 0 / pair 1 (band)")
    for phase in ("whole", "approach", "landed"):
        for dof, col, what in ((9, 0, "full"), (3, 1, "position")):
            means = np.mean([[p[phase][col] for p in d["phases"]] for d in done], axis=0)
            out["phases"][f"{phase} {what}"] = list(means)
            lo, hi = out["bands"][dof]
            print(f"  {phase:9s} {what:9s} {means[0]:6.2f} / {means[1]:6.2f}  [{lo:.2f}, {hi:.2f}]")
    swept = [d["sweep"] for d in done if d["sweep"]]
    out["sweep"] = {k: list(np.mean([s[k] for s in swept], axis=0)) for k in swept[0]}
    band = chi2.ppf([0.025, 0.975], 9 * sweep_trials) / (9 * sweep_trials)
    out["sweep_band_per_dof_ca"] = list(band)
    print(f"filter re-run, {sweep_trials} trials, whole-run NEES per dof: pair 0 / pair 1")
    for k, v in out["sweep"].items():
        print(f"  {k:18s} {v[0]:.2f} / {v[1]:.2f}")
    return out


def draw(g: dict, path: Path) -> None:
    """Two heat maps: success rate and p95 touchdown offset against fix rate x latency."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rates, lats = g["rates"], g["latencies"]
    succ = np.full((len(rates), len(lats)), np.nan)
    p95 = np.full_like(succ, np.nan)
    for c in g["cells"]:
        i, j = rates.index(c["rate"]), lats.index(c["latency"])
        succ[i, j] = c["landed"] / c["trials"]
        p95[i, j] = np.nan if c["offset_p95"] is None else c["offset_p95"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for ax, data, title, fmt, cmap in (
        (axes[0], succ, "landed (fraction of trials)", "{:.2f}", "RdYlGn"),
        (axes[1], p95, "p95 touchdown offset (m)", "{:.3f}", "viridis"),
    ):
        im = ax.imshow(data, origin="lower", cmap=cmap, aspect="auto")
        ax.set_xticks(range(len(lats)), [f"{v:g}" for v in lats])
        ax.set_yticks(range(len(rates)), [f"{v:g}" for v in rates])
        ax.set_xlabel("fix latency (s)")
        ax.set_ylabel("fix rate (Hz)")
        ax.set_title(title)
        for i in range(len(rates)):
            for j in range(len(lats)):
                if np.isfinite(data[i, j]):
                    ax.text(j, i, fmt.format(data[i, j]), ha="center", va="center", fontsize=9)
        fig.colorbar(im, ax=ax)
    n = g["cells"][0]["trials"]
    fig.suptitle(f"paper-realizable-sensing: {n} trials per cell (5 cm, 60 deg cone, 5 % dropout)")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trials", type=int, default=100, help="trials per delay arm")
    parser.add_argument("--grid-trials", type=int, default=10, help="trials per grid cell")
    parser.add_argument("--nees-trials", type=int, default=12, help="trials of the NEES part")
    parser.add_argument("--sweep-trials", type=int, default=6, help="trials of the q sweep")
    parser.add_argument("--part", choices=("all", "delay", "grid", "nees"), default="all")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=HERE / "sensing.json")
    parser.add_argument("--figure", type=Path, default=FIGURE)
    args = parser.parse_args()
    out = json.loads(args.out.read_text()) if args.out.is_file() else {}
    out["machine"] = {"python": platform.python_version(), "cpus": os.cpu_count()}
    start = time.perf_counter()
    if args.part in ("all", "delay"):
        out["delay"] = delay(args.trials, args.workers)
    if args.part in ("all", "grid"):
        out["grid"] = grid(args.grid_trials, args.workers)
        draw(out["grid"], args.figure)
        print(f"figure: {args.figure}")
    if args.part == "nees":
        out["nees"] = nees(args.nees_trials, args.sweep_trials, args.workers)
    out["command"] = "python benchmarks/sensing.py " + " ".join(
        f"--{k.replace('_', '-')} {v}" for k, v in vars(args).items() if k not in ("out", "figure")
    )
    print(f"wall {time.perf_counter() - start:.0f} s")
    args.out.write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
