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

Modules, lowest first: `timing` (PolicyTiming, the tick and timestep limits), `motions` (the
convention tables and the meta motion of every tick), `magnitudes` (StepMagnitudes),
`orientation` (the v3/v4 groups a demonstration oriented),
`controls` (group steps integrated into a ControlSequence), `glove_readback` (joints_to_glove).
Every name is re-exported here, so `from gist_sim.policy import X` stays the import path.
"""

from gist_sim.policy.controls import (
    ControlSequence,
    GroupMap,
    build_controls,
    group_steps,
    group_steps_deg,
    integrate_steps,
    scene_controls,
)
from gist_sim.policy.glove_readback import GLOVE_SLOT_JOINTS, joints_to_glove
from gist_sim.policy.magnitudes import (
    DEFAULT_QUANTUM_DEG,
    DEFAULT_TRAVEL_QUANTA,
    MAX_TRAVEL_DEG,
    QUANTUM_RANGE_DEG,
    StepMagnitudes,
)
from gist_sim.policy.motions import (
    GROUPS,
    IDLE_MOTION,
    JOINT_SIGNS,
    MOTION_DIRECTIONS,
    executed_motions,
    kinetic_ticks,
    stroke_gist,
    tick_motions,
)
from gist_sim.policy.orientation import AXES, unoriented_axes
from gist_sim.policy.timing import (
    DEFAULT_HOLD_S,
    DEFAULT_STROKE_S,
    DEFAULT_TICK_S,
    DEFAULT_TIMING,
    MAX_HOLD_S,
    MAX_SIM_STEPS,
    MAX_TICKS,
    STROKE_RANGE_S,
    TICK_RANGE_S,
    TIME_SCALE_RANGE,
    TIMESTEP_RANGE_S,
    PolicyTiming,
    check_timestep,
    steps_per_tick,
)

__all__ = [
    "AXES", "DEFAULT_HOLD_S", "DEFAULT_QUANTUM_DEG", "DEFAULT_STROKE_S", "DEFAULT_TICK_S", "DEFAULT_TIMING",
    "DEFAULT_TRAVEL_QUANTA", "GLOVE_SLOT_JOINTS", "GROUPS", "IDLE_MOTION", "JOINT_SIGNS", "MAX_HOLD_S",
    "MAX_SIM_STEPS", "MAX_TICKS", "MAX_TRAVEL_DEG", "MOTION_DIRECTIONS", "QUANTUM_RANGE_DEG",
    "STROKE_RANGE_S", "TICK_RANGE_S", "TIMESTEP_RANGE_S", "TIME_SCALE_RANGE", "ControlSequence",
    "GroupMap", "PolicyTiming", "StepMagnitudes", "build_controls", "check_timestep", "executed_motions",
    "group_steps", "group_steps_deg", "integrate_steps", "joints_to_glove", "kinetic_ticks",
    "scene_controls", "steps_per_tick", "stroke_gist", "tick_motions",
    "unoriented_axes",
]  # fmt: skip
