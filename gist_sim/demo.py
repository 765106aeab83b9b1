"""The virtual CyberGlove demonstrator: bottle-cap unscrewing trials with ground truth.

No public glove recording of cap unscrewing exists, so this module plays the participant of
the paper's experiment (Sec. 5, Fig. 4-5): per trial the hand rests, reaches and pre-shapes
(wider for larger caps), grasps, turns the cap about 90 degrees anticlockwise in one or two
strokes that follow the paper's common twist gist (thumb 7, first 5, middle 2, ring 1; the
little finger idle or drifting along with the ring finger), releases, relaxes and rests.

Two stages, each with its own random stream so that a sensor sweep re-senses the same motion:

1. `plan_trial` draws the intended joint motion: a rest posture plus a sum of minimum-jerk
   primitives (Flash & Hogan 1985, the usual model of human reaching and grasping), one
   primitive per finger per movement, with trial-to-trial variation of timing, amplitude and
   stroke count. It also draws the timing of the disturbances (tremor phases, contact spikes,
   short unnecessary movements), whose amplitudes belong to the sensor model.
2. `sense` turns the motion into the 22-channel CyberGlove stream of 8-bit raw counts
   (flexion positive) through `SensorModel`: Shadow's per-sensor calibration, noise, tremor,
   contact spikes, the glove's slower internal update (over-polling) and its step hysteresis.

The ground truth is the meta motion (1-9) that the *intended* motion has on every frame, found
with the extractor's own sign conventions (issue 2, Sec. 3) on the noise-free channel values
through the default `CYBERGLOVE_MAP`: it is what the gist should be, not what a method finds.

**Variants** (`VARIANTS`, `generate_trial(..., variant=)`): twists whose gist is not the
paper's, drawn with the same random streams as the paper twist up to the twist: the middle and
ring fingers held still through it (`still_middle_ring`: thumb 7, first 5, middle, ring and
little idle), the first finger held still (`still_first`) and the reversed, tightening turn
(`tighten`: every twist joint moves the other way, so each motion is mirrored: thumb 1, first
3, middle 8, ring 7). `thumb_only` holds every finger but the thumb still: the transfer's
control for a gist whose twisting fingers never moved (not in the committed variant set).

**Rest flicker and read noise, calibrated on still stretches of real gloves** (numbers from
the files in `shared/glove-real`, by the measurements `tests/test_demo.py` repeats where the
folder exists; 0-based frames):

- DB-KS (CyberGlove, rad, 62.5 Hz): every sensor's values lie on a lattice of q = 0.014-0.018
  rad (thumb abduction 0.005; `channel_quantum`) and change by >= 4 q (63-74% of the changes
  exactly 4 q). On the annotated trial's final rest (frames 233-282, 0.77 s) a mapped channel
  changes 0-2.6 times/s, every change one reported step (4-5 q), each channel on at most 3
  levels. In the calibration session (111 s), 38-47% of the 1 s windows are still (every
  channel of the finger within one step) and their channels change 0-0.2 times/s. Whole
  grasp trials have 5.1-9.9% non-zero frame differences (the calibration session 2.7%).
- Manus Metagloves (deg, 60 Hz, no lattice): in the stillest quarter of 16-frame windows the
  values wander by sd 0.003-0.1 deg (median 0.03), i.e. <= 0.4 counts at the CyberGlove's
  0.4-4.4 counts/deg: read noise far below the 4-count hysteresis step.

So the model keeps the read noise `noise_counts` 0.5 (the upper end of the Manus figure; it
shows only where it carries the reading across the hysteresis) and adds **rest flicker**
(`SensorModel.flicker_per_s`, `flicker_counts`): a still channel toggles between its level
and the level one reported step (4 counts, as DB-KS's rest changes are single 4-5 q steps;
a 1-count toggle would put steps of 1 into a histogram where DB-KS has 1-6% of steps of
1-3 q) away, at a seeded Poisson-like rate. Matched: `FLICKER_PER_S` = 2.6 changes/s, the
highest rate measured at rest, which takes the demonstrator at 62.5 Hz from 4.9-6.6%
non-zero differences (20 trials, no flicker) to 6.8-8.8%, inside DB-KS's 5.1-9.9%, with
4-count steps the mode (81%, DB-KS 63-74%). The calibration session's 0.2/s is the quiet end.
Flicker is off by default, so the shipped demonstrations are unchanged; `DEMO_SETS` names
the committed sets with it (`demos_flicker`, `demos_variants`).
"""

from __future__ import annotations

import json
import re
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from gist_sim import gist, glove, validate
from gist_sim.errors import GistSimError
from gist_sim.gist import kinetic_motions  # re-exported: the demonstrator's truth uses it (evaluate too)
from gist_sim.glove import CYBERGLOVE_CHANNELS, CYBERGLOVE_MAP, FINGERS, GloveRecording
from gist_sim.paths import DATA_DIR

DEMOS_DIR = DATA_DIR / "demos"

#: Cap diameters in mm (issue 3's CapSpec table: caps 1-4).
CAP_DIAMETERS_MM: dict[int, float] = {1: 30.0, 2: 40.0, 3: 55.0, 4: 70.0}

#: Seed of the shipped demonstrations (`scripts/make_demos.py`).
DEMO_SEED = 2024

#: Phases of a trial, in order; every frame belongs to exactly one.
PHASES: tuple[str, ...] = ("rest", "reach", "grasp", "twist", "release", "relax", "rest_end")

#: The paper's common twist gist (Sec. 5, Fig. 5).
TWIST_GIST: dict[str, int] = {"thumb": 7, "first": 5, "middle": 2, "ring": 1}

IDLE = 9

#: Rest flicker of the noisier demonstrator (`SensorModel.flicker_per_s`, changes per second of a
#: still channel): the highest rate measured on the DB-KS annotated trial's final rest, which
#: also brings the frame-difference statistics into DB-KS's range (module docstring).
FLICKER_PER_S = 2.6

#: The default variant: the paper's unscrewing twist (`TWIST_GIST`).
PAPER = "paper"


@dataclass(frozen=True)
class TwistVariant:
    """A twist whose gist differs from the paper's: `still` fingers held through it, and
    `direction` 1 (unscrew, anticlockwise) or -1 (tighten: every twist joint moves the other way)."""

    name: str
    still: tuple[str, ...] = ()
    direction: int = 1


#: Twist variants by name; `PAPER` is the shipped demonstrations' twist.
VARIANTS: dict[str, TwistVariant] = {
    v.name: v
    for v in (
        TwistVariant(PAPER),
        TwistVariant("still_middle_ring", still=("middle", "ring")),
        TwistVariant("still_first", still=("first",)),
        TwistVariant("tighten", direction=-1),
        TwistVariant("thumb_only", still=("first", "middle", "ring", "little")),
    )
}

