"""The intended motion of a trial: phases, minimum-jerk primitives and the disturbances' timing.

`plan_trial` draws a rest posture plus a sum of minimum-jerk primitives (Flash & Hogan 1985, the
usual model of human reaching and grasping), one primitive per finger per movement, with
trial-to-trial variation of timing, amplitude and stroke count. It also draws the timing of the
disturbances (tremor phases, contact spikes, short unnecessary movements), whose amplitudes
belong to the sensor model (`gist_sim.demo.sensor`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gist_sim.demo.kinematics import JOINT_GROUPS, JOINT_INDEX, JOINTS
from gist_sim.demo.postures import grasp_posture, preshape_posture, rest_posture, twist_delta
from gist_sim.demo.variants import PAPER, TWIST_GIST, VARIANTS
from gist_sim.glove import FINGERS

#: Phases of a trial, in order; every frame belongs to exactly one.
PHASES: tuple[str, ...] = ("rest", "reach", "grasp", "twist", "release", "relax", "rest_end")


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


def _group_delta(delta: np.ndarray, group: str) -> np.ndarray:
    """`delta` with every joint outside `JOINT_GROUPS[group]` zeroed."""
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
                delta[JOINT_INDEX[f"little_{joint}"]] = drift * delta[JOINT_INDEX[f"ring_{joint}"]]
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
        [[contact_s[finger], JOINT_INDEX[joint], rng.uniform(0.5, 1.5), rng.uniform(0.02, 0.05)]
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
