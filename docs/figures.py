"""Figures of the results report from run summaries (one JSON row per episode,
written by the supervisor): learning curve (paper Fig. 5A/F), parameter
trajectories (Fig. 5B-E), distance per episode, and for slope runs the
posture terms against the slope (Fig. 6A-B), stability against distance of the
learned gaits (Fig. 7A) and the paper's Table 1. Prints markdown tables."""

import argparse
import gzip
import json
import statistics
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

THETA = ["θ1", "θ2", "θ3", "θ4", "θ5", "θ6", "θp1", "θp2", "θ9"]


def load(run: Path):
    """A run directory's summary.jsonl, or a summary file (.jsonl or .jsonl.gz)."""
    path = run / "summary.jsonl" if run.is_dir() else run
    text = gzip.decompress(path.read_bytes()).decode() if path.suffix == ".gz" else path.read_text()
    rows = [json.loads(l) for l in text.splitlines() if l.strip()]
    if not rows:
        raise SystemExit(f"{path} has no episodes")
    return rows


def run_name(run: Path):
    return run.name if run.is_dir() else run.name.split(".")[0]


def block_means(xs, n=10):
    return [statistics.fmean(xs[i : i + n]) for i in range(0, len(xs), n)]


def plot_run(name, rows, out: Path):
    ep = [r["episode"] for r in rows]
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(9, 10), sharex=True)
    a1.plot(ep, [r["ar"] for r in rows], ".", label="AR (episode)", alpha=0.6)
    gar = [r["gar"] if r["gar"] == r["gar"] else None for r in rows]
    a1.plot(ep, gar, "-", label="GAR (before the episode)")
    acc = [r for r in rows if r["accepted"]]
    a1.plot([r["episode"] for r in acc], [r["ar"] for r in acc], "o", mfc="none", label="accepted (θ updated)")
    a1.set_ylabel("average reward per step")
    a1.legend(loc="lower right")
    a1.set_title(f"{name}: learning curve ({len(acc)} updates in {len(rows)} episodes)")
    a2.plot(ep, [r["distance"] for r in rows], ".-", label="distance (m)")
    fell = [r for r in rows if r["fell"]]
    a2.plot([r["episode"] for r in fell], [r["distance"] for r in fell], "rx", label="fell")
    a2.set_ylabel("distance along the slope, m")
    a2.legend(loc="lower right")
    for i in range(8):
        a3.plot(ep, [r["theta"][i] - rows[0]["theta"][i] for r in rows], label=THETA[i])
    a3.set_ylabel("θ − θ after episode 0")
    a3.set_xlabel("episode")
    a3.legend(ncol=4, fontsize=8)
    fig.tight_layout()
    path = out / f"{name}_learning.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def is_slope_run(rows):
    return len({r["slope"] for r in rows}) > 1


def plot_flat(runs, out: Path):
    """AR and falls per 10-episode block of every single-slope run (Fig. 5A)."""
    flat = [(name, rows) for name, rows in runs if not is_slope_run(rows)]
    if len(flat) < 2:
        return None
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for name, rows in flat:
        ar = block_means([r["ar"] for r in rows])
        x = [10 * i + 5 for i in range(len(ar))]
        a1.plot(x, ar, ".-", label=name, alpha=0.8)
        a2.plot(x, [sum(r["fell"] for r in rows[i : i + 10]) for i in range(0, len(rows), 10)], ".-", alpha=0.8)
    a1.set_ylabel("AR, mean of 10 episodes")
    a1.legend(ncol=5, fontsize=7)
    a1.set_title(f"{len(flat)} runs on one slope: learning curves")
    a2.set_ylabel("falls in 10 episodes")
    a2.set_xlabel("episode")
    fig.tight_layout()
    path = out / "flat_runs.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def gaits(runs, last=10):
    """The learned gait of every (slope run, slope): θ after the slope's last
    episode, and AR, stability, distance and falls over its last `last` episodes."""
    out = []
    for name, rows in runs:
        if not is_slope_run(rows):
            continue
        by_slope = {}
        for r in rows:
            by_slope.setdefault(r["slope"], []).append(r)
        for slope, rs in by_slope.items():
            tail = rs[-last:]
            out.append(
                {
                    "run": name,
                    "slope": slope,
                    "episodes": len(rs),
                    "theta": rs[-1]["theta"],
                    "ar": statistics.fmean(r["ar"] for r in tail),
                    "stability": statistics.fmean(r.get("stability", 0.0) for r in tail),
                    "distance": statistics.fmean(r["distance"] for r in tail),
                    "falls": sum(r["fell"] for r in tail),
                    "converged": rs[-1]["converged"],
                }
            )
    return out