#: Joint angles of the hand model (degrees, Shadow's calibrated frame). Finger abduction is
#: absolute, from the palm's midline, positive towards the thumb; the glove only sees the
#: spreads between neighbours (see `_SENSOR_OF_JOINTS`).
JOINTS: tuple[str, ...] = (
    "thumb_rotation", "thumb_mcp", "thumb_ip", "thumb_abduction",
    "index_mcp", "index_pip", "index_dip", "index_abduction",
    "middle_mcp", "middle_pip", "middle_dip", "middle_abduction",
    "ring_mcp", "ring_pip", "ring_dip", "ring_abduction",
    "little_mcp", "little_pip", "little_dip", "little_abduction",
    "palm_arch", "wrist_pitch", "wrist_yaw",
)  # fmt: skip

#: Joints moved by one primitive: the five fingers and the wrist/palm.
JOINT_GROUPS: dict[str, tuple[int, ...]] = {
    "thumb": (0, 1, 2, 3),
    "first": (4, 5, 6, 7),
    "middle": (8, 9, 10, 11),
    "ring": (12, 13, 14, 15),
    "little": (16, 17, 18, 19),
    "wrist": (20, 21, 22),
}

_J = {name: i for i, name in enumerate(JOINTS)}


def _sensor_of_joints() -> np.ndarray:
    """(22, 23) matrix: sensor angle (deg) = M @ joint angles (deg), in CyberGlove stream order.

    Flexion sensors read their joint. The abduction sensors measure the angle *between*
    neighbouring fingers (paper Sec. 4 and 6; CyberGlove manual), so for example the
    little-ring sensor moves with both ring and little abduction.
    """
    m = np.zeros((len(CYBERGLOVE_CHANNELS), len(JOINTS)))
    spreads = {
        "middle_index_abduction": ("index_abduction", "middle_abduction"),
        "ring_middle_abduction": ("middle_abduction", "ring_abduction"),
        "little_ring_abduction": ("ring_abduction", "little_abduction"),
    }
    for k, channel in enumerate(CYBERGLOVE_CHANNELS):
        if channel in spreads:
            outer, inner = spreads[channel]
            m[k, _J[outer]], m[k, _J[inner]] = 1.0, -1.0
        else:
            m[k, _J[channel]] = 1.0
    return m


_SENSOR_OF_JOINTS = _sensor_of_joints()

#: Shadow's CyberGlove calibration (`sr_cyberglove_config/calibrations/cyberglove.cal`): per
#: sensor two points (raw count = raw fraction x 255, calibrated degrees), stream order. The
#: abduction sensors fall as the spread grows and the thumb-abduction sensor falls as the
#: thumb moves away from the index: raw counts rise as the hand closes (flexion positive).
SHADOW_CALIBRATION: tuple[tuple[float, float, float, float], ...] = (
    (85.3, -60.0, 177.7, 60.0),  # thumb rotation
    (79.3, -30.0, 187.7, 30.0),  # thumb MCP
    (117.5, 0.0, 231.9, 90.0),  # thumb IP
    (201.8, 0.0, 89.4, 50.0),  # thumb abduction
    (109.4, 0.0, 166.7, 90.0),  # index MCP
    (46.2, 0.0, 166.7, 90.0),  # index PIP
    (47.2, 0.0, 119.5, 90.0),  # index DIP
    (106.4, 0.0, 160.6, 90.0),  # middle MCP
    (68.3, 0.0, 150.6, 90.0),  # middle PIP
    (0.0, 0.0, 82.3, 90.0),  # middle DIP
    (119.5, 0.0, 99.4, 50.0),  # middle-index abduction
    (82.3, 0.0, 145.6, 90.0),  # ring MCP
    (61.2, 0.0, 157.6, 90.0),  # ring PIP
    (45.2, 0.0, 99.4, 90.0),  # ring DIP
    (155.6, 0.0, 72.3, 50.0),  # ring-middle abduction
    (90.4, 0.0, 150.6, 90.0),  # little MCP
    (39.2, 0.0, 153.6, 90.0),  # little PIP
    (81.3, 0.0, 147.6, 90.0),  # little DIP
    (131.5, 0.0, 53.2, 50.0),  # little-ring abduction
    (90.9, 0.0, 165.6, 40.0),  # palm arch
    (39.2, -30.0, 158.6, 40.0),  # wrist pitch
    (60.2, 10.0, 235.9, -30.0),  # wrist yaw
)


def calibration_gain_offset() -> tuple[np.ndarray, np.ndarray]:
    """Per-sensor gain (counts per degree) and offset (counts at 0 deg) of `SHADOW_CALIBRATION`."""
    table = np.array(SHADOW_CALIBRATION)
    gain = (table[:, 2] - table[:, 0]) / (table[:, 3] - table[:, 1])
    offset = table[:, 0] - gain * table[:, 1]
    return gain, offset


