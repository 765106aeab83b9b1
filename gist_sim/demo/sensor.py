"""The virtual CyberGlove: `SensorModel` and `sense`, which turns an intended motion into the
22-channel stream of 8-bit raw counts (flexion positive): Shadow's per-sensor calibration,
noise, tremor, contact spikes, the glove's slower internal update (over-polling), its step
hysteresis and rest flicker.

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

from dataclasses import asdict, dataclass

import numpy as np

from gist_sim import glove, validate
from gist_sim.demo.kinematics import JOINT_GROUPS, JOINTS, counts_of_joints
from gist_sim.demo.plan import TrialPlan
from gist_sim.glove import CYBERGLOVE_CHANNELS, FINGERS

#: Rest flicker of the noisier demonstrator (`SensorModel.flicker_per_s`, changes per second of a
#: still channel): the highest rate measured on the DB-KS annotated trial's final rest, which
#: also brings the frame-difference statistics into DB-KS's range (module docstring).
FLICKER_PER_S = 2.6

#: Largest noise, wander, tremor, spike or nuisance scale of a `SensorModel` (counts or deg).
MAX_SENSOR_SCALE = 1000.0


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
        for name, lowest in (("hysteresis_counts", 0), ("flicker_counts", 1)):  # kept as ints, not 4.0
            object.__setattr__(self, name, validate.whole(getattr(self, name), name, lowest, 255))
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


DEFAULT_SENSOR = SensorModel()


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