def plot_slopes(gs, out: Path):
    """Posture terms and θ1 of the learned gaits against the slope (Fig. 6A-B),
    and stability against distance (Fig. 7A)."""
    if not gs:
        return []
    slopes = sorted({g["slope"] for g in gs})
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for i, (label, style) in {6: ("θp1 (knee posture)", "o-"), 7: ("θp2 (ankle posture)", "s-"), 0: ("θ1", "^-")}.items():
        mean = [statistics.fmean(g["theta"][i] for g in gs if g["slope"] == s) for s in slopes]
        ax.plot(slopes, mean, style, label=f"{label}, mean of runs")
        ax.plot([g["slope"] for g in gs], [g["theta"][i] for g in gs], ".", color=ax.lines[-1].get_color(), alpha=0.4)
    ax.set_xlabel("slope, rad (positive = uphill)")
    ax.set_ylabel("weight after the slope's last episode")
    ax.axhline(0, color="grey", lw=0.5)
    ax.legend(fontsize=8)
    fig.tight_layout()
    p1 = out / "slopes_posture.png"
    fig.savefig(p1, dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for sign, marker, label in [(1, "^", "uphill"), (-1, "v", "downhill")]:
        g = [g for g in gs if g["slope"] * sign > 0]
        sc = ax.scatter([x["distance"] for x in g], [x["stability"] for x in g], c=[abs(x["slope"]) for x in g],
                        marker=marker, cmap="viridis", vmin=0, vmax=max(abs(s) for s in slopes), label=label)
    fig.colorbar(sc, label="|slope|, rad")
    ax.set_xlabel("distance per episode, m (mean of the slope's last 10)")
    ax.set_ylabel("mean stability per step")
    ax.legend(fontsize=8)
    fig.tight_layout()
    p2 = out / "slopes_stability_distance.png"
    fig.savefig(p2, dpi=110)
    plt.close(fig)
    return [p1, p2]


def slope_tables(gs):
    """Per-slope means of the learned gaits, and the paper's Table 1 bands."""
    print("\n| slope | gaits | episodes each | AR | stability | distance m | falls in last 10 | θ1 | θp1 | θp2 | converged |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for s in sorted({g["slope"] for g in gs}):
        g = [g for g in gs if g["slope"] == s]
        m = lambda f: statistics.fmean(f(x) for x in g)
        print(
            f"| {s:+.2f} | {len(g)} | {m(lambda x: x['episodes']):.0f} | {m(lambda x: x['ar']):.3f} "
            f"| {m(lambda x: x['stability']):.3f} | {m(lambda x: x['distance']):+.3f} | {m(lambda x: x['falls']):.1f} "
            f"| {m(lambda x: x['theta'][0]):+.4f} | {m(lambda x: x['theta'][6]):+.4f} | {m(lambda x: x['theta'][7]):+.4f} "
            f"| {sum(x['converged'] for x in g)} |"
        )
    print("\n| AR of the learned gait | upslope | downslope |")
    print("|---|---|---|")
    up = [g["ar"] for g in gs if g["slope"] > 0]
    dn = [g["ar"] for g in gs if g["slope"] < 0]
    for label, lo, hi in [("< 4.3", -1e9, 4.3), ("4.3–4.4", 4.3, 4.4), ("> 4.4", 4.4, 1e9)]:
        print(f"| {label} | {sum(lo <= a < hi for a in up)} | {sum(lo <= a < hi for a in dn)} |")
    for label, xs in [("up", up), ("down", dn)]:
        if xs:
            q = statistics.quantiles(xs, n=4) if len(xs) > 1 else [xs[0]] * 3
            print(f"\n{label}: {len(xs)} gaits, AR quartiles {q[0]:.3f} / {q[1]:.3f} / {q[2]:.3f}, range {min(xs):.3f}–{max(xs):.3f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--no-per-run", action="store_true", help="skip the figure of every run")
    ap.add_argument("--tables-only", action="store_true", help="print the tables, write no figure")
    ap.add_argument("runs", type=Path, nargs="+", help="run directories or summary files (.jsonl, .jsonl.gz)")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    runs = [(run_name(run), load(run)) for run in args.runs]
    print("| run | episodes | updates | falls | AR first 10 → last 10 | distance first 10 → last 10 (m) | final θp1, θp2 | figure |")
    print("|---|---|---|---|---|---|---|---|")
    for name, rows in runs:
        path = None if args.no_per_run or args.tables_only else plot_run(name, rows, args.out)
        ar = [r["ar"] for r in rows]
        d = [r["distance"] for r in rows]
        th = rows[-1]["theta"]
        print(
            f"| {name} | {len(rows)} | {sum(r['accepted'] for r in rows)} | {sum(r['fell'] for r in rows)} "
            f"| {statistics.fmean(ar[:10]):.3f} → {statistics.fmean(ar[-10:]):.3f} "
            f"| {statistics.fmean(d[:10]):.3f} → {statistics.fmean(d[-10:]):.3f} "
            f"| {th[6]:+.3f}, {th[7]:+.3f} | {path.name if path else ''} |"
        )
    f = None if args.tables_only else plot_flat(runs, args.out)
    if f:
        print(f"\nlearning curves of the single-slope runs: {f.name}")
    gs = gaits(runs)
    if gs:
        slope_tables(gs)
        if not args.tables_only:
            print("\nslope figures: " + ", ".join(p.name for p in plot_slopes(gs, args.out)))


if __name__ == "__main__":
    main()