@dataclass(frozen=True)
class SensorModel:
    """How the virtual CyberGlove measures the hand, with the source of every number.

    - `rate_hz` 100: frames per second sampled by the host (Shadow's CyberGlove driver samples
      at 100 Hz; the CyberGlove III sends up to 100-120 records/s).
    - `update_hz` 60: the glove's own update rate, slower than the host polls, so repeated
      frames fill the gaps. Measured: the CyberGlove III recording in
      `glove-real/cyberglove3_yifeidu` has 896 distinct updates in 14.25 s (63 Hz) under ~700 Hz
      polling; the DB-KS CyberGlove streams run at 62.5 Hz.
    - `hysteresis_counts` 4: a channel reports a new value only once the reading has moved at
      least this many counts from the value last reported. Measured on the DB-KS CyberGlove
      recordings: 63-74% of all non-zero frame-to-frame changes are exactly 4 quantisation
      steps, 15-25% are 5 and steps of 1-3 are rare (1-6%); the CyberGlove III file shows the
      same floor (mode 4, then 5, 6). The mechanism (a firmware filter) is inferred; the
      numbers are measured (`sensor_statistics`).
    - `noise_counts` 0.5: Gaussian read noise (std, counts) before rounding; the CyberGlove
      III resolution is "< 1 degree" and one count is 0.4-2.5 degrees here, so the noise is
      below one count.
    - `wander_counts` 1.7: slow wander of every reading (std, counts; low-pass, 0.5 s time
      constant): sensor drift and postural micro-motion. Calibrated on the still sections of
      the annotated DB-KS trial (ball held, final rest), which still change in back-and-forth
      steps of 4: at 62.5 Hz, 5.6-7.2% of their frames change some channel of the first,
      middle or ring finger (thumb 13.6%, little 9.6%); this value gives 5-7% on the
      synthetic still frames at 62.5 Hz.
    - `tremor_deg` 0.3: amplitude of physiological tremor, an 8-12 Hz joint oscillation of
      well under a degree in healthy hands (an order-of-magnitude literature figure, not a
      measurement here); it stays below the glove's resolution unless swept up.
    - `spike_deg` 6: scale of the transient on the distal sensors when a fingertip first
      touches the cap (paper Sec. 4: "the value may be abnormal"); an assumption of the
      order of the glove's 3-degree repeatability, amplitude drawn in 0.5-1.5 x this.
    - `unnecessary_deg` 5: scale of the short out-and-back movements (0-2 per trial,
      0.12-0.25 s) that the paper lists as a nuisance; an assumption.
    - `flicker_per_s` 0 (off): rest flicker, the changes per second of a channel whose intended
      value is still: the reported value toggles between its level and the level
      `flicker_counts` away (4: one reported step), a two-state Markov chain per channel (sign
      drawn per channel) that switches with probability `flicker_per_s / update_hz` at each
      update while the channel is still and holds its state while it moves. Off for the
      shipped demonstrations; `FLICKER_PER_S` is the calibrated value (module docstring).
    Raw counts are 8-bit (0-255) through Shadow's per-sensor calibration (`SHADOW_CALIBRATION`).
    """

    rate_hz: float = 100.0
    update_hz: float = 60.0
    hysteresis_counts: int = 4
    noise_counts: float = 0.5
    wander_counts: float = 1.7
    tremor_deg: float = 0.3
    spike_deg: float = 6.0
    unnecessary_deg: float = 5.0
    flicker_per_s: float = 0.0
    flicker_counts: int = 4

    def __post_init__(self) -> None:
        """Rates in `glove.RATE_RANGE_HZ`, hysteresis and flicker amplitude whole counts of the
        8-bit range, the flicker at most one toggle per update, the rest >= 0."""
        validate.number(self.rate_hz, "rate_hz", *glove.RATE_RANGE_HZ, unit="Hz")
        validate.number(self.update_hz, "update_hz", *glove.RATE_RANGE_HZ, unit="Hz")
        validate.whole(self.hysteresis_counts, "hysteresis_counts", 0, 255)
        validate.whole(self.flicker_counts, "flicker_counts", 1, 255)
        validate.number(self.flicker_per_s, "flicker_per_s", 0.0, self.update_hz, unit="1/s")
        for name in ("noise_counts", "wander_counts", "tremor_deg", "spike_deg", "unnecessary_deg"):
            validate.number(getattr(self, name), name, 0.0, MAX_SENSOR_SCALE)

    def to_json(self) -> dict:
        """Every field; the flicker fields only when flicker is on (so the shipped truth files,
        written before flicker existed, stay byte for byte the same)."""
        fields = asdict(self)
        if self.flicker_per_s == 0:
            del fields["flicker_per_s"], fields["flicker_counts"]
        return fields


#: Largest noise, wander, tremor, spike or nuisance scale of a `SensorModel` (counts or deg).
MAX_SENSOR_SCALE = 1000.0

DEFAULT_SENSOR = SensorModel()


# ---------------------------------------------------------------------------------------------
# The intended motion


