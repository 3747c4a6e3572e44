"""``steamlab-collect SWEEP_DIR``: the summary table and dataset of a multirun (steamlab.studies.collect)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from steamlab.studies.collect import SUMMARY, SWEEP_NC, CollectError, collect


def main(argv=None) -> int:
    """``steamlab-collect SWEEP_DIR``: exit 0 when something was collected, 2 when there was nothing."""
    ap = argparse.ArgumentParser(
        prog="steamlab-collect",
        description="Gather a steamlab multirun directory into SWEEP_DIR/summary.csv (one row per job: overrides, "
        "status, final metrics, timings) and SWEEP_DIR/sweep.nc (all diagnostics along 'run').",
    )
    ap.add_argument("sweep_dir", help="the multirun directory (hydra.sweep.dir)")
    a = ap.parse_args(argv)
    try:
        table, ds = collect(a.sweep_dir)
    except CollectError as exc:
        print(f"steamlab-collect: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    counts = table["status"].value_counts()
    parts = ", ".join(f"{n} {s}" for s, n in counts.items())
    print(f"steamlab-collect: {len(table)} jobs in {a.sweep_dir} ({parts})")
    for _, row in table[table["status"] != "completed"].iterrows():
        print(f"  job {row['job']}: {row['status']}: {row['error']}")
    out = Path(a.sweep_dir)
    print(f"  wrote {out / SUMMARY}")
    if (out / "report.md").exists():
        print(f"  wrote {out / 'report.md'}")
    if (out / "tuning.json").exists():
        import json

        t = json.loads((out / "tuning.json").read_text())
        best = f"best value {t['best_value']} at trial {t['best_trial']}: {t['best_params']}"
        print(f"  wrote {out / 'tuning.json'}: {best}")
        print(f"  wrote {out / 'tuning.md'} and {', '.join(t['pictures'])}")
    if ds.sizes.get("run", 0):
        print(f"  wrote {out / SWEEP_NC} ({ds.sizes['run']} runs, up to {ds.sizes.get('step', 0)} steps)")
    else:
        print(f"  no job has a diagnostics.nc: {SWEEP_NC} not written")
    return 0


if __name__ == "__main__":
    sys.exit(main())
