"""Measure the helm's envelope on the model and write it as the autopilot's prior.

    python -m runner.envelope_tool [--out autopilot/data/reference_envelope.toml]

For each sea of ENVELOPE_SEAS (0.5 m waves of falling length, travelling with the wind, and calm water)
the closed loop (runner.helm_trials.hold_course: the model, the autopilot's heading controller and sail
law) holds each ENVELOPE_TWA_DEG course for 150 s; the RMS course error over the last 60 s is that
course's entry. The boat's motion in the sea, the key the vehicle looks it up by, is the RMS of its roll
and pitch rates over the trials (after the first 30 s), the statistic the vehicle measures from its own
attitude frames (autopilot.envelope.update_envelope). The tack and gybe losses are measured in the same
sea (runner.optimal_route.manoeuvre_loss at the polar's best VMG angles). About 10 s.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from autopilot.envelope import ENVELOPE_TWA_DEG, HelmEnvelope, SeaRow, format_envelope
from autopilot.polar import reference_polar
from runner.helm_trials import Sea, hold_course
from runner.optimal_route import best_vmg_angles_rad, manoeuvre_loss
from sailcommon import state as S
from sitl.model import BoatModel

__all__ = ["ENVELOPE_SEAS", "measure_envelope", "main"]

ENVELOPE_SEAS = (
    Sea("calm", 0.0, 100.0),
    Sea("0.5 m x 100 m", 0.5, 100.0),
    Sea("0.5 m x 50 m", 0.5, 50.0),
    Sea("0.5 m x 33 m", 0.5, 33.0),
    Sea("0.5 m x 20 m", 0.5, 20.0),
)
TWS_M_S = 5.0
RMS_WINDOW_S = 60.0
"""hold_course's window for the RMS error: the made-good speed is averaged over the same"""
MOTION_FROM_S = 30.0
"""the motion is averaged from this far into each trial (the start's transient is not the sea's)"""


def measure_row(model: BoatModel, sea: Sea, *, tws_m_s: float = TWS_M_S) -> SeaRow:
    polar = reference_polar()
    errors, made_good, rates_sq = [], [], []
    for twa_deg in ENVELOPE_TWA_DEG:
        result = hold_course(model, twa_deg=twa_deg, sea=sea, tws_m_s=tws_m_s)
        states, t_s = result.trajectory.states, result.trajectory.t_s
        later = t_s >= MOTION_FROM_S
        rates_sq.append(states[later, S.ROLL_RATE] ** 2 + states[later, S.PITCH_RATE] ** 2)
        errors.append(math.radians(result.rms_course_error_deg))
        # The course held is 0 (East): the speed made good along it is the mean East velocity over the
        # same window as the error, against the polar's speed for the course.
        window = t_s >= t_s[-1] - RMS_WINDOW_S
        yaw, surge, sway = states[window, S.YAW], states[window, S.SURGE], states[window, S.SWAY]
        east = float(np.mean(surge * np.cos(yaw) - sway * np.sin(yaw)))
        made_good.append(
            min(max(east / polar.boat_speed_m_s(twa_rad=math.radians(twa_deg), tws_m_s=tws_m_s), 0.0), 1.5)
        )
    up_rad, down_rad = best_vmg_angles_rad(polar, tws_m_s)
    tack_s, _, _ = manoeuvre_loss(tws_m_s, up_rad, polar=polar, sea=sea)
    gybe_s, _, _ = manoeuvre_loss(tws_m_s, down_rad, polar=polar, sea=sea)
    return SeaRow(
        name=sea.name,
        motion_rad_s=float(math.sqrt(np.mean(np.concatenate(rates_sq)))),
        rms_error_rad=tuple(errors),
        made_good=tuple(made_good),
        tack_loss_s=max(tack_s, 0.0),
        gybe_loss_s=max(gybe_s, 0.0),
    )


def measure_envelope(seas: tuple[Sea, ...] = ENVELOPE_SEAS, *, tws_m_s: float = TWS_M_S) -> HelmEnvelope:
    model = BoatModel()
    rows = sorted((measure_row(model, sea, tws_m_s=tws_m_s) for sea in seas), key=lambda row: row.motion_rad_s)
    return HelmEnvelope(rows=tuple(rows), tws_m_s=tws_m_s)


def table(envelope: HelmEnvelope, limit_deg: float = 10.0) -> str:
    """The envelope as markdown (docs/control.md quotes it): per TWA the RMS course error (bold past the
    limit) / the made-good fraction of the polar speed."""
    head = (
        "| sea | motion, deg/s | " + " | ".join(f"{v:g}" for v in ENVELOPE_TWA_DEG) + " | tack loss, s | gybe loss, s |"
    )
    lines = [head, "|---" * (len(ENVELOPE_TWA_DEG) + 4) + "|"]
    for row in envelope.rows:
        cells = []
        for error, fraction in zip(row.rms_error_rad, row.made_good, strict=True):
            degrees = math.degrees(error)
            cells.append((f"**{degrees:.1f}**" if degrees > limit_deg else f"{degrees:.1f}") + f" / {fraction:.2f}")
        lines.append(
            f"| {row.name} | {math.degrees(row.motion_rad_s):.2f} | "
            + " | ".join(cells)
            + f" | {row.tack_loss_s:.1f} | {row.gybe_loss_s:.1f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m runner.envelope_tool", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, help="write the envelope here (TOML); else only print its table")
    args = parser.parse_args(argv)
    envelope = measure_envelope()
    print(f"# helm envelope, {TWS_M_S:g} m/s true wind, waves travelling with the wind")
    print("# per true wind angle: RMS course error, deg (bold: beyond NAV_HOLD_RMS's default 10 deg) / speed made")
    print("# good along the course, as a fraction of the polar's")
    print(table(envelope))
    if args.out is not None:
        header = (
            "The reference boat's helm envelope, measured on the model: python -m runner.envelope_tool --out FILE\n"
            "RMS course error (deg) and speed made good along the course (fraction of the polar's) holding each\n"
            "true wind angle for 150 s (last 60 s) with the autopilot's helm,\n"
            f"{TWS_M_S:g} m/s true wind, 0.5 m waves travelling with the wind; motion: RMS roll and pitch rate (deg/s)."
        )
        try:
            args.out.write_text(format_envelope(envelope, header=header), encoding="utf-8")
        except OSError as err:
            print(f"envelope_tool: cannot write {args.out}: {err.strerror or err}", file=sys.stderr)
            return 2
        print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
