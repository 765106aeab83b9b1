"""The quantised per-finger joint-step policy: an action gist becomes an open-loop control sequence.

Each digit has three actuator groups (`gist_sim.scene.FingerGroups`): flexion, v3 and v4.
A meta motion fixes the *glove-space* sign of each group's change (open/close -> flexion,
the quadrant of (v3, v4) -> the other two; idle holds), the convention table turns glove
signs into Shadow joint signs, and `StepMagnitudes` say how far each group travels over the
executed gist. The policy executes the gist's *stroke* (`stroke_gist`): every digit's kinetic
motions in their order, idle frames dropped, stretched over one fixed stroke time
(`PolicyTiming.stroke_s`), all digits starting together. So two demonstrations of one gist with
different timing, finger onsets and stroke counts execute the same joint travel at the same
time. Every tick each actuator target advances by sign x (travel / the digit's kinetic ticks),
clipped to its control range. The result is a plain (nstep, nu) array, so many candidates can
be simulated at once with `mujoco.rollout`.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from gist_sim import validate
from gist_sim.errors import GistSimError
from gist_sim.gist import ActionGist, FingerGist
from gist_sim.glove import FINGERS

if TYPE_CHECKING:
    from gist_sim.scene import Scene

GROUPS: tuple[str, ...] = ("flexion", "v3", "v4")

#: Glove-space direction of (flexion, v3, v4) for each meta motion (paper Fig. 3).
#: Open (1-4) = values falling, close (5-8) = rising; quadrants 1/5 (+,+), 2/6 (-,+),
#: 3/7 (-,-), 4/8 (+,-) in (v3, v4); idle (9) holds every group.
MOTION_DIRECTIONS: dict[int, tuple[int, int, int]] = {
    1: (-1, +1, +1), 2: (-1, -1, +1), 3: (-1, -1, -1), 4: (-1, +1, -1),
    5: (+1, +1, +1), 6: (+1, -1, +1), 7: (+1, -1, -1), 8: (+1, +1, -1),
    9: (0, 0, 0),
}  # fmt: skip

#: Sign linking a glove-space change of (flexion, v3, v4) to the Shadow joint targets.
#:
#: Glove space is the extractor's: values normalised "closing increases the value"; for the
#: CyberGlove that is the raw count stream, where every flexion count rises with flexion but
#: the abduction sensors (10, 14, 18) *fall* as the spread between neighbours grows and the
#: thumb-abduction sensor (3) falls as the thumb abducts (Shadow's calibration,
#: `sr_cyberglove_config/calibrations/cyberglove.cal`: e.g. G_MiddleIndexAb raw 0.47 -> 0 deg,
#: 0.39 -> 50 deg). Shadow's generic mapping (`mappings/GloveToHandMappings_generic`) acts on
#: the *calibrated* degrees, so each sign here is (sign in Shadow's matrix) x (sign of the
#: sensor's calibration gain):
#:   thumb:  THJ1 = +ThumbIJ, THJ2 = +ThumbMPJ (gain +) -> +1; THJ5 = +ThumbRotate (gain +)
#:           -> v3 +1; THJ4 = +ThumbAb (gain -) -> v4 -1.
#:   first:  FFJ0 = +(IndexPIJ + IndexDIJ), FFJ3 = +IndexMPJ -> +1, +1;
#:           FFJ4 = -MiddleIndexAb (gain -) -> v3 +1.
#:   middle: MFJ4 = -RingMiddleAb (gain -) -> v3 +1.
#:   ring:   RFJ4 is 0 in the matrix and set by Shadow's abduction post-processing with the
#:           convention opposite to FF/MF: +RFJ4 = +PinkieRingAb (gain -) -> v3 -1.
#:   little: v3 = -little_ring counts, LFJ4 = -PinkieRingAb -> v3 -1.
#: The hand's kinematic conventions (assets/shadow_hand/README.md) agree: a rising v3 brings
#: every finger toward the little finger (+FFJ4, +MFJ4, -RFJ4, -LFJ4 move it there), a rising
#: thumb v4 brings the thumb back toward the index (THJ4 falls). `tests/test_policy.py`
#: checks both derivations. The refiner never changes these signs.
JOINT_SIGNS: dict[str, tuple[int, int, int]] = {
    "thumb": (+1, +1, -1),
    "first": (+1, +1, +1),
    "middle": (+1, +1, +1),
    "ring": (+1, -1, +1),
    "little": (+1, -1, +1),
}

DEFAULT_QUANTUM_DEG = 0.5
#: The default travel of every group over the executed gist: 40 quanta = 20 deg (the 0.5 deg per
#: 20 ms tick of the per-tick policy over a typical 40 kinetic ticks).
DEFAULT_TRAVEL_QUANTA = 40
DEFAULT_TICK_S = 0.02
DEFAULT_HOLD_S = 0.2
#: The executed stroke: 1 s, the paper's twist (the demonstrations' 90 degree strokes take 0.5-1.5 s).
DEFAULT_STROKE_S = 1.0
IDLE_MOTION = 9

#: Lattice quanta accepted (deg): 1e-4 deg is far below any joint's resolution, 10 deg a coarse step.
QUANTUM_RANGE_DEG: tuple[float, float] = (1e-4, 10.0)
#: Largest travel per group over a gist (deg): a joint range is at most ~180 deg, a gist may open
#: and close a digit several times, and the refiner's lattice tops out at 200 deg; the bound keeps
#: quanta counts far inside int64.
MAX_TRAVEL_DEG = 1000.0
#: Timing ranges: tick (s), time scale, hold (s). They bound the tick count of any gist.
TICK_RANGE_S: tuple[float, float] = (1e-4, 1.0)
TIME_SCALE_RANGE: tuple[float, float] = (1e-2, 100.0)
MAX_HOLD_S = 60.0
STROKE_RANGE_S: tuple[float, float] = (0.05, 60.0)
#: Most control ticks, and simulation steps, one execution may take (about 5.5 h at 20 ms ticks and
#: 2 ms steps): the control array (steps x actuators, float64) stays under 200 MB.
MAX_TICKS = 1_000_000
MAX_SIM_STEPS = 10_000_000


@dataclass(frozen=True)
class StepMagnitudes:
    """Per digit and group, the joint travel over the executed gist, on a quantised lattice.

    `quanta[f, g]` is a non-negative integer count of `quantum_deg`; zero switches a group off.
    Rows follow `FINGERS`, columns `GROUPS`. The travel is the path the group's target moves
    while its digit executes kinetic motions (each tick by travel / the digit's kinetic ticks,
    with that tick's motion's sign), not a per-tick step: it does not depend on the timing.
    """

    quanta: np.ndarray
    quantum_deg: float = DEFAULT_QUANTUM_DEG

    def __post_init__(self) -> None:
        quanta = np.asarray(self.quanta)
        if quanta.shape != (len(FINGERS), len(GROUPS)) or quanta.dtype.kind not in "biuf":
            raise GistSimError(
                f"step magnitudes need shape (5, 3) of numbers, got {quanta.shape} {quanta.dtype}"
            )
        if not np.all(np.isfinite(quanta)) or np.any(quanta < 0) or np.any(quanta != np.round(quanta)):
            raise GistSimError("step magnitudes must be non-negative whole numbers of quanta")
        quantum = validate.number(self.quantum_deg, "quantum_deg", *QUANTUM_RANGE_DEG, unit="deg")
        largest = float(quanta.max()) * quantum
        if largest > MAX_TRAVEL_DEG:
            raise GistSimError(
                f"a travel of {largest:g} deg; a group may travel at most {MAX_TRAVEL_DEG:g} deg over a gist"
            )
        object.__setattr__(self, "quanta", quanta.astype(np.int64))
        object.__setattr__(self, "quantum_deg", quantum)

    @classmethod
    def uniform(cls, quanta: int, quantum_deg: float = DEFAULT_QUANTUM_DEG) -> StepMagnitudes:
        return cls(np.full((len(FINGERS), len(GROUPS)), quanta), quantum_deg)

    @classmethod
    def default(cls) -> StepMagnitudes:
        """Every group at `DEFAULT_TRAVEL_QUANTA`: where refinement starts, and the fallback."""
        return cls.uniform(DEFAULT_TRAVEL_QUANTA)

    @classmethod
    def from_degrees(cls, degrees: np.ndarray, quantum_deg: float = DEFAULT_QUANTUM_DEG):
        """The nearest lattice point to travels given in degrees (negatives clip to 0)."""
        quanta = np.round(np.clip(np.asarray(degrees, float), 0.0, None) / quantum_deg)
        return cls(quanta, quantum_deg)

    @property
    def degrees(self) -> np.ndarray:
        """(5, 3) travel over the executed gist in degrees."""
        return self.quanta * self.quantum_deg

    def to_dict(self) -> dict:
        """`{"quantum_deg": q, "travel_deg": {finger: {group: deg}}}` (JSON-ready)."""
        per_finger = {
            f: {g: float(self.degrees[i, j]) for j, g in enumerate(GROUPS)} for i, f in enumerate(FINGERS)
        }
        return {"quantum_deg": self.quantum_deg, "travel_deg": per_finger}

    @classmethod
    def from_dict(cls, data: Mapping, where: str = "step magnitudes") -> StepMagnitudes:
        """Inverse of `to_dict`; every travel must be a finite number in [0, MAX_TRAVEL_DEG] deg.

        Files of the per-tick policy (`degrees_per_tick`) are refused: a step per tick has no
        travel until a gist's timing is fixed, which is what the travel removes.
        """
        if isinstance(data, Mapping) and "degrees_per_tick" in data and "travel_deg" not in data:
            raise GistSimError(
                f"{where} holds degrees per tick, the unit before travel per gist: "
                "refine again (scripts/refine_gist.py) or give travel_deg"
            )
        data = validate.mapping(data, where, ("travel_deg",))
        quantum = validate.number(
            data.get("quantum_deg", DEFAULT_QUANTUM_DEG),
            f"{where}: quantum_deg",
            *QUANTUM_RANGE_DEG,
            unit="deg",
        )
        table = validate.mapping(data["travel_deg"], f"{where}: travel_deg", FINGERS)
        degrees = np.empty((len(FINGERS), len(GROUPS)))
        for i, finger in enumerate(FINGERS):
            at = f"{where}: travel_deg.{finger}"
            travels = validate.mapping(table[finger], at, GROUPS)
            for j, group in enumerate(GROUPS):
                degrees[i, j] = validate.number(
                    travels[group], f"{at}.{group}", 0.0, MAX_TRAVEL_DEG, unit="deg"
                )
        return cls.from_degrees(degrees, quantum)

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> StepMagnitudes:
        """Read magnitudes from a JSON file: either their own dict or a refiner output holding them."""
        return cls.from_document(validate.read_json(path, "step magnitudes file"), str(path))

    @classmethod
    def from_document(cls, data: object, where: str) -> StepMagnitudes:
        """Magnitudes from a parsed JSON document: their own dict or a record holding them."""
        if isinstance(data, dict) and "magnitudes" in data:
            return cls.from_dict(data["magnitudes"], f"{where}: magnitudes")
        return cls.from_dict(data, where)


@dataclass(frozen=True)
class PolicyTiming:
    """How gist time maps to simulated time.

    The policy executes the gist's stroke of `stroke_s` (`stroke_gist`); `time_scale`
    stretches the executed gist's duration; every `tick_s` the targets take one step; after
    the gist the hand holds its last targets (idle, motion 9) for `hold_s`, so that the
    measured cap angle is the one the grasp keeps, not a transient.
    """

    tick_s: float = DEFAULT_TICK_S
    time_scale: float = 1.0
    hold_s: float = DEFAULT_HOLD_S
    stroke_s: float = DEFAULT_STROKE_S

    def __post_init__(self) -> None:
        validate.number(self.tick_s, "tick_s", *TICK_RANGE_S, unit="s")
        validate.number(self.time_scale, "time_scale", *TIME_SCALE_RANGE)
        validate.number(self.hold_s, "hold_s", 0.0, MAX_HOLD_S, unit="s")
        validate.number(self.stroke_s, "stroke_s", *STROKE_RANGE_S, unit="s")


#: The default timing (20 ms ticks, real time, 0.2 s hold).
DEFAULT_TIMING = PolicyTiming()


@dataclass(frozen=True)
class ControlSequence:
    """The open-loop controls of one policy execution.

    ctrl: (nstep, nu) actuator targets for every simulation step; tick_motions: (ntick, 5)
    meta motion each digit executes per tick (the hold included); clipped: (5, 3) number of
    ticks on which a group's target hit its control range.
    """

    ctrl: np.ndarray
    tick_motions: np.ndarray
    clipped: np.ndarray
    steps_per_tick: int

    @property
    def nstep(self) -> int:
        return int(self.ctrl.shape[0])

    def clipping_report(self) -> dict[str, dict[str, int]]:
        return {f: {g: int(self.clipped[i, j]) for j, g in enumerate(GROUPS)} for i, f in enumerate(FINGERS)}


def tick_motions(labels: Mapping[str, np.ndarray], rate_hz: float, timing: PolicyTiming) -> np.ndarray:
    """(ntick, 5) meta motion per tick and digit: the gist label at the tick's start time.

    The gist covers `n_frames / rate_hz * time_scale` seconds of simulated time; `hold_s`
    of idle ticks follow it.
    """
    n_frames = len(next(iter(labels.values())))
    duration = n_frames / rate_hz * timing.time_scale
    n_ticks = max(1, round(duration / timing.tick_s))
    if n_ticks > MAX_TICKS:
        raise GistSimError(
            f"{duration:g} s of gist at {timing.tick_s:g} s per tick is {n_ticks} ticks; at most "
            f"{MAX_TICKS} are supported (cut the gist or use longer ticks)"
        )
    starts = np.arange(n_ticks) * timing.tick_s
    frames = np.minimum((starts / timing.time_scale * rate_hz).astype(np.int64), n_frames - 1)
    motions = np.stack([np.asarray(labels[f])[frames] for f in FINGERS], axis=1)
    hold = np.full((int(round(timing.hold_s / timing.tick_s)), len(FINGERS)), IDLE_MOTION)
    return np.concatenate([motions, hold]).astype(np.int64)


def stroke_gist(gist: ActionGist, timing: PolicyTiming = DEFAULT_TIMING) -> ActionGist:
    """The gist the policy executes: per digit its kinetic labels in order (idle dropped), stretched
    over `timing.stroke_s` at the gist's rate; a digit that never moves stays idle.

    What a demonstration's timing adds to its gist (pauses, finger onsets, stroke lengths and
    count) is left out, so every demonstration of one gist executes (nearly) the same controls.
    """
    n = max(1, round(timing.stroke_s * gist.rate_hz))
    fingers = {}
    for name, finger in gist.fingers.items():
        kinetic = finger.labels[finger.labels != IDLE_MOTION]
        labels = kinetic[np.arange(n) * kinetic.size // n] if kinetic.size else np.full(n, IDLE_MOTION)
        fingers[name] = FingerGist(labels.astype(np.int64))
    return dataclasses.replace(gist, fingers=fingers)


def kinetic_ticks(motions: np.ndarray) -> np.ndarray:
    """(5,) ticks at which each digit executes a kinetic motion (1-8): what its travel is spread over."""
    return np.count_nonzero(np.asarray(motions) != IDLE_MOTION, axis=0)


def group_steps_deg(motions: np.ndarray, magnitudes: StepMagnitudes) -> np.ndarray:
    """(ntick, 5, 3) signed joint-target step in degrees per tick, digit and group.

    Each digit's travel is divided evenly over its kinetic ticks; the tick's motion gives the sign.
    Degrees are the unit of the environment's group-step actions (`gist_sim.env`), so the gist
    agent's actions convert to exactly the policy's radians.
    """
    directions = np.array([MOTION_DIRECTIONS[int(m)] for m in range(1, 10)])  # (9, 3)
    glove_sign = directions[motions - 1]  # (ntick, 5, 3)
    joint_sign = np.array([JOINT_SIGNS[f] for f in FINGERS])  # (5, 3)
    per_tick = magnitudes.degrees / np.maximum(kinetic_ticks(motions), 1)[:, None]
    return glove_sign * joint_sign * per_tick


def group_steps(motions: np.ndarray, magnitudes: StepMagnitudes) -> np.ndarray:
    """(ntick, 5, 3) `group_steps_deg` in radians: what the targets move by per tick."""
    return np.deg2rad(group_steps_deg(motions, magnitudes))


#: Simulation timesteps a policy may run at. MuJoCo steps nothing at 0 and integrates backwards
#: below it. The scenes use 2 ms; cap 3's committed policy turns the cap 88 deg at 10 ms, 85 at
#: 20 ms, and 375 deg at 50 ms with no warning and nothing out of bounds, so beyond 10 ms the
#: numbers are not trusted.
TIMESTEP_RANGE_S = (1e-5, 0.01)


def check_timestep(timestep: float, where: str = "the model's opt.timestep") -> float:
    """`timestep` if it is finite and in `TIMESTEP_RANGE_S`, else a one-line `GistSimError`."""
    return validate.number(timestep, where, *TIMESTEP_RANGE_S, unit="s", error=GistSimError)


@dataclass(frozen=True)
class GroupMap:
    """Which actuators each digit's groups drive, flattened once for stepping targets fast.

    `actuators` lists every group's actuator ids, group by group; `group` is the flat group
    index (digit * 3 + group) of each. The policy's controls and the environment's group-step
    actions (`gist_sim.env`) both step targets with `step`.
    """

    actuators: np.ndarray
    group: np.ndarray

    @classmethod
    def of(cls, finger_groups: Mapping) -> GroupMap:
        """From `finger_groups[finger]` with `flexion`, `v3`, `v4` (tuples of actuator ids)."""
        ids = [(a, i * len(GROUPS) + j) for i, finger in enumerate(FINGERS)
               for j, group in enumerate(GROUPS) for a in getattr(finger_groups[finger], group)]  # fmt: skip
        actuators = np.array([a for a, _ in ids], dtype=np.int64)
        if len(set(actuators.tolist())) != len(actuators):
            raise GistSimError("an actuator belongs to two digit groups: the hand's groups must be disjoint")
        return cls(actuators, np.array([g for _, g in ids], dtype=np.int64))

    def step(self, target: np.ndarray, steps: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
        """Move `target` (nu,) in place by one tick's (5, 3) group steps in radians, clipped to [low, high].

        Every actuator of a group moves by its group's step; a zero step leaves the group as it
        is (unclipped). Returns the (5, 3) mask of groups whose target hit its range.
        """
        delta = np.asarray(steps).reshape(-1)[self.group]
        moving = delta != 0.0
        ids, groups = self.actuators[moving], self.group[moving]
        wanted = target[ids] + delta[moving]
        target[ids] = np.clip(wanted, low[ids], high[ids])
        clipped = np.zeros(len(FINGERS) * len(GROUPS), dtype=bool)
        clipped[groups[target[ids] != wanted]] = True
        return clipped.reshape(len(FINGERS), len(GROUPS))


def integrate_steps(
    steps: np.ndarray,
    motions: np.ndarray,
    finger_groups: Mapping,
    initial_ctrl: np.ndarray,
    ctrlrange: np.ndarray,
    timestep: float,
    timing: PolicyTiming = DEFAULT_TIMING,
) -> ControlSequence:
    """Integrate (ntick, 5, 3) group steps in radians per tick into actuator targets.

    Targets move at the start of each tick (`GroupMap.step`) and are held for `tick_s / timestep`
    simulation steps; `motions` (ntick, 5) is recorded as the sequence's `tick_motions`.
    """
    steps_per_tick = max(1, int(round(timing.tick_s / check_timestep(timestep))))
    if len(steps) * steps_per_tick > MAX_SIM_STEPS:
        raise GistSimError(
            f"{len(steps)} ticks of {steps_per_tick} simulation steps exceed {MAX_SIM_STEPS} steps; "
            "cut the gist or use shorter ticks"
        )
    target = np.array(initial_ctrl, dtype=float)
    lo, hi = ctrlrange[:, 0], ctrlrange[:, 1]
    per_tick = np.empty((len(steps), target.size))
    clipped = np.zeros((len(FINGERS), len(GROUPS)), dtype=np.int64)
    groups = GroupMap.of(finger_groups)
    for t in range(len(steps)):
        clipped += groups.step(target, steps[t], lo, hi)
        per_tick[t] = target
    ctrl = np.repeat(per_tick, steps_per_tick, axis=0)
    return ControlSequence(ctrl, np.asarray(motions), clipped, steps_per_tick)


def build_controls(
    motions: np.ndarray,
    magnitudes: StepMagnitudes,
    finger_groups: Mapping,
    initial_ctrl: np.ndarray,
    ctrlrange: np.ndarray,
    timestep: float,
    timing: PolicyTiming = DEFAULT_TIMING,
) -> ControlSequence:
    """The controls of per-tick meta motions (ntick, 5) at `magnitudes`: `group_steps` integrated.

    `finger_groups[finger]` has `flexion`, `v3` and `v4`: tuples of actuator ids; targets are
    clipped to `ctrlrange` (nu, 2).
    """
    return integrate_steps(
        group_steps(motions, magnitudes), motions, finger_groups, initial_ctrl, ctrlrange, timestep, timing
    )


def executed_motions(gist: ActionGist, timing: PolicyTiming = DEFAULT_TIMING) -> np.ndarray:
    """(ntick, 5) meta motions the policy executes for `gist`: its stroke (`stroke_gist`), then the hold."""
    stroke = stroke_gist(gist, timing)
    return tick_motions({f: stroke.fingers[f].labels for f in FINGERS}, stroke.rate_hz, timing)


def scene_controls(
    scene: Scene, gist: ActionGist, magnitudes: StepMagnitudes, timing: PolicyTiming = DEFAULT_TIMING
) -> ControlSequence:
    """The controls that execute `gist` (already cut to the part to execute) in `scene`: its stroke
    (`stroke_gist`), from the scene's pre-grasp with its squeeze targets."""
    return build_controls(
        executed_motions(gist, timing), magnitudes, scene.finger_groups, scene.pregrasp_ctrl,
        scene.model.actuator_ctrlrange, scene.model.opt.timestep, timing,
    )  # fmt: skip


