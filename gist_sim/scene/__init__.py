"""The bottle-cap scenes: a fixed bottle, a cap on a threaded hinge, a Shadow hand over it.

Model composition (`compose`: `compose_spec`) is kept apart from physics (`cap_scene`:
`Scene`, `build`, `load`): the spec is built with `mujoco.MjSpec` from the caps table (`caps`:
`CAPS`, `cap_spec`) and any Shadow-hand MJCF that uses Shadow's joint, tendon and actuator
names, attached palm-down at a fixed wrist mount; `groups` names each digit's joint groups;
`scene_files` writes the committed `scenes/bottle_caps/capN.xml`. Everything in the hand is
found by name, so the project hand and the MuJoCo Menagerie hand both work. Every name that the
module defined before the split stays importable from `gist_sim.scene`.

The conventions (cap axis, angle sign, hand orientation) are stated once, in `caps`.
"""

from gist_sim.grasp import FINGER_CODES, GRASP_FINGERS, HAND_PREFIX, distal_body_name, tip_site_name
from gist_sim.scene.cap_scene import CapContacts, Scene, build, load, step_rate
from gist_sim.scene.caps import (
    BOTTLE_HEIGHT_M,
    CAMERA,
    CAP_BODY,
    CAP_GEOM,
    CAP_JOINT,
    CAPS,
    DIAMETER_RANGE_MM,
    MOUNT_BODY,
    SIDE_CAMERA,
    THREAD_SOLIMP,
    TIMESTEP_S,
    CapSpec,
    MountPose,
    SceneVariation,
    cap_spec,
    mount_pose,
)
from gist_sim.scene.compose import (
    PALM_ROTATION_WORLD,
    TIP_LENGTH_M,
    compose_spec,
    quiet_hand_attach,
    resolve_hand_xml,
)
from gist_sim.scene.groups import FingerGroups, finger_groups
from gist_sim.scene.scene_files import PREGRASP_KEY, scene_xml, write_scene_files

__all__ = [
    "BOTTLE_HEIGHT_M", "CAMERA", "CAPS", "CAP_BODY", "CAP_GEOM", "CAP_JOINT", "DIAMETER_RANGE_MM",
    "FINGER_CODES", "GRASP_FINGERS", "HAND_PREFIX", "MOUNT_BODY", "PALM_ROTATION_WORLD", "PREGRASP_KEY",
    "SIDE_CAMERA", "THREAD_SOLIMP", "TIMESTEP_S", "TIP_LENGTH_M", "CapContacts", "CapSpec", "FingerGroups",
    "MountPose", "Scene", "SceneVariation", "build", "cap_spec", "compose_spec", "distal_body_name",
    "finger_groups", "load", "mount_pose", "quiet_hand_attach", "resolve_hand_xml", "scene_xml",
    "step_rate", "tip_site_name", "write_scene_files",
]  # fmt: skip
