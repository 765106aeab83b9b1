"""Batched open-loop rollouts of control sequences in a cap scene, with `mujoco.rollout`.

Every rollout starts from the scene's pre-grasp (qpos, zero velocity, the squeeze targets),
taken with `mj_getState(mjSTATE_FULLPHYSICS)`, and runs one `ControlSequence`.
`Simulator` keeps one persistent thread pool and one `MjData` per thread, so the refiner can
simulate batch after batch without set-up cost; `rollout()` is the one-call form.

What a `RolloutResult` holds and how it is measured:

- the cap angle after every step (degrees, positive = unscrewing) and the full state;
- contacts at the end: the final state is replayed into an `MjData` (`mj_setState` +
  `mj_forward`), and `Scene.cap_contacts` says which distal links and other links touch;
- penetration: the deepest hand-cap contact over states probed every `probe_every_s`
  (default 0.1 s: `mj_kinematics` + `mj_collision` on the recorded state, about 25 us
  each, about 2% of the rollout) and at the end;
- slip: per digit (meaningful for those on the cap), how far its fingertip site moved *over
  the cap's surface* between the start and the end, measured in the cap's own rotating frame
  in cylindrical coordinates: sqrt((r dphi)^2 + dz^2) with r the cap radius, so a tip that
  turns with the cap has zero slip, and pressing into the rim (radial motion) is not counted;
- clipping: the ticks on which each group's target hit its control range (from the policy);
- MuJoCo warnings: `mujoco.rollout` clears the warning counters per rollout and stops a
  rollout at its first warning, filling the remaining states with the last one; a stopped
  clock, a reset (bad qacc) or a non-finite state is therefore detected from the states and
  raised as `GistSimError` (the failing rollout is re-run step by step to name the warning
  and its time). Warnings raised by the final `mj_forward` are reported in `warnings`;
- blow-ups MuJoCo does not warn about (e.g. a far too large timestep, where every step is
  finite but the cap spins -3000 deg): the recorded states must stay inside `BlowUpBounds`
  (joint speed, joint motion per step, limited joints within their range, the cap angle),
  else a one-line `GistSimError` names the quantity, the joint and the time. Healthy rollouts
  of the four caps stay far inside (at most 7.3 rad/s, 0.015 rad per step, 0.044 rad past a
  limit, 91 deg); the check is a few vectorised passes over the states.

Modules, lowest first: `state` (StateLayout, the pre-grasp state), `stability` (BlowUpBounds,
BlowUpCheck, the instability diagnosis), `result` (RolloutResult, surface slip), `simulator`
(Simulator, rollout). Every name is re-exported here, so `from gist_sim.sim import X` stays the
import path.
"""

from gist_sim.sim.result import RolloutResult, surface_slip_mm
from gist_sim.sim.simulator import (
    MAX_THREADS,
    PROBE_EVERY_S,
    Simulator,
    default_threads,
    padded_controls,
    rollout,
    rotations,
)
from gist_sim.sim.stability import BLOW_UP, BlowUpBounds, BlowUpCheck, blow_up, diagnose_instability
from gist_sim.sim.state import FULLPHYSICS, StateLayout, pregrasp_state

__all__ = [
    "BLOW_UP", "FULLPHYSICS", "MAX_THREADS", "PROBE_EVERY_S", "BlowUpBounds", "BlowUpCheck", "RolloutResult",
    "Simulator", "StateLayout", "blow_up", "default_threads", "diagnose_instability", "padded_controls",
    "pregrasp_state", "rollout", "rotations", "surface_slip_mm",
]  # fmt: skip