def minimum_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk position profile 10t^3 - 15t^4 + 6t^5 on [0, 1], clamped outside."""
    t = np.clip(tau, 0.0, 1.0)
    return t**3 * (10.0 - 15.0 * t + 6.0 * t * t)


@dataclass(frozen=True)
class Primitive:
    """One minimum-jerk change of posture: `delta` (deg per joint) from `start_s` over `duration_s`."""

    start_s: float
    duration_s: float
    delta: np.ndarray

    def displacement(self, t: np.ndarray) -> np.ndarray:
        """(len(t), joints) displacement at times `t`."""
        return minimum_jerk((t - self.start_s) / self.duration_s)[:, None] * self.delta[None, :]

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s


@dataclass(frozen=True)
class Disturbances:
    """Timing of the nuisances the paper names (Sec. 4); `SensorModel` sets their amplitudes.

    `tremor` rows: (finger group index, frequency Hz, phase, modulation phase) with per-joint
    weights in `tremor_weights`; `spikes`: (time s, joint index, relative amplitude, decay s);
    `movements`: out-and-back primitives with unit amplitude (scaled by `unnecessary_deg`).
    """

    tremor: np.ndarray
    tremor_weights: np.ndarray
    spikes: np.ndarray
    movements: tuple[Primitive, ...]


@dataclass(frozen=True)
class TrialPlan:
    """The intended motion of one trial and its phase boundaries (seconds)."""

    cap_diameter_mm: float
    duration_s: float
    rest_posture: np.ndarray
    primitives: tuple[Primitive, ...]
    phase_starts_s: tuple[float, ...]
    n_strokes: int
    little_drifts: bool
    disturbances: Disturbances

    def joints(self, t: np.ndarray) -> np.ndarray:
        """Intended joint angles (deg), (len(t), joints): rest plus every primitive."""
        q = np.broadcast_to(self.rest_posture, (len(t), len(JOINTS))).copy()
        for p in self.primitives:
            q += p.displacement(t)
        return q


def _posture(values: dict[str, float]) -> np.ndarray:
    q = np.zeros(len(JOINTS))
    for name, value in values.items():
        q[_J[name]] = value
    return q


def rest_posture() -> np.ndarray:
    """The relaxed hand (deg): fingers slightly flexed, more so towards the little finger."""
    return _posture(
        {
            "thumb_rotation": 0, "thumb_mcp": 5, "thumb_ip": 15, "thumb_abduction": 25,
            "index_mcp": 20, "index_pip": 25, "index_dip": 15, "index_abduction": 6,
            "middle_mcp": 22, "middle_pip": 28, "middle_dip": 15, "middle_abduction": 0,
            "ring_mcp": 25, "ring_pip": 30, "ring_dip": 15, "ring_abduction": -5,
            "little_mcp": 28, "little_pip": 32, "little_dip": 15, "little_abduction": -12,
            "palm_arch": 10, "wrist_pitch": 5, "wrist_yaw": 0,
        }
    )  # fmt: skip


def preshape_posture(size: float) -> np.ndarray:
    """The hand opened during the reach; `size` 0 (30 mm cap) .. 1 (70 mm) opens it wider.

    Humans open the hand beyond the object during the reach and then close on it (maximum
    grip aperture scales with object size; the annotated DB-KS trial marks the same
    "reach-overopen-closing"), and the wrist extends a little while approaching.
    """
    s = size
    return _posture(
        {
            "thumb_rotation": 15 + 10 * s, "thumb_mcp": -8, "thumb_ip": 5,
            "thumb_abduction": 40 + 15 * s,
            "index_mcp": 5 - 5 * s, "index_pip": 8 - 4 * s, "index_dip": 5 - 2 * s,
            "index_abduction": 10 + 6 * s,
            "middle_mcp": 5 - 5 * s, "middle_pip": 8 - 4 * s, "middle_dip": 5 - 2 * s,
            "middle_abduction": 0,
            "ring_mcp": 7 - 5 * s, "ring_pip": 10 - 4 * s, "ring_dip": 5 - 2 * s,
            "ring_abduction": -9 - 5 * s,
            "little_mcp": 10 - 5 * s, "little_pip": 12 - 4 * s, "little_dip": 6 - 2 * s,
            "little_abduction": -20 - 8 * s,
            "palm_arch": 15, "wrist_pitch": 15, "wrist_yaw": -5,
        }
    )  # fmt: skip


def grasp_posture(size: float) -> np.ndarray:
    """Fingertips on the rim: smaller caps close the hand further; the little finger curls free."""
    s = size
    return _posture(
        {
            "thumb_rotation": 30 + 5 * s, "thumb_mcp": 15 - 5 * s, "thumb_ip": 20 - 5 * s,
            "thumb_abduction": 28 + 12 * s,
            "index_mcp": 40 - 12 * s, "index_pip": 45 - 15 * s, "index_dip": 25 - 8 * s,
            "index_abduction": 6 + 5 * s,
            "middle_mcp": 42 - 12 * s, "middle_pip": 50 - 10 * s, "middle_dip": 28 - 6 * s,
            "middle_abduction": 0,
            "ring_mcp": 42 - 12 * s, "ring_pip": 50 - 10 * s, "ring_dip": 28 - 6 * s,
            "ring_abduction": -6 - 5 * s,
            "little_mcp": 50 - 10 * s, "little_pip": 55 - 10 * s, "little_dip": 30 - 5 * s,
            "little_abduction": -14 - 8 * s,
            "palm_arch": 20, "wrist_pitch": 10, "wrist_yaw": 0,
        }
    )  # fmt: skip


def twist_delta(amplitude: float) -> np.ndarray:
    """Joint change (deg) of a whole ~90 degree anticlockwise turn, scaled by `amplitude`.

    The thumb flexes and abducts while rotating out (7), the first finger curls (5), the
    middle and ring fingers extend while sliding along the rim (2 and 1; the middle finger
    moves towards the index, widening its gap to the ring finger). Size: a 90 degree turn
    moves each fingertip along an arc of pi/4 x diameter (43 mm on the 55 mm cap); with an
    effective lever of about 45 mm (the proximal phalanx, Shadow/human 45 mm) that takes
    about 55 degrees of summed joint flexion per finger at `amplitude` 1 (= diameter / 55 mm).
    """
    a = amplitude
    return _posture(
        {
            "thumb_rotation": -10 * a, "thumb_mcp": 20 * a, "thumb_ip": 12 * a,
            "thumb_abduction": 14 * a,
            "index_mcp": 15 * a, "index_pip": 25 * a, "index_dip": 15 * a,
            "middle_mcp": 8 * a, "middle_pip": -22 * a, "middle_dip": -12 * a,
            "middle_abduction": 6 * a,
            "ring_mcp": 8 * a, "ring_pip": -22 * a, "ring_dip": -12 * a,
        }
    )  # fmt: skip


def _group_delta(delta: np.ndarray, group: str) -> np.ndarray:
    out = np.zeros_like(delta)
    idx = list(JOINT_GROUPS[group])
    out[idx] = delta[idx]
    return out


class _Timeline:
    """Builds the per-finger primitives of successive movements, tracking the posture reached."""

    def __init__(self, rng: np.random.Generator, posture: np.ndarray):
        self.rng = rng
        self.posture = posture.copy()
        self.primitives: list[Primitive] = []

    def move_to(
        self, target: np.ndarray, start_s: float, duration_s: float, stagger_s: float
    ) -> dict[str, float]:
        """Every group moves to `target` with its own start jitter and +-10% duration.

        Returns when each group arrives.
        """
        arrivals = {}
        delta = target - self.posture
        for group in JOINT_GROUPS:
            part = _group_delta(delta, group)
            if not np.any(part):
                continue
            start = start_s + self.rng.uniform(0.0, stagger_s)
            duration = duration_s * self.rng.uniform(0.9, 1.1)
            self.primitives.append(Primitive(start, duration, part))
            arrivals[group] = start + duration
        self.posture = target.copy()
        return arrivals


def plan_trial(cap_diameter_mm: float, rng: np.random.Generator, variant: str = PAPER) -> TrialPlan:
    """Draw one trial's intended motion and disturbance timing for a cap of this diameter.

    `variant` (a `VARIANTS` name) holds fingers still through the twist or reverses it; the
    draws before the twist are the same for every variant.

    Timing (seconds, uniform ranges): rest 0.5-1.0; reach 0.5-0.8 (x1-1.2 for larger caps)
    then 0.15-0.4 transport pause; grasp 0.35-0.6 then 0.2-0.5 hold; twist: one stroke, or
    two (probability 0.4) separated by a 0.25-0.6 s pause, the whole 90 degrees taking
    0.6-1.2 s x (0.9 + 0.3 size), within the 0.5-1.5 s of a human 90 degree stroke; each
    finger starts within +-50 ms of the stroke and lasts +-10%; release after a 0.15-0.4 s
    hold, 0.35-0.6; relax after 0.1-0.3, 0.5-0.9; rest 0.5-1.0. Amplitude: diameter / 55 mm
    x 0.85-1.15. The little finger drifts with the ring finger (20-40% of its motion) in
    half of the trials.
    """
    size = float(np.clip((cap_diameter_mm - 30.0) / 40.0, 0.0, 1.25))
    u = rng.uniform
    rest = rest_posture()
    line = _Timeline(rng, rest)
    phase_starts = [0.0]

    reach_start = u(0.5, 1.0)
    phase_starts.append(reach_start)
    reach = line.move_to(preshape_posture(size), reach_start, u(0.5, 0.8) * (1 + 0.2 * size), 0.08)
    reach_end = max(reach.values())

    grasp_start = reach_end + u(0.15, 0.4)
    phase_starts.append(grasp_start)
    contact_s = line.move_to(grasp_posture(size), grasp_start, u(0.35, 0.6), 0.06)
    closing = max(contact_s.values())

    amplitude = cap_diameter_mm / 55.0 * u(0.85, 1.15)
    n_strokes = 2 if u() < 0.4 else 1
    weights = [1.0] if n_strokes == 1 else [w := u(0.4, 0.6), 1.0 - w]
    full_turn_s = u(0.6, 1.2) * (0.9 + 0.3 * size)
    little_drifts = bool(u() < 0.5)
    drift = u(0.2, 0.4)
    stroke_start = closing + u(0.2, 0.5)
    twist_start, twist_end = np.inf, 0.0
    twist = VARIANTS[variant]
    for k, w in enumerate(weights):
        delta = twist.direction * twist_delta(amplitude * w)
        for finger in twist.still:
            delta[list(JOINT_GROUPS[finger])] = 0.0
        if little_drifts:
            for joint in ("mcp", "pip", "dip"):
                delta[_J[f"little_{joint}"]] = drift * delta[_J[f"ring_{joint}"]]
        duration = full_turn_s * max(w, 0.5) ** 0.5
        for group in FINGERS:
            part = _group_delta(delta, group)
            if not np.any(part):
                continue
            start = stroke_start + u(-0.05, 0.05)
            length = duration * u(0.9, 1.1)
            line.primitives.append(Primitive(start, length, part))
            twist_start, twist_end = min(twist_start, start), max(twist_end, start + length)
        line.posture = line.posture + delta
        if k + 1 < n_strokes:
            stroke_start = twist_end + u(0.25, 0.6)
    phase_starts.append(twist_start)
    phase_starts.append(twist_end)

    release = line.move_to(preshape_posture(size), twist_end + u(0.15, 0.4), u(0.35, 0.6), 0.08)
    relax_start = max(release.values()) + u(0.1, 0.3)
    phase_starts.append(relax_start)
    relax_end = max(line.move_to(rest, relax_start, u(0.5, 0.9), 0.08).values())
    phase_starts.append(relax_end)
    duration = relax_end + u(0.5, 1.0)

    disturbances = _draw_disturbances(rng, contact_s, phase_starts, duration)
    return TrialPlan(
        cap_diameter_mm=float(cap_diameter_mm),
        duration_s=float(duration),
        rest_posture=rest,
        primitives=tuple(line.primitives),
        phase_starts_s=tuple(float(t) for t in phase_starts),
        n_strokes=n_strokes,
        little_drifts=little_drifts,
        disturbances=disturbances,
    )


def _draw_disturbances(
    rng: np.random.Generator,
    contact_s: dict[str, float],
    phase_starts: Sequence[float],
    duration_s: float,
) -> Disturbances:
    """Tremor per finger (8-12 Hz), a spike per contacting fingertip, 0-2 short movements."""
    groups = list(JOINT_GROUPS)
    tremor = np.array(
        [[g, rng.uniform(8.0, 12.0), rng.uniform(0, 2 * np.pi), rng.uniform(0, 2 * np.pi)]
         for g in range(len(FINGERS))]
    )  # fmt: skip
    tremor_weights = rng.uniform(0.5, 1.0, size=len(JOINTS))
    distal = {"thumb": ("thumb_ip",), "first": ("index_pip", "index_dip"),
              "middle": ("middle_pip", "middle_dip"), "ring": ("ring_pip", "ring_dip")}  # fmt: skip
    spikes = np.array(
        [[contact_s[finger], _J[joint], rng.uniform(0.5, 1.5), rng.uniform(0.02, 0.05)]
         for finger in TWIST_GIST for joint in distal[finger]]
    )  # fmt: skip
    movements: list[Primitive] = []
    holds = [(0.0, phase_starts[1]), (phase_starts[2], phase_starts[3]), (phase_starts[6], duration_s)]
    for _ in range(int(rng.integers(0, 3))):
        lo, hi = holds[int(rng.integers(len(holds)))]
        finger = groups[int(rng.integers(len(FINGERS)))]
        half = rng.uniform(0.06, 0.125)
        start = rng.uniform(lo, max(lo, hi - 2 * half))
        out = np.zeros(len(JOINTS))
        out[list(JOINT_GROUPS[finger])[:2]] = rng.choice([-1.0, 1.0]) * rng.uniform(0.6, 1.0, 2)
        movements += [Primitive(start, half, out), Primitive(start + half, half, -out)]
    return Disturbances(tremor, tremor_weights, spikes, tuple(movements))


# ---------------------------------------------------------------------------------------------
# The glove


def _disturbance_angles(plan: TrialPlan, model: SensorModel, t: np.ndarray) -> np.ndarray:
    """Joint-angle disturbances (deg) at times `t`: tremor, contact spikes, short movements."""
    d = plan.disturbances
    q = np.zeros((len(t), len(JOINTS)))
    for group, freq, phase, mod_phase in d.tremor:
        envelope = 0.7 + 0.3 * np.sin(2 * np.pi * 0.3 * t + mod_phase)
        wave = model.tremor_deg * envelope * np.sin(2 * np.pi * freq * t + phase)
        idx = list(JOINT_GROUPS[FINGERS[int(group)]])
        q[:, idx] += wave[:, None] * d.tremor_weights[idx]
    for onset, joint, amplitude, decay in d.spikes:
        after = t >= onset
        q[after, int(joint)] += model.spike_deg * amplitude * np.exp(-(t[after] - onset) / decay)
    for p in d.movements:
        q += model.unnecessary_deg * p.displacement(t)
    return q


def counts_of_joints(q: np.ndarray) -> np.ndarray:
    """Unrounded raw counts (N, 22) of joint angles (N, 23) through Shadow's calibration."""
    gain, offset = calibration_gain_offset()
    return offset + (q @ _SENSOR_OF_JOINTS.T) * gain


