"""The helm's envelope: what the boat really makes on each course in the sea it is in, for the planner.

A planner that knows only the polar plans courses at speeds the boat does not make: in 0.5 m waves 20 m
long the helm holds only beam reaches within 10 deg RMS, and on a run the boat makes good less than half
its polar speed along the course it is given (docs/control.md, "The helm's envelope"). The envelope says,
by true wind angle, two things about each course: the fraction of the polar speed the boat makes good
along it (`made_good`), which the polar planner multiplies its speed curve by, and the RMS course error,
beyond NAV_HOLD_RMS of which the planner may leave the course out altogether (NAV_ENVELOPE = 2).

Two sources, combined per true-wind-angle bin:

- a **prior measured from the model** (`autopilot/data/reference_envelope.toml`, written by
  `python -m runner.envelope_tool`): the closed loop holding each course in seas of rising steepness,
  keyed by the boat's motion in that sea (`motion_rad_s`: the RMS of its roll and pitch rates, which the
  vehicle measures from its own attitude frames and which grows with the sea's steepness);
- **the vehicle's own frames**: while a commanded course has been steady for `STEADY_S`, the course error
  and the speed made good along it are accumulated in its bin (forgotten over `EVIDENCE_TAU_S`), and
  outweigh the prior once they hold more than `PRIOR_WEIGHT_S` of sailing.

Pure: `update_envelope` takes the previous state and one frame's values and returns the new state; the
vehicle's core calls it every frame and puts what it knows in each plan request. The planner (which, like
the polar, holds the prior) decides with `course_factors`.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import tomllib
from importlib import resources

import numpy as np

from sailcommon.angles import wrap_pi

__all__ = [
    "ENVELOPE_TWA_DEG",
    "EnvelopeError",
    "EnvelopeState",
    "HelmEnvelope",
    "SeaRow",
    "bin_of",
    "describe_bins",
    "format_envelope",
    "course_factors",
    "parse_envelope",
    "reference_envelope",
    "update_envelope",
]

ENVELOPE_TWA_DEG = (40.0, 60.0, 80.0, 100.0, 120.0, 140.0, 160.0, 180.0)
"""the bins' centres (true wind angle, either side); each covers 10 deg either side of its centre (the
first everything closer to the wind, the last everything to the dead run)"""
STEADY_S = 15.0
"""a commanded course counts as held (its error is evidence) once it has stayed within STEADY_RAD this long:
a turn's settling is not holding"""
STEADY_RAD = math.radians(10.0)
EVIDENCE_TAU_S = 600.0
"""the vehicle's own evidence is forgotten over this (the sea changes slowly)"""
PRIOR_WEIGHT_S = 30.0
"""the prior counts as this many seconds of sailing held"""
MOTION_TAU_S = 60.0
"""the boat's roll and pitch rates are averaged (as mean squares) over this: several wave periods"""
MOTION_MIN_S = 10.0
"""the motion is reported once this much held course is behind it (before, the whole polar is planned)"""
MAX_MADE_GOOD = 1.5
"""a made-good fraction above this is not a measurement (a surf, a gust): refused in files, clipped in evidence"""
MIN_SPEED_M_S = 0.2
"""below this the course through the water means little: no evidence"""
_REFERENCE_FILE = "reference_envelope.toml"


class EnvelopeError(ValueError):
    """An envelope file or table is malformed; the message says where and why."""


@dataclasses.dataclass(frozen=True, slots=True)
class SeaRow:
    """One measured sea: how the boat moves in it and how well it holds each course there."""

    name: str
    motion_rad_s: float
    """RMS of the roll and pitch rates (sqrt(mean(p^2 + q^2))) while holding courses in this sea"""
    rms_error_rad: tuple[float, ...]
    """RMS course error holding each ENVELOPE_TWA_DEG course"""
    made_good: tuple[float, ...]
    """the speed made good along each course, as a fraction of the polar's"""
    tack_loss_s: float
    """time a tack at the best VMG angle loses against sailing on (inf: the tack fails)"""
    gybe_loss_s: float


