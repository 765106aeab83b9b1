"""The demonstrator's hand model and how the virtual CyberGlove's sensors read it.

The hand has 23 joints (`JOINTS`, degrees in Shadow's calibrated frame) moved in groups
(`JOINT_GROUPS`: a finger or the wrist and palm); the 22 glove sensors read flexion joints
directly and abduction as the spread between neighbouring fingers; Shadow's per-sensor
calibration (`SHADOW_CALIBRATION`) turns degrees into 8-bit raw counts (`counts_of_joints`).
"""

from __future__ import annotations

import numpy as np

from gist_sim.glove import CYBERGLOVE_CHANNELS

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

#: Column of every joint in `JOINTS` (joint angle arrays are (..., len(JOINTS))).
JOINT_INDEX: dict[str, int] = {name: i for i, name in enumerate(JOINTS)}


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
            m[k, JOINT_INDEX[outer]], m[k, JOINT_INDEX[inner]] = 1.0, -1.0
        else:
            m[k, JOINT_INDEX[channel]] = 1.0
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


def counts_of_joints(q: np.ndarray) -> np.ndarray:
    """Unrounded raw counts (N, 22) of joint angles (N, 23) through Shadow's calibration."""
    gain, offset = calibration_gain_offset()
    return offset + (q @ _SENSOR_OF_JOINTS.T) * gain
