"""Figures of the results report from run summaries (one JSON row per episode,
written by the supervisor): learning curve (paper Fig. 5A/F), parameter
trajectories (Fig. 5B-E), distance per episode, and for slope runs the
posture terms against the slope (Fig. 6). Prints a markdown summary table."""

import argparse
import json
import statistics
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

THETA = ["θ1", "θ2", "θ3", "θ4", "θ5", "θ6", "θp1", "θp2", "θ9"]


def load(run: Path):
    rows = [json.loads(l) for l in (run / "summary.jsonl").read_text().splitlines() if l.strip()]
    if not rows:
        raise SystemExit(f"{run}/summary.jsonl has no episodes")
    return rows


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


def plot_slopes(runs, out: Path):
    """Posture terms of the last episode on each slope (Fig. 6A-B)."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, rows in runs:
        last = {}
        for r in rows:
            last[r["slope"]] = r
        slopes = sorted(last)
        if len(slopes) < 2:
            continue
        ax.plot(slopes, [last[s]["theta"][6] for s in slopes], "o-", label=f"{name} θp1 (knee)")
        ax.plot(slopes, [last[s]["theta"][7] for s in slopes], "s--", label=f"{name} θp2 (ankle)")
    if not ax.lines:
        plt.close(fig)
        return None
    ax.set_xlabel("slope, rad")
    ax.set_ylabel("posture term after the slope's last episode, rad")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / "slopes_posture.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("runs", type=Path, nargs="+")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    runs = [(run.name, load(run)) for run in args.runs]
    print("| run | episodes | updates | falls | AR first 10 → last 10 | distance first 10 → last 10 (m) | final θp1, θp2 | figure |")
    print("|---|---|---|---|---|---|---|---|")
    for name, rows in runs:
        path = plot_run(name, rows, args.out)
        ar = [r["ar"] for r in rows]
        d = [r["distance"] for r in rows]
        th = rows[-1]["theta"]
        print(
            f"| {name} | {len(rows)} | {sum(r['accepted'] for r in rows)} | {sum(r['fell'] for r in rows)} "
            f"| {statistics.fmean(ar[:10]):.3f} → {statistics.fmean(ar[-10:]):.3f} "
            f"| {statistics.fmean(d[:10]):.3f} → {statistics.fmean(d[-10:]):.3f} "
            f"| {th[6]:+.3f}, {th[7]:+.3f} | {path.name} |"
        )
    s = plot_slopes(runs, args.out)
    if s:
        print(f"\nslope figure: {s.name}")


if __name__ == "__main__":
    main()