@dataclasses.dataclass(frozen=True, slots=True)
class HelmEnvelope:
    rows: tuple[SeaRow, ...]
    """by ascending motion"""
    tws_m_s: float
    """the true wind speed the prior was measured in"""

    def __post_init__(self) -> None:
        if not self.rows:
            raise EnvelopeError("an envelope needs at least one sea")
        motions = [row.motion_rad_s for row in self.rows]
        if any(not (math.isfinite(m) and m >= 0) for m in motions) or any(
            a >= b for a, b in itertools.pairwise(motions)
        ):
            raise EnvelopeError(f"the seas' motion must be finite, >= 0 and ascending, got {motions}")
        for row in self.rows:
            if len(row.rms_error_rad) != len(ENVELOPE_TWA_DEG):
                raise EnvelopeError(f"sea {row.name!r}: {len(ENVELOPE_TWA_DEG)} course errors needed")
            if any(not (math.isfinite(e) and e >= 0) for e in row.rms_error_rad):
                raise EnvelopeError(f"sea {row.name!r}: course errors must be finite and >= 0")
            if len(row.made_good) != len(ENVELOPE_TWA_DEG) or any(
                not (math.isfinite(f) and 0 <= f <= MAX_MADE_GOOD) for f in row.made_good
            ):
                raise EnvelopeError(
                    f"sea {row.name!r}: {len(ENVELOPE_TWA_DEG)} made-good fractions in [0, {MAX_MADE_GOOD:g}] needed"
                )
            if any(math.isnan(v) or v < 0 for v in (row.tack_loss_s, row.gybe_loss_s)):
                raise EnvelopeError(f"sea {row.name!r}: manoeuvre losses must be >= 0 (inf: it fails)")
        if not (math.isfinite(self.tws_m_s) and self.tws_m_s > 0):
            raise EnvelopeError(f"the wind speed must be finite and > 0, got {self.tws_m_s!r}")

    def prior(self, motion_rad_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(RMS course error rad, made-good fraction) by bin for a boat moving this much: linear between the
        two nearest measured seas (the calmest below them, the roughest above, and the roughest when the
        motion is not a number)."""
        motions = np.array([row.motion_rad_s for row in self.rows])
        motion = motion_rad_s if math.isfinite(motion_rad_s) else motions[-1]

        def along(table: np.ndarray) -> np.ndarray:
            return np.array([np.interp(motion, motions, table[:, j]) for j in range(table.shape[1])])

        return (
            along(np.array([row.rms_error_rad for row in self.rows])),
            along(np.array([row.made_good for row in self.rows])),
        )


@dataclasses.dataclass(frozen=True, slots=True)
class EnvelopeState:
    """What the vehicle has measured: its motion and, per bin, the course error it has held there. Both
    are taken only while a course is held (a launch, a tack or a gybe rolls the boat as no sea does)."""

    motion_weight_s: float = 0.0
    """seconds of held course behind the motion (forgotten over MOTION_TAU_S)"""
    motion_known: bool = False
    """MOTION_MIN_S of held course have been measured (the motion is reported from then on)"""
    motion_sq_s: float = 0.0
    """and the squared roll and pitch rates summed over them, (rad/s)^2 s"""
    time_s: float | None = None
    steady_ref_rad: float | None = None
    steady_since_s: float = 0.0
    weight_s: tuple[float, ...] = (0.0,) * len(ENVELOPE_TWA_DEG)
    """seconds of steady sailing in each bin (forgotten over EVIDENCE_TAU_S)"""
    error_sq_s: tuple[float, ...] = (0.0,) * len(ENVELOPE_TWA_DEG)
    """and the squared course error summed over them, rad^2 s"""
    made_good_m: tuple[float, ...] = (0.0,) * len(ENVELOPE_TWA_DEG)
    """and the speed made good along the course summed over them, m/s s"""

    @property
    def motion_rad_s(self) -> float:
        """RMS roll and pitch rate while holding a course; 0 (calm: the whole polar) until MOTION_MIN_S of it."""
        if not self.motion_known or self.motion_weight_s <= 0.0:
            return 0.0
        return math.sqrt(self.motion_sq_s / self.motion_weight_s)

    def evidence(self) -> tuple[tuple[float, float, float], ...]:
        """Per bin (seconds held, mean square course error rad^2, mean speed made good m/s): what a plan
        request carries."""
        return tuple(
            (w, e / w, m / w) if w > 0 else (0.0, 0.0, 0.0)
            for w, e, m in zip(self.weight_s, self.error_sq_s, self.made_good_m, strict=True)
        )


def bin_of(twa_rad: float) -> int:
    """The bin of a true wind angle (either side)."""
    twa = math.degrees(abs(wrap_pi(twa_rad)))
    return int(np.argmin([abs(twa - centre) for centre in ENVELOPE_TWA_DEG]))


def describe_bins(held: tuple[bool, ...]) -> str:
    """The held bins as true-wind-angle ranges a sailor reads: "70-110 deg", "30-170 deg", "none"."""
    ranges: list[list[float]] = []
    for j, centre in enumerate(ENVELOPE_TWA_DEG):
        if not held[j]:
            continue
        low, high = (0.0 if j == 0 else centre - 10.0), min(centre + 10.0, 180.0)
        if ranges and ranges[-1][1] == low:
            ranges[-1][1] = high
        else:
            ranges.append([low, high])
    return ", ".join(f"{low:g}-{high:g} deg" for low, high in ranges) if ranges else "none"


def update_envelope(
    state: EnvelopeState,
    *,
    t_s: float,
    roll_rate_rad_s: float,
    pitch_rate_rad_s: float,
    course_ref_rad: float | None,
    course_rad: float,
    wind_from_rad: float | None,
    velocity_xy_m_s: tuple[float, float],
) -> EnvelopeState:
    """One frame. course_rad: the course through the water (the mean heading plus the mean leeway: the
    wave's orbital velocity is not the helm's error); velocity_xy_m_s: the mean velocity over ground (ENU);
    wind_from_rad: where the true wind comes from (ENU; None: not known yet). A value that is not finite
    leaves what it feeds unchanged."""
    if not math.isfinite(t_s) or (state.time_s is not None and t_s < state.time_s):
        return state
    dt = 0.0 if state.time_s is None else min(t_s - state.time_s, MOTION_TAU_S)
    motion_weight, motion_sq = state.motion_weight_s, state.motion_sq_s
    weight, error_sq, made_good = state.weight_s, state.error_sq_s, state.made_good_m
    speed_m_s = math.hypot(*velocity_xy_m_s)
    if dt > 0.0:
        keep, keep_motion = math.exp(-dt / EVIDENCE_TAU_S), math.exp(-dt / MOTION_TAU_S)
        weight, error_sq = tuple(w * keep for w in weight), tuple(e * keep for e in error_sq)
        made_good = tuple(m * keep for m in made_good)
        motion_weight, motion_sq = motion_weight * keep_motion, motion_sq * keep_motion
    steady_ref, since = state.steady_ref_rad, state.steady_since_s
    if course_ref_rad is None or not math.isfinite(course_ref_rad):
        steady_ref = None
    elif steady_ref is None or abs(wrap_pi(course_ref_rad - steady_ref)) > STEADY_RAD:
        steady_ref, since = course_ref_rad, t_s
    elif t_s - since >= STEADY_S and dt > 0.0 and math.isfinite(speed_m_s) and speed_m_s >= MIN_SPEED_M_S:
        rates_sq = roll_rate_rad_s * roll_rate_rad_s + pitch_rate_rad_s * pitch_rate_rad_s  # (** raises on overflow)
        if math.isfinite(rates_sq):
            motion_weight, motion_sq = motion_weight + dt, motion_sq + dt * rates_sq
        if wind_from_rad is not None and math.isfinite(wind_from_rad) and math.isfinite(course_rad):
            index = bin_of(course_ref_rad - wind_from_rad)
            error = wrap_pi(course_ref_rad - course_rad)
            along = velocity_xy_m_s[0] * math.cos(course_ref_rad) + velocity_xy_m_s[1] * math.sin(course_ref_rad)
            weight = tuple(w + dt if j == index else w for j, w in enumerate(weight))
            error_sq = tuple(e + dt * error * error if j == index else e for j, e in enumerate(error_sq))
            made_good = tuple(m + dt * along if j == index else m for j, m in enumerate(made_good))
    return EnvelopeState(
        motion_weight_s=motion_weight,
        motion_known=state.motion_known or motion_weight >= MOTION_MIN_S,
        motion_sq_s=motion_sq,
        time_s=t_s,
        steady_ref_rad=steady_ref,
        steady_since_s=since,
        weight_s=weight,
        error_sq_s=error_sq,
        made_good_m=made_good,
    )


def course_factors(
    envelope: HelmEnvelope,
    *,
    motion_rad_s: float,
    evidence: tuple[tuple[float, float, float], ...],
    polar_speed_m_s: np.ndarray,
    limit_rad: float,
) -> tuple[np.ndarray, tuple[bool, ...]]:
    """(made-good fraction by bin, whether each bin's course is held within limit_rad RMS): the prior for
    this motion weighed against the vehicle's own evidence, PRIOR_WEIGHT_S against its seconds held.
    polar_speed_m_s: the polar's speed at each bin's centre in the wind of the plan (the vehicle's made-good
    speed over it is its own fraction). Evidence that is not finite counts as none."""
    prior_error, prior_made_good = envelope.prior(motion_rad_s)
    factors, held = [], []
    for j in range(len(ENVELOPE_TWA_DEG)):
        seconds, mean_sq, made_good_m_s = evidence[j] if j < len(evidence) else (0.0, 0.0, 0.0)
        speed = float(polar_speed_m_s[j])
        usable = all(math.isfinite(v) for v in (seconds, mean_sq, made_good_m_s)) and seconds > 0 and mean_sq >= 0
        seconds = seconds if usable else 0.0
        own = min(max(made_good_m_s / speed, 0.0), MAX_MADE_GOOD) if usable and speed > 0.05 else prior_made_good[j]
        error_sq = mean_sq if usable else 0.0
        total = PRIOR_WEIGHT_S + seconds
        factors.append((PRIOR_WEIGHT_S * prior_made_good[j] + seconds * own) / total)
        held.append(math.sqrt((PRIOR_WEIGHT_S * prior_error[j] ** 2 + seconds * error_sq) / total) <= limit_rad)
    return np.array(factors), tuple(held)


# -- the prior's file ------------------------------------------------------------------------------


def parse_envelope(text: str, *, source: str = "<envelope>") -> HelmEnvelope:
    """The TOML the envelope tool writes: `tws_m_s`, `twa_deg` (must be ENVELOPE_TWA_DEG) and one [[sea]]
    table per sea with name, motion_deg_s, rms_error_deg and made_good (per TWA), tack_loss_s and
    gybe_loss_s."""
    try:
        document = tomllib.loads(text)
        twa = tuple(float(v) for v in document["twa_deg"])
        if twa != ENVELOPE_TWA_DEG:
            raise EnvelopeError(f"twa_deg must be {list(ENVELOPE_TWA_DEG)}, got {list(twa)}")
        rows = tuple(
            SeaRow(
                name=str(sea["name"]),
                motion_rad_s=math.radians(float(sea["motion_deg_s"])),
                rms_error_rad=tuple(math.radians(float(v)) for v in sea["rms_error_deg"]),
                made_good=tuple(float(v) for v in sea["made_good"]),
                tack_loss_s=float(sea["tack_loss_s"]),
                gybe_loss_s=float(sea["gybe_loss_s"]),
            )
            for sea in document["sea"]
        )
        return HelmEnvelope(rows=rows, tws_m_s=float(document["tws_m_s"]))
    except tomllib.TOMLDecodeError as err:
        raise EnvelopeError(f"{source}: not TOML: {err}") from None
    except KeyError as err:
        raise EnvelopeError(f"{source}: missing {err}") from None
    except (TypeError, ValueError, OverflowError) as err:
        raise EnvelopeError(f"{source}: {err}") from None


def format_envelope(envelope: HelmEnvelope, *, header: str = "") -> str:
    """The envelope as the TOML parse_envelope reads (degrees at this boundary, as people read it)."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    lines += [f"tws_m_s = {envelope.tws_m_s:g}", f"twa_deg = [{', '.join(f'{v:g}' for v in ENVELOPE_TWA_DEG)}]"]
    for row in envelope.rows:
        errors = ", ".join(f"{math.degrees(v):.2f}" for v in row.rms_error_rad)
        lines += [
            "",
            "[[sea]]",
            f'name = "{row.name}"',
            f"motion_deg_s = {math.degrees(row.motion_rad_s):.3f}",
            f"rms_error_deg = [{errors}]",
            f"made_good = [{', '.join(f'{v:.3f}' for v in row.made_good)}]",
            f"tack_loss_s = {_toml_float(row.tack_loss_s)}",
            f"gybe_loss_s = {_toml_float(row.gybe_loss_s)}",
        ]
    return "\n".join(lines) + "\n"


def _toml_float(value: float) -> str:
    return "inf" if math.isinf(value) else f"{value:.2f}"


def reference_envelope() -> HelmEnvelope:
    """The reference boat's envelope, as measured on the model (docs/control.md, "The helm's envelope")."""
    text = resources.files("autopilot.data").joinpath(_REFERENCE_FILE).read_text(encoding="utf-8")
    return parse_envelope(text, source=f"autopilot/data/{_REFERENCE_FILE}")