def sense(plan: TrialPlan, model: SensorModel, rng: np.random.Generator) -> np.ndarray:
    """The raw 8-bit stream (frames, 22) the glove reports for `plan`, sampled at `model.rate_hz`.

    The glove reads its sensors `update_hz` times a second (noise added, rounded, clipped to
    0-255, then the hysteresis); the host samples the latest update, repeating frames.
    The random draws do not depend on the model's amplitudes, so a sweep re-senses the same
    noise pattern at another scale.
    """
    n_frames = int(np.floor(plan.duration_s * model.rate_hz)) + 1
    frame_t = np.arange(n_frames) / model.rate_hz
    first_update = rng.uniform(0.0, 1.0 / model.update_hz)
    n_updates = int(np.floor((frame_t[-1] - first_update) * model.update_hz)) + 2
    update_t = first_update - 1.0 / model.update_hz + np.arange(n_updates) / model.update_hz
    noise = rng.standard_normal((n_updates, len(CYBERGLOVE_CHANNELS)))
    wander = _low_pass_noise(rng, n_updates, model.update_hz, time_constant_s=0.5)
    q = plan.joints(update_t) + _disturbance_angles(plan, model, update_t)
    counts = counts_of_joints(q) + model.noise_counts * noise + model.wander_counts * wander
    reading = np.clip(np.round(counts), 0, 255)
    reported = _hysteresis(reading, model.hysteresis_counts)
    if model.flicker_per_s > 0:
        intended = counts_of_joints(plan.joints(update_t))
        still = np.concatenate([np.zeros((1, intended.shape[1]), bool), np.diff(intended, axis=0) == 0])
        reported = np.clip(reported + _flicker(rng, still, model), 0, 255)
    latest = np.floor((frame_t - update_t[0]) * model.update_hz + 1e-9).astype(int)
    return reported[np.clip(latest, 0, n_updates - 1)]


