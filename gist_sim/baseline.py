"""The direct joint-replay baseline: glove angles -> Shadow joints -> offsets from the pre-grasp.

The paper's claim is that the gist transfers across cap sizes where joint angles do not;
this baseline is the "joint angles" side. Per control tick of the executed window:

1. raw CyberGlove counts -> calibrated degrees with the demonstrator's calibration
   (`gist_sim.demo.calibration_gain_offset`, Shadow's `cyberglove.cal`); recordings already
   in rad or deg are taken as Shadow-calibrated angles;
2. degrees -> the 20 Shadow joint targets with Shadow's generic mapping matrix
   (`SHADOW_GENERIC_MAPPING`, hand = glove @ M). J0 = J1 + J2 drives the J0 tendon actuator
   directly, which splits it over J1 and J2 as Shadow's driver does (J1 = J2 = J0 / 2) up to
   the coupling of the hand model. Shadow's abduction post-processing (which overwrites
   the J4 columns from the three spread sensors) is not applied: the matrix's own J4 rows
   (-0.2 x the spread sensor; RFJ4 0) are used as they stand;
3. each joint's change since the window's first frame is added to the pre-grasp targets,
   clipped to the control ranges, then held for the policy's `hold_s`.
"""

from __future__ import annotations

import numpy as np

from gist_sim import demo as demos
from gist_sim.errors import GistSimError
from gist_sim.gist import ActionGist
from gist_sim.glove import CYBERGLOVE_CHANNELS, FINGERS, GloveRecording
from gist_sim.policy import (
    DEFAULT_TIMING,
    GROUPS,
    ControlSequence,
    PolicyTiming,
    steps_per_tick,
    tick_motions,
)
from gist_sim.scene import Scene

#: Columns of Shadow's mapping matrix, in the order of `mappings/GloveToHandMappings_generic`.
SHADOW_JOINTS: tuple[str, ...] = (
    "THJ1", "THJ2", "THJ3", "THJ4", "THJ5", "FFJ0", "FFJ3", "FFJ4", "MFJ0", "MFJ3", "MFJ4",
    "RFJ0", "RFJ3", "RFJ4", "LFJ0", "LFJ3", "LFJ4", "LFJ5", "WRJ1", "WRJ2",
)  # fmt: skip

#: The non-zero entries of Shadow's generic CyberGlove-to-hand matrix (22 sensors x 20
#: joints, facts from shadow-robot/sr_cyberglove_config `mappings/GloveToHandMappings_generic`):
#: joint -> ((sensor index in the CyberGlove stream, weight), ...). THJ3 and RFJ4 are 0.
_GENERIC_ENTRIES: dict[str, tuple[tuple[int, float], ...]] = {
    "THJ1": ((2, 1.0),), "THJ2": ((1, 1.0),), "THJ4": ((3, 1.0),), "THJ5": ((0, 1.0),),
    "FFJ0": ((5, 1.0), (6, 1.0)), "FFJ3": ((4, 1.0),), "FFJ4": ((10, -0.2),),
    "MFJ0": ((8, 1.0), (9, 1.0)), "MFJ3": ((7, 1.0),), "MFJ4": ((14, -0.2),),
    "RFJ0": ((12, 1.0), (13, 1.0)), "RFJ3": ((11, 1.0),),
    "LFJ0": ((16, 2.0),), "LFJ3": ((15, 1.0),), "LFJ4": ((18, -0.2),), "LFJ5": ((19, 1.0),),
    "WRJ1": ((20, 1.0),), "WRJ2": ((21, 1.0),),
}  # fmt: skip


def _generic_mapping() -> np.ndarray:
    matrix = np.zeros((len(CYBERGLOVE_CHANNELS), len(SHADOW_JOINTS)))
    for joint, entries in _GENERIC_ENTRIES.items():
        for sensor, weight in entries:
            matrix[sensor, SHADOW_JOINTS.index(joint)] = weight
    return matrix


SHADOW_GENERIC_MAPPING: np.ndarray = _generic_mapping()


def calibrated_degrees(recording: GloveRecording) -> np.ndarray:
    """(N, 22) Shadow-calibrated sensor angles in degrees of a 22-channel CyberGlove recording."""
    if tuple(recording.channels) != CYBERGLOVE_CHANNELS:
        raise GistSimError(
            f"joint replay needs the 22-channel CyberGlove stream; {recording.source or 'this recording'} "
            f"has {len(recording.channels)} channels ({recording.format})"
        )
    if recording.units == "raw":
        gain, offset = demos.calibration_gain_offset()
        return (recording.values - offset) / gain
    return np.degrees(recording.values) if recording.units == "rad" else np.asarray(recording.values, float)


def shadow_joint_angles(recording: GloveRecording) -> np.ndarray:
    """(N, 20) Shadow joint angles in radians, columns `SHADOW_JOINTS`."""
    return np.radians(calibrated_degrees(recording) @ SHADOW_GENERIC_MAPPING)


def joint_replay_controls(
    scene: Scene,
    recording: GloveRecording,
    frames: tuple[int, int],
    timing: PolicyTiming = DEFAULT_TIMING,
    labels: ActionGist | None = None,
) -> ControlSequence:
    """The baseline's controls over the window `frames` = [start, end).

    `labels` (the executed gist) only fills `tick_motions`, for the video strip and reports;
    without it every tick is labelled idle.
    """
    model = scene.model
    start, end = frames
    joints = shadow_joint_angles(recording)[start:end]
    offsets = joints - joints[0]
    actuators = [model.actuator(f"rh_A_{name}").id for name in SHADOW_JOINTS]
    window = {f: np.full(end - start, 9) for f in FINGERS} if labels is None else {
        f: labels.fingers[f].labels for f in FINGERS
    }  # fmt: skip
    motions = tick_motions(window, recording.rate_hz, timing)
    n_active = max(1, int(round((end - start) / recording.rate_hz * timing.time_scale / timing.tick_s)))
    tick_frames = (
        np.minimum(np.arange(len(motions)), n_active - 1)
        * timing.tick_s
        / timing.time_scale
        * recording.rate_hz
    )
    source = np.arange(end - start)
    per_tick = np.tile(scene.pregrasp_ctrl, (len(motions), 1))
    for column, actuator in enumerate(actuators):
        per_tick[:, actuator] += np.interp(tick_frames, source, offsets[:, column])
    lo, hi = model.actuator_ctrlrange.T
    clipped_targets = (per_tick < lo) | (per_tick > hi)
    per_tick = np.clip(per_tick, lo, hi)
    clipped = np.zeros((len(FINGERS), len(GROUPS)), dtype=np.int64)
    for i, finger in enumerate(FINGERS):
        for j, group in enumerate(GROUPS):
            ids = list(getattr(scene.finger_groups[finger], group))
            clipped[i, j] = int(np.count_nonzero(clipped_targets[:, ids].any(axis=1)))
    substeps = steps_per_tick(timing.tick_s, model.opt.timestep)
    return ControlSequence(np.repeat(per_tick, substeps, axis=0), motions, clipped, substeps)