# ---------------------------------------------------------------------------------------------
# The inverse: what the robot did, in glove space (for the round trip through the extractor)

#: Per digit, the Shadow joints read back as v1 (distal), v2 (proximal-intermediate), v3, v4.
GLOVE_SLOT_JOINTS: dict[str, tuple[str, str, str, str]] = {
    "thumb": ("THJ1", "THJ2", "THJ5", "THJ4"),
    "first": ("FFJ1", "FFJ2", "FFJ4", "FFJ3"),
    "middle": ("MFJ1", "MFJ2", "MFJ4", "MFJ3"),
    "ring": ("RFJ1", "RFJ2", "RFJ4", "RFJ3"),
    "little": ("LFJ1", "LFJ2", "LFJ4", "LFJ3"),
}


def joints_to_glove(model: mujoco.MjModel, qpos: np.ndarray) -> dict[str, np.ndarray]:
    """Joint positions (T, nq) -> per digit (T, 4) glove-space v1..v4 in radians.

    v1, v2 carry the flexion sign, v3 and v4 their groups' signs from `JOINT_SIGNS`, so that
    `gist_sim.gist.extract_finger` labels the robot's motion in the demonstrator's terms.
    """
    qpos = np.atleast_2d(np.asarray(qpos, dtype=float))
    out = {}
    for finger in FINGERS:
        flexion, v3, v4 = JOINT_SIGNS[finger]
        signs = np.array([flexion, flexion, v3, v4], dtype=float)
        columns = [model.jnt_qposadr[model.joint(f"rh_{name}").id] for name in GLOVE_SLOT_JOINTS[finger]]
        out[finger] = qpos[:, columns] * signs
    return out