def _flicker(rng: np.random.Generator, still: np.ndarray, model: SensorModel) -> np.ndarray:
    """(updates, 22) rest-flicker offsets (counts): per channel a two-state chain between 0 and
    +-`flicker_counts` that switches with probability `flicker_per_s / update_hz` at each still
    update (`still` (updates, 22) bool) and holds otherwise."""
    switch = still & (rng.random(still.shape) < model.flicker_per_s / model.update_hz)
    sign = rng.choice(np.array([-1.0, 1.0]), size=still.shape[1])
    return (np.cumsum(switch, axis=0) % 2) * sign * model.flicker_counts


def _low_pass_noise(rng: np.random.Generator, n: int, rate_hz: float, time_constant_s: float) -> np.ndarray:
    """(n, 22) first-order low-pass Gaussian noise with unit stationary std."""
    alpha = np.exp(-1.0 / (rate_hz * time_constant_s))
    white = rng.standard_normal((n, len(CYBERGLOVE_CHANNELS)))
    out = np.empty_like(white)
    out[0] = white[0]
    scale = np.sqrt(1.0 - alpha * alpha)
    for m in range(1, n):
        out[m] = alpha * out[m - 1] + scale * white[m]
    return out


def _hysteresis(reading: np.ndarray, threshold: int) -> np.ndarray:
    """Report a channel's reading only when it moved >= `threshold` counts from the last report."""
    out = np.empty_like(reading)
    current = reading[0].copy()
    for m, row in enumerate(reading):
        moved = np.abs(row - current) >= threshold
        current[moved] = row[moved]
        out[m] = current
    return out


# ---------------------------------------------------------------------------------------------
# Ground truth


def classify_velocities(v: np.ndarray) -> np.ndarray:
    """Meta motion 1-9 of every node from its (N, 4) v1..v4 differences, by signs alone.

    The extractor's own per-node conditions (`gist.kinetic_intensities`, Eq. 1 and Fig. 3:
    open/close from v2, or v1 where v2 = 0; the (v3, v4) quadrant with inclusive bounds, the
    smaller motion winning a tie) and its idle test (all four zero). A node that moves but
    neither opens nor closes has no kinetic label of its own: 0 is returned there.
    """
    diffs = np.asarray(v, dtype=np.float64).T
    labels = gist.kinetic_labels(gist.kinetic_intensities(diffs, gist.GistParams().eps))
    return np.where(gist.idle_indicator(diffs, 0.0), IDLE, labels).astype(np.int64)


def truth_labels(intended: np.ndarray) -> np.ndarray:
    """Per-frame ground truth of one finger from its intended (N, 4) v1..v4 values.

    Node i = frame i with v_i = x_i - x_{i-1}; frame 0 takes the label of frame 1. Frames
    that move without opening or closing take the label of the nearest frame of the same
    movement that does; a movement with none is idle.
    """
    node = classify_velocities(np.diff(intended, axis=0))
    labels = np.concatenate([node[:1], node])
    moving = labels != IDLE
    starts = np.flatnonzero(np.diff(np.concatenate([[0], moving.astype(int)])) == 1)
    ends = np.flatnonzero(np.diff(np.concatenate([moving.astype(int), [0]])) == -1) + 1
    for a, b in zip(starts, ends, strict=True):
        run = labels[a:b]
        known = np.flatnonzero(run != 0)
        if len(known) == 0:
            run[:] = IDLE
            continue
        nearest = known[np.argmin(np.abs(np.arange(b - a)[:, None] - known[None, :]), axis=1)]
        run[:] = run[nearest]
    return labels


def segments_of(labels: np.ndarray) -> list[tuple[int, int, int]]:
    """Maximal runs of one label as (label, start, end) with half-open frame ranges."""
    labels = np.asarray(labels)
    if len(labels) == 0:
        return []
    cuts = np.flatnonzero(np.diff(labels)) + 1
    starts = np.concatenate([[0], cuts])
    ends = np.concatenate([cuts, [len(labels)]])
    return [(int(labels[a]), int(a), int(b)) for a, b in zip(starts, ends, strict=True)]


@dataclass(frozen=True)
class GroundTruth:
    """What a trial should be labelled: per finger the intended meta motion of every frame, and
    the phases as (name, start, end) frame ranges covering the recording."""

    labels: dict[str, np.ndarray]
    phases: tuple[tuple[str, int, int], ...]
    rate_hz: float
    cap: int | None
    trial: int | None
    cap_diameter_mm: float
    seed: int | None
    n_strokes: int
    little_drifts: bool
    sensor_model: SensorModel = field(default_factory=SensorModel)
    variant: str = PAPER

    @property
    def n_frames(self) -> int:
        return int(len(next(iter(self.labels.values()))))

    def segments(self, finger: str) -> list[tuple[int, int, int]]:
        return segments_of(self.labels[finger])

    def phase_range(self, name: str) -> tuple[int, int]:
        """The half-open frame range of phase `name` (e.g. "twist": what the transfer executes)."""
        for phase, start, end in self.phases:
            if phase == name:
                return start, end
        raise GistSimError(f"no phase {name!r}; the phases are {', '.join(PHASES)}")

    def phase_of_frames(self) -> np.ndarray:
        """The phase name of every frame."""
        names = np.empty(self.n_frames, dtype=object)
        for phase, start, end in self.phases:
            names[start:end] = phase
        return names

    def twist_motions(self, finger: str) -> list[int]:
        """The demonstrated twist of `finger`: its truth's kinetic motions in the twist phase
        (equal neighbours merged; empty for a finger held still)."""
        start, end = self.phase_range("twist")
        return kinetic_motions(self.labels[finger][start:end])

    def to_json(self) -> dict:
        """The `.truth.json` document; `variant` only for a twist other than the paper's."""
        variant = {} if self.variant == PAPER else {"variant": self.variant}
        return {
            "format": "gist-sim-demo-truth",
            "version": 1,
            "cap": self.cap,
            "trial": self.trial,
            "cap_diameter_mm": self.cap_diameter_mm,
            "rate_hz": self.rate_hz,
            "seed": self.seed,
            "n_frames": self.n_frames,
            "n_strokes": self.n_strokes,
            "little_drifts": self.little_drifts,
            **variant,
            "sensor_model": self.sensor_model.to_json(),
            "phases": [list(p) for p in self.phases],
            "fingers": {f: [list(s) for s in self.segments(f)] for f in FINGERS},
        }

    @classmethod
    def from_json(cls, data: dict, source: str = "truth") -> GroundTruth:
        """Inverse of `to_json`; every field is checked and a bad one named (InputError)."""
        data = validate.mapping(data, source, ("n_frames", "fingers", "phases", "rate_hz", "cap_diameter_mm"))
        n = validate.whole(data["n_frames"], f"{source}: n_frames", 1, glove.MAX_FRAMES)
        fingers = validate.mapping(data["fingers"], f"{source}: fingers", FINGERS)
        try:
            labels = {f: gist.FingerGist.from_segments(fingers[f], n, f).labels for f in FINGERS}
        except validate.InputError as error:
            raise validate.InputError(f"{source}: {error}") from None
        phases = []
        for k, phase in enumerate(validate.sequence(data["phases"], f"{source}: phases", max_length=n)):
            at = f"{source}: phases[{k}]"
            name, start, end = validate.sequence(phase, at, 3)
            phases.append(
                (validate.text(name, at), validate.whole(start, at, 0, n), validate.whole(end, at, 0, n))
            )
        optional = {key: data.get(key) for key in ("cap", "trial", "seed")}
        for key, value in optional.items():
            if value is not None:
                validate.whole(value, f"{source}: {key}", 0, 2**63 - 1)
        return cls(
            labels=labels,
            phases=tuple(phases),
            rate_hz=validate.number(data["rate_hz"], f"{source}: rate_hz", *glove.RATE_RANGE_HZ, unit="Hz"),
            cap_diameter_mm=validate.number(
                data["cap_diameter_mm"], f"{source}: cap_diameter_mm", 1.0, 1000.0
            ),
            n_strokes=validate.whole(data.get("n_strokes", 1), f"{source}: n_strokes", 0, n),
            little_drifts=validate.flag(data.get("little_drifts", False), f"{source}: little_drifts"),
            sensor_model=validate.from_fields(
                SensorModel, data.get("sensor_model", {}), f"{source}: sensor_model"
            ),
            variant=validate.choice(data.get("variant", PAPER), f"{source}: variant", tuple(VARIANTS)),
            **optional,
        )


