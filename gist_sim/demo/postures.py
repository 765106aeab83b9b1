"""The demonstrator's postures: the relaxed hand, the reach's pre-shape, the grasp on the rim
(each scaled with the cap's size) and the joint change of one ~90 degree unscrewing turn."""

from __future__ import annotations

import numpy as np

from gist_sim.demo.kinematics import JOINT_INDEX, JOINTS


def _posture(values: dict[str, float]) -> np.ndarray:
    """A joint-angle vector (deg) from the named joints' values; the others 0."""
    q = np.zeros(len(JOINTS))
    for name, value in values.items():
        q[JOINT_INDEX[name]] = value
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
