"""Transfers over a lossy link (tests/lossy_proxy.py): 30 % of the datagrams lost each way, some
duplicated, reordered and delayed. A 20-item mission and a 20-item fence upload and download, and
parameters set and listed, each in one attempt with the ground station's usual retries, at least 90 %
of the time (benchmarks/lossy_link.py runs more trials and prints the times)."""

import pytest
from lossy_proxy import TRIALS, run_lanes

pytestmark = pytest.mark.e2e  # starts sitl, autopilot or groundstation processes

LANES = 10


def test_at_30_percent_loss_each_way_transfers_succeed_in_one_attempt(tmp_path):
    results, counts = run_lanes(lanes=LANES, trials=1, loss=0.3, seed=20261217, folder=tmp_path)
    assert 0.25 < counts["lost"] / (counts["lost"] + counts["passed"]) < 0.35  # the link is as lossy as said
    assert counts["duplicated"] and counts["reordered"]
    for kind in TRIALS:
        outcomes = results[kind]
        assert len(outcomes) == LANES
        failures = [why for ok, _, why in outcomes if not ok]
        assert len(failures) <= LANES // 10, f"{kind}: {failures}"
