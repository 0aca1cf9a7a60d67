"""Transfers over a lossy link (tests/lossy_proxy.py): 30 % of the datagrams lost each way, some
duplicated, reordered and delayed. A 20-item mission and a 20-item fence upload and download, and
parameters set and listed, each in one attempt with the ground station's usual retries, at least 90 %
of the time (benchmarks/lossy_link.py runs more trials and prints the times)."""

import pytest
from lossy_proxy import TRIALS, run_lanes

pytestmark = pytest.mark.e2e  # starts sitl, autopilot or groundstation processes

LANES = 20
GROUPS = (("mission upload", "mission download", "parameters"), ("fence upload", "fence download"))
"""half the lanes move the mission and the parameters, half the fence: ten of each transfer in the time of
two or three (the transfers wait on retry timers; in one lane all five took about 55 s)"""


def test_at_30_percent_loss_each_way_transfers_succeed_in_one_attempt(tmp_path):
    results, counts = run_lanes(lanes=LANES, trials=1, loss=0.3, seed=20261217, folder=tmp_path, groups=GROUPS)
    assert 0.25 < counts["lost"] / (counts["lost"] + counts["passed"]) < 0.35  # the link is as lossy as said
    assert counts["duplicated"] and counts["reordered"]
    for kind in TRIALS:
        outcomes = results[kind]
        assert len(outcomes) == LANES // 2
        failures = [why for ok, _, why in outcomes if not ok]
        assert len(failures) <= len(outcomes) // 10, f"{kind}: {failures}"
