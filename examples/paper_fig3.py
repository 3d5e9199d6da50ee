"""The paper's Fig. 3a from Python, on a reduced study.

Runs a reduced form of the paper's study (docs/model.md §8) with ``bdem.study`` (resumable:
run it again after Ctrl-C and it goes on) and draws with matplotlib

* (a) Fig. 3a as the paper has it (src/study/studies/paper.toml ``fig3a``, drawn by
  ``bdem study run`` as ``figures/fig3a.png`` from the same runs): stress-strain curves at
  mu = 0.1, k_t = k_r, d_crit varied; a thin line per realization, the thick mean of the
  realizations (interpolated on a common strain grid up to the smallest final strain
  among them), a dot at the mean peak (mean eps at peak, mean sigma_c);
* (b) the strength read from those curves against d_crit, sigma_c (mean and the
  realizations' spread) at each level of k_t / k_r and mu of the reduced study.

The reduced study: 300 particles (the paper has 4000), 2 realizations, d_crit in
{0.01, 0.03, 0.05, 0.07} R_max, k_t / k_r in {0.5, 1}, mu in {0.1, 0.3}: 32 runs, 5.5
minutes on 2 cores (measured on 2026-12-23, `--threads 2`). Needs bdem (``pip install ./python``) and matplotlib (the example's
own dependency: ``pip install matplotlib``)::

    python examples/paper_fig3.py                       # -> out/paper_fig3/fig3a.png
    python examples/paper_fig3.py --particles 1000 --realizations 5 --out out/fig3-1000
"""

import argparse
import json
from pathlib import Path

import numpy as np

import bdem


def curve(run_dir: Path):
    """(eps_yy, sigma_yy in MPa) of a stored run, the stress the study analyses
    (summary.json's ``stress_source``: the contacts' average stress or the top wall's)."""
    c = bdem.read_table((run_dir / "stress_strain.csv").read_text())
    source = json.loads((run_dir / "summary.json").read_text()).get("stress_source", "contacts")
    sigma = c["sigma_yy_wall_pa"] if source == "wall" else c["sigma_yy_contacts_pa"]
    return c["eps_yy"], sigma / 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/paper_fig3", help="study folder (default %(default)s)")
    ap.add_argument("--particles", type=int, default=300, help="particles per sample (default %(default)s)")
    ap.add_argument("--realizations", type=int, default=2, help="realizations (default %(default)s)")
    ap.add_argument("--threads", type=int, default=None, help="CPU threads (default: all cores)")
    ap.add_argument("--backend", default="auto", help="auto, cpu or cuda (default %(default)s)")
    a = ap.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(a.out)
    done = bdem.study(
        "paper",
        out,
        particles=a.particles,
        realizations=a.realizations,
        subset={"k_t": [0.5, 1.0], "mu": [0.1, 0.3]},
        threads=a.threads,
        backend=a.backend,
    )
    print(f"{done['complete']} of {done['runs']} runs complete in {out} ({done['wall_s']:.1f} s this call)")
    t = bdem.study_results(out)
    d_crit, k_t, mu = t["d_crit"], t["k_t"], t["mu"]
    sigma_c = t["sigma_c_pa"] / 1e6
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.8))
    # (a) Fig. 3a: mu = 0.1, k_t = k_r, d_crit varied.
    for k, d in enumerate(np.unique(d_crit)):
        sel = (d_crit == d) & np.isclose(k_t, 1.0) & np.isclose(mu, 0.1)
        if not sel.any():
            continue
        color = colors[k % len(colors)]
        curves = [curve(out / "runs" / run) for run in t["run_id"][sel]]
        for eps, s in curves:
            ax.plot(eps, s, color=color, lw=0.7, alpha=0.45)
        end = min(eps[-1] for eps, _ in curves)
        grid = np.linspace(0.0, end, 400)
        mean = np.mean([np.interp(grid, eps, s) for eps, s in curves], axis=0)
        ax.plot(grid, mean, color=color, lw=2.5, label=f"d_crit = {d:g} R_max (mean of {len(curves)})")
        ax.plot(t["eps_at_peak"][sel].mean(), sigma_c[sel].mean(), "o", color=color, ms=7)
    ax.set_xlabel("eps_yy")
    ax.set_ylabel("sigma_yy (MPa)")
    ax.set_xlim(0, 0.1)
    ax.set_title(f"(a) Fig. 3a: mu = 0.1, k_t = k_r, {a.particles} particles")
    ax.legend(fontsize=8)

    # (b) sigma_c against d_crit for each level of k_t / k_r and mu.
    levels = sorted({(kt, m) for kt, m in zip(k_t, mu)})
    for k, (kt, m) in enumerate(levels):
        sel = np.isclose(k_t, kt) & np.isclose(mu, m)
        xs = np.unique(d_crit[sel])
        means = np.array([sigma_c[sel & (d_crit == x)].mean() for x in xs])
        spread = np.array([sigma_c[sel & (d_crit == x)].std() for x in xs])
        color = colors[k % len(colors)]
        bx.errorbar(xs, means, yerr=spread, color=color, marker="o", capsize=3, label=f"k_t/k_r = {kt:g}, mu = {m:g}")
        bx.plot(d_crit[sel], sigma_c[sel], ".", color=color, alpha=0.5)
    bx.set_xlabel("d_crit / R_max")
    bx.set_ylabel("sigma_c (MPa)")
    bx.set_title("(b) sigma_c against d_crit (mean, spread of the realizations)")
    bx.legend(fontsize=8)

    fig.tight_layout()
    png = out / "fig3a.png"
    fig.savefig(png, dpi=130)
    print(f"-> {png} (the study's own drawing: {out / 'figures' / 'fig3a.png'})")


if __name__ == "__main__":
    main()