@dataclass(frozen=True)
class Demonstration:
    """A glove recording (raw counts, flexion positive) with its ground truth."""

    recording: GloveRecording
    truth: GroundTruth


def trial_rngs(seed: int, cap: int, trial: int) -> tuple[np.random.Generator, np.random.Generator]:
    """Independent (motion, sensor) random streams of one trial: a sweep changes only the sensor."""
    motion, sensor = np.random.SeedSequence([seed, cap, trial]).spawn(2)
    return np.random.default_rng(motion), np.random.default_rng(sensor)


#: Phases that begin when a movement begins; the others begin when the previous one ends.
_PHASES_OPENED_BY_MOTION = frozenset({"reach", "grasp", "twist", "relax"})


def _phase_frames(
    starts_s: Sequence[float], rate_hz: float, n_frames: int
) -> tuple[tuple[str, int, int], ...]:
    """Phase frame ranges from start times, in the node convention (node i spans t_{i-1}..t_i).

    A phase opened by a movement starts at the first node that contains it; a phase that
    follows the end of a movement starts at the first node entirely after it, so the twist
    range holds every node of the twist motion.
    """
    bounds = [0]
    for name, t in zip(PHASES[1:], starts_s[1:], strict=True):
        first = int(np.floor(t * rate_hz)) + (1 if name in _PHASES_OPENED_BY_MOTION else 2)
        bounds.append(min(max(first, bounds[-1]), n_frames))
    bounds.append(n_frames)
    return tuple((name, bounds[k], bounds[k + 1]) for k, name in enumerate(PHASES))


def generate_trial(
    cap: int,
    trial: int = 1,
    sensor: SensorModel = DEFAULT_SENSOR,
    seed: int = DEMO_SEED,
    cap_diameter_mm: float | None = None,
    variant: str = PAPER,
) -> Demonstration:
    """One seeded trial of unscrewing cap `cap` (1-4, or any `cap_diameter_mm`) with the twist
    `variant`: bit-for-bit reproducible for the same arguments."""
    if variant not in VARIANTS:
        raise GistSimError(f"unknown twist variant {variant!r}; the variants are {', '.join(VARIANTS)}")
    if cap_diameter_mm is None:
        if cap not in CAP_DIAMETERS_MM:
            raise GistSimError(f"cap must be one of {sorted(CAP_DIAMETERS_MM)} (or give a diameter)")
        cap_diameter_mm = CAP_DIAMETERS_MM[cap]
    motion_rng, sensor_rng = trial_rngs(seed, cap, trial)
    plan = plan_trial(cap_diameter_mm, motion_rng, variant)
    raw = sense(plan, sensor, sensor_rng)
    n = raw.shape[0]
    frame_t = np.arange(n) / sensor.rate_hz
    intended = counts_of_joints(plan.joints(frame_t))
    recording = GloveRecording(
        values=raw.astype(np.float64),
        rate_hz=sensor.rate_hz,
        channels=CYBERGLOVE_CHANNELS,
        units="raw",
        source=f"demo {demo_name(cap, trial, variant)}".replace("_", " "),
        time_s=frame_t,
    )
    intended_recording = replace(recording, values=intended)
    labels = {f: truth_labels(intended_recording.finger_values(f, CYBERGLOVE_MAP)) for f in FINGERS}
    phases = _phase_frames(plan.phase_starts_s, sensor.rate_hz, n)
    truth = GroundTruth(
        labels=labels,
        phases=phases,
        rate_hz=sensor.rate_hz,
        cap=cap,
        trial=trial,
        cap_diameter_mm=float(cap_diameter_mm),
        seed=seed,
        n_strokes=plan.n_strokes,
        little_drifts=plan.little_drifts,
        sensor_model=sensor,
        variant=variant,
    )
    return Demonstration(recording, truth)


# ---------------------------------------------------------------------------------------------
# Files


def demo_name(cap: int, trial: int, variant: str = PAPER) -> str:
    """`capN_trialK`, prefixed by the variant's name for a twist other than the paper's."""
    name = f"cap{cap}_trial{trial}"
    return name if variant == PAPER else f"{variant}_{name}"


def truth_path(csv_path: Path) -> Path:
    return csv_path.with_name(csv_path.name.removesuffix(".csv") + ".truth.json")


def save_demo(demo: Demonstration, csv_path: str | Path) -> tuple[Path, Path]:
    """Write the recording (cyberglove-csv, raw) and its `.truth.json` beside it."""
    csv_path = Path(csv_path)
    glove.save_csv(demo.recording, csv_path)
    truth_file = truth_path(csv_path)
    truth_file.write_text(_compact_json(demo.truth.to_json()), encoding="utf-8")
    return csv_path, truth_file


def _compact_json(data: dict) -> str:
    """Indented JSON with every innermost list on one line (one segment or phase per line)."""
    text = json.dumps(data, indent=1)
    return re.sub(r"\[\s+([^\[\]{}]*?)\s+\]", lambda m: "[" + " ".join(m.group(1).split()) + "]", text) + "\n"


