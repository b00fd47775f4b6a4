"""Log-log plot of wall time against n from benchmarks/results.json -> docs/performance_scaling.png.

python benchmarks/plot.py [results.json] [out.png]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent


def main(argv: list[str]) -> int:
    src = Path(argv[0]) if argv else HERE / "results.json"
    out = Path(argv[1]) if len(argv) > 1 else HERE.parent / "docs" / "performance_scaling.png"
    data = json.loads(src.read_text())
    recs = [
        r for r in data["records"] if r.get("case", "").startswith("scaling:") and "wall_s" in r
    ]
    n = np.array([r["n"] for r in recs], dtype=float)
    wall = np.array([r["wall_s"] for r in recs])
    steps = np.array([r["steps"] for r in recs], dtype=float)
    fit = data.get("scaling_fit")
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=120)
    ax.loglog(
        n, wall, "o-", label="wall time (default cvode: dense LU below n = 16, GMRES from 16)"
    )
    if fit:
        nn = np.geomspace(50, n.max(), 20)
        ax.loglog(
            nn,
            fit["prefactor_s"] * nn ** fit["exponent"],
            "--",
            label=f"fit n >= 50: {fit['prefactor_s']:.2g} s * n^{fit['exponent']:.2f}",
        )
    ax.loglog(
        n, wall[-1] * (n / n[-1]) ** 2, ":", color="grey", label="n^2 (all pairs), through n = max"
    )
    ax.set_xlabel("pairs n (random scenario, 20 obstacles, t_end = 200 s, rtol 1e-6)")
    ax.set_ylabel("wall time (s)")
    ax.grid(True, which="both", alpha=0.3)
    ax2 = ax.twinx()
    ax2.semilogx(n, steps, "s", color="tab:green", alpha=0.5, label="steps")
    ax2.set_ylabel("accepted steps", color="tab:green")
    ax2.set_ylim(0, steps.max() * 1.3)
    lines = ax.get_legend_handles_labels()
    lines2 = ax2.get_legend_handles_labels()
    ax.legend(lines[0] + lines2[0], lines[1] + lines2[1], loc="upper left", fontsize=8)
    ax.set_title("uavland: wall time against n (2-core shared machine)")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.stem + ".tmp.png")
    fig.savefig(tmp)
    tmp.replace(out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
