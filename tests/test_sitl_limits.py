"""The simulator never dies of its inputs: worlds the model cannot integrate are refused with the limit
named, and an integration failure mid-run stops the world cleanly with the reason."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from sitl.model import IntegrationError
from sitl.run_cli import build_parser, parse_shift, parse_waves, parse_wind, run_simulator
from sitl.server import SimConfig, Simulator


@pytest.mark.parametrize("waves", ["1@0:10", "2@0:20", "0.5@0:5", "3@0:100", "0.1@0:4"])
def test_waves_the_model_cannot_integrate_are_refused_with_the_limit(waves):
    with pytest.raises(argparse.ArgumentTypeError, match="the model integrates waves up to"):
        parse_waves(waves)


def test_the_papers_waves_and_calm_water_are_fine():
    assert parse_waves("0.5@45:20").amplitude_m == 0.5
    assert parse_waves("0@0:1").amplitude_m == 0.0  # no wave at all, whatever its length


@pytest.mark.parametrize("text", ["1e9@0", "21@0", "5@1e300", "inf@0"])
def test_winds_beyond_the_models_range_are_refused(text):
    with pytest.raises(argparse.ArgumentTypeError):
        parse_wind(text)


def test_shifts_and_gusts_have_limits_too(capsys):
    with pytest.raises(argparse.ArgumentTypeError, match="0-20 m/s"):
        parse_shift("60@1e9@0:0")
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--gusts", "50"])
    assert "gust intensity must be 0-5 m/s" in capsys.readouterr().err


def test_an_integration_failure_mid_run_stops_the_world_with_the_reason(monkeypatch, capsys):
    simulator = Simulator(SimConfig(port=0, lockstep=True))
    simulator._frame_normals = np.zeros(32)

    def fail(_normals):
        raise IntegrationError("step size underflow")

    monkeypatch.setattr(simulator, "_advance", fail)
    simulator._step_world()
    simulator.close()
    assert simulator._stop and "could not integrate at t=0.0 s: step size underflow" in (simulator.failure or "")


def test_the_command_exits_3_with_the_reason(monkeypatch, capsys):
    def fail(self, _normals):
        raise IntegrationError("step size underflow")

    monkeypatch.setattr(Simulator, "_advance", fail)
    assert run_simulator(["--port", "0", "--duration", "1"]) == 3
    assert "sitl: stopped: the model could not integrate" in capsys.readouterr().err


def test_a_truth_log_into_a_missing_folder_is_named(capsys, tmp_path):
    assert run_simulator(["--port", "0", "--truth-log", str(tmp_path / "no" / "truth.csv")]) == 2
    assert "cannot write the truth log" in capsys.readouterr().err


def test_the_world_answers_the_first_autopilot_not_whoever_sends_last():
    """A second process sending as the autopilot's system is ignored while the first one lives."""
    import socket

    from sailcommon.mavlink_setup import new_link, pack
    from sailcommon.simlink import ActuatorCommand, encode_actuators

    simulator = Simulator(SimConfig(port=0, lockstep=True))
    sockets = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2)]
    try:
        for sock in sockets:
            sock.bind(("127.0.0.1", 0))
            link = new_link(system_id=1, component_id=1)
            command = ActuatorCommand(time_usec=0, rudder_norm=0.5, sail_norm=0.5, lockstep=True)
            sock.sendto(pack(link, encode_actuators(link, command)), simulator.address)
            simulator._receive_until(simulator._clock() + 0.5, until_answer=False)
        assert simulator._peer == sockets[0].getsockname()
        assert simulator.counters.foreign == 1
    finally:
        for sock in sockets:
            sock.close()
        simulator.close()


def test_a_negative_value_reaches_its_parser_and_is_named(capsys):
    with pytest.raises(SystemExit):
        run_simulator(["--port", "0", "--waves", "-1@0"])
    err = capsys.readouterr().err
    assert "expected one argument" not in err and "amplitude_m must be a finite number >= 0" in err