def write_demos(
    out_dir: str | Path = DEMOS_DIR,
    caps: Iterable[int] = (1, 2, 3, 4),
    trials: int = 5,
    seed: int = DEMO_SEED,
    sensor: SensorModel = DEFAULT_SENSOR,
    variants: Iterable[str] = (PAPER,),
) -> list[Path]:
    """Generate and write `[variant_]capN_trialK.csv` + `.truth.json` for every variant, cap and trial."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for variant in variants:
        for cap in caps:
            for trial in range(1, trials + 1):
                demo = generate_trial(cap, trial, sensor=sensor, seed=seed, variant=variant)
                written += save_demo(demo, out_dir / f"{demo_name(cap, trial, variant)}.csv")
    return written


@dataclass(frozen=True)
class DemoSet:
    """A committed folder of demonstrations and how `write_demos` makes it."""

    folder: Path
    caps: tuple[int, ...]
    trials: int
    sensor: SensorModel
    variants: tuple[str, ...] = (PAPER,)

    def write(self, out_dir: str | Path | None = None, seed: int = DEMO_SEED) -> list[Path]:
        """Write the set into `out_dir` (default: its committed folder)."""
        folder = self.folder if out_dir is None else out_dir
        return write_demos(folder, self.caps, self.trials, seed, self.sensor, self.variants)


FLICKER_SENSOR = SensorModel(flicker_per_s=FLICKER_PER_S)

#: The committed demonstration sets (`scripts/make_demos.py --set NAME`): the shipped paper
#: twists, the same trials with rest flicker, and the twist variants (with flicker) on cap 3.
DEMO_SETS: dict[str, DemoSet] = {
    "demos": DemoSet(DEMOS_DIR, (1, 2, 3, 4), 5, DEFAULT_SENSOR),
    "demos_flicker": DemoSet(DATA_DIR / "demos_flicker", (1, 2, 3, 4), 5, FLICKER_SENSOR),
    "demos_variants": DemoSet(
        DATA_DIR / "demos_variants", (3,), 4, FLICKER_SENSOR, ("still_middle_ring", "still_first", "tighten")
    ),
}


def load_demo(path: str | Path) -> Demonstration:
    """Read a demonstration: the `.csv` (or its `.truth.json`) and the truth beside it."""
    path = Path(path)
    csv_path = (
        path.with_name(path.name.removesuffix(".truth.json") + ".csv")
        if path.name.endswith(".truth.json")
        else path
    )
    truth_file = truth_path(csv_path)
    if not truth_file.is_file():
        raise GistSimError(f"{csv_path}: no ground truth beside it ({truth_file.name})")
    with warnings.catch_warnings():
        # Repeated frames are the over-polling the demonstrator models on purpose.
        warnings.simplefilter("ignore", glove.GloveDataWarning)
        recording = glove.load(csv_path, format="cyberglove-csv", units="raw")
    truth = GroundTruth.from_json(validate.read_json(truth_file, "demonstration truth file"), str(truth_file))
    if truth.n_frames != recording.n_frames:
        raise GistSimError(
            f"{truth_file}: {truth.n_frames} frames of truth for {recording.n_frames} recorded"
        )
    return Demonstration(recording, truth)


def bundled_demo(cap: int, trial: int = 1) -> Path:
    """Path of the shipped demonstration `data/demos/capN_trialK.csv`."""
    path = DEMOS_DIR / f"{demo_name(cap, trial)}.csv"
    if not path.is_file():
        raise GistSimError(
            f"no bundled demonstration {path.name} (caps 1-4, trials 1-5); "
            "run `python scripts/make_demos.py --update-committed` to write them"
        )
    return path


def bundled_demos(directory: str | Path = DEMOS_DIR) -> list[Path]:
    """Every demonstration csv in `directory` that has a truth file, sorted by name."""
    directory = Path(directory)
    return sorted(p for p in directory.glob("*.csv") if truth_path(p).is_file())


# ---------------------------------------------------------------------------------------------
# Calibration statistics (against the real recordings)


@dataclass(frozen=True)
class SensorStatistics:
    """Over-polling statistics of a recording: the mean fraction of non-zero frame-to-frame
    differences per varying channel, and the histogram of non-zero steps in quantisation steps
    (index k = k+1 steps; the last bin collects 9 and more)."""

    nonzero_fraction: float
    step_fractions: tuple[float, ...]
    n_channels: int
    n_steps: int

    @property
    def modal_step(self) -> int:
        return int(np.argmax(self.step_fractions)) + 1


def channel_quantum(column: np.ndarray, tolerance: float = 0.06) -> float | None:
    """The quantisation step of one channel (approximate GCD of its steps and value gaps).

    None for a constant channel or one whose values lie on no lattice (e.g. the DB-KS DIP
    angles, estimated from other joints).
    """
    diffs = np.abs(np.diff(column))
    gaps = np.diff(np.unique(np.round(column, 9)))
    evidence = np.concatenate([diffs[diffs > 1e-9], gaps[gaps > 1e-9]])
    if len(evidence) == 0:
        return None
    smallest = evidence.min()
    for k in range(1, 9):
        q = smallest / k
        ratio = evidence / q
        if np.mean(np.abs(ratio - np.round(ratio)) < tolerance) > 0.97:
            return float(q)
    return None


def sensor_statistics(values: np.ndarray, quantum: float | None = None) -> SensorStatistics:
    """Zero-difference and step-size statistics of (N, C) values, over the channels that vary.

    `quantum` fixes the step (1 for raw counts); otherwise each channel's is estimated, and
    channels whose lattice is finer than half the median one are left out (derived channels,
    such as DB-KS abductions converted through a non-linear calibration).
    """
    columns = np.asarray(values, dtype=np.float64).T
    quanta = [quantum if quantum is not None else channel_quantum(c) for c in columns]
    known = [q for q in quanta if q is not None]
    floor = 0.5 * float(np.median(known)) if known else 0.0
    fractions, steps = [], []
    for column, q in zip(columns, quanta, strict=True):
        d = np.abs(np.diff(column))
        if q is None or q < floor or not np.any(d > 1e-9):
            continue
        fractions.append(float(np.mean(d > 1e-9)))
        steps.append(np.round(d[d > 1e-9] / q).astype(int))
    if not steps:
        return SensorStatistics(0.0, (0.0,) * 9, 0, 0)
    all_steps = np.clip(np.concatenate(steps), 1, 9)
    hist = np.bincount(all_steps, minlength=10)[1:]
    return SensorStatistics(
        nonzero_fraction=float(np.mean(fractions)),
        step_fractions=tuple(float(x) for x in hist / hist.sum()),
        n_channels=len(fractions),
        n_steps=int(hist.sum()),
    )
