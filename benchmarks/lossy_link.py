"""Mission, fence and parameter transfers over a lossy link (tests/lossy_proxy.py): how often one
attempt, with the ground station's usual retries, succeeds, and how long it takes.

    python benchmarks/lossy_link.py [--loss 0.3] [--lanes 10] [--trials 5] [--seed 1]

LANES `autopilot` processes (no simulator needed for the protocols) each talk to a ground station here
through a proxy of their own that loses LOSS of the datagrams each way and duplicates, reorders and
delays some (5 %, 5 %, 0-30 ms). Each trial (TRIALS rounds per vehicle) is one attempt of: a 20-item
mission upload, its download, a 20-item fence upload, its download, a parameter set and the full
parameter list. Prints, per transfer: successes / trials and the median and worst time of the
successful ones.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from lossy_proxy import run_lanes


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--loss", type=float, default=0.3)
    parser.add_argument("--trials", type=int, default=5, help="rounds per vehicle")
    parser.add_argument("--lanes", type=int, default=10, help="vehicles side by side, each behind its own proxy")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    results, counts = run_lanes(
        lanes=args.lanes, trials=args.trials, loss=args.loss, seed=args.seed, folder=Path(tempfile.mkdtemp())
    )
    total = args.lanes * args.trials
    print(f"loss {args.loss:.0%} each way, {total} trials ({args.lanes} vehicles x {args.trials}), seed {args.seed}")
    print(f"proxy: {counts}")
    for kind, outcomes in results.items():
        times = [seconds for ok, seconds, _ in outcomes if ok]
        failures = sorted({why for ok, _, why in outcomes if not ok})
        spread = f"median {statistics.median(times):5.1f} s, worst {max(times):5.1f} s" if times else "-"
        print(
            f"  {kind:17s} {len(times):3d}/{len(outcomes)} in one attempt; {spread}"
            + (f"; {failures}" if failures else "")
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
