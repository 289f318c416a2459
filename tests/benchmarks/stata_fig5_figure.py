"""Draw the paper's Fig. 5 from the saved random splits: histograms of the success rate and of the mean ending
distance error over the splits (the complete policy), with the random-destination level and the mean marked.

    python tests/benchmarks/stata_fig5_figure.py [--json notebooks/policy_results/stata_fig5.json]
        [-o docs/stata-fig5.png]

The PNG's ``Source`` text chunk names the JSON it was drawn from and that file's SHA-256, so
``results.py --check`` can tell a picture drawn from an older run (``results.py --render`` redraws it).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", type=Path, default=ROOT / "notebooks" / "policy_results" / "stata_fig5.json")
    ap.add_argument("-o", "--output", type=Path, default=ROOT / "docs" / "stata-fig5.png")
    args = ap.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    doc = json.loads(args.json.read_text())
    res = doc["result"]
    rs = res["random_splits"]
    per = rs["per_split"]
    rand = {r["config"]: r for r in res["rows"]}.get("random-destination")
    succ = np.array([p["success"] for p in per])
    err = np.array([p["mean_error_m"] for p in per])
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), dpi=110)
    for ax, x, label, base in (
        (axes[0], err, "mean ending distance error (m)", rand and rand["mean_error_m"]),
        (axes[1], succ, "success rate (% within 5 m of the goal region)", rand and rand["success"]),
    ):
        ax.hist(x, bins=15, color="#4878a8", edgecolor="white")
        ax.axvline(x.mean(), color="black", lw=1.5, label=f"mean {x.mean():.1f} (sd {x.std():.1f})")
        if base is not None:
            ax.axvline(base, color="#c44e52", lw=1.5, ls="--", label=f"random destination, start split {base:.1f}")
        ax.set_xlabel(label)
        ax.set_ylabel("splits")
        ax.legend(fontsize=8, frameon=False)
    fig.suptitle(
        f"Stata floor 8: {rs['n']} random splits ({rs['train']} train / {rs['test']} test directions), "
        f"complete policy, {rs['rounds']} DAgger rounds",
        fontsize=9,
    )
    fig.tight_layout()
    args.output.parent.mkdir(parents=True, exist_ok=True)
    digest = hashlib.sha256(args.json.read_bytes()).hexdigest()
    try:
        shown = args.json.resolve().relative_to(ROOT)
    except ValueError:
        shown = args.json
    fig.savefig(args.output, metadata={"Source": f"{shown} sha256:{digest}"})
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
