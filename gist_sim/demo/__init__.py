"""The virtual CyberGlove demonstrator: bottle-cap unscrewing trials with ground truth.

No public glove recording of cap unscrewing exists, so this package plays the participant of
the paper's experiment (Sec. 5, Fig. 4-5): per trial the hand rests, reaches and pre-shapes
(wider for larger caps), grasps, turns the cap about 90 degrees anticlockwise in one or two
strokes that follow the paper's common twist gist (thumb 7, first 5, middle 2, ring 1; the
little finger idle or drifting along with the ring finger), releases, relaxes and rests.

Two stages, each with its own random stream so that a sensor sweep re-senses the same motion:
`plan_trial` draws the intended joint motion (minimum-jerk primitives) and the timing of the
disturbances; `sense` turns it into the 22-channel CyberGlove stream of 8-bit raw counts
through `SensorModel`. The ground truth is the meta motion (1-9) of the *intended* motion on
every frame: what the gist should be, not what a method finds.

Modules, down the pipeline: `kinematics` (the hand's joints, the glove's sensors and Shadow's
calibration), `postures` (rest, pre-shape, grasp, the twist's joint change), `variants` (the
paper's twist and the others), `plan` (phases, primitives, `plan_trial`), `sensor`
(`SensorModel`, rest flicker and its calibration, `sense`), `truth` (`GroundTruth` and its
JSON), `demonstration` (`generate_trial`), `files` (saving, loading and the bundled
demonstrations), `sets` (the committed sets, `DEMO_SETS`) and `recording_statistics` (the
over-polling statistics the sensor model is calibrated with). Every public name is importable
from here, as are `DATA_DIR`, `FINGERS`, `IDLE` and `kinetic_motions`, which the demonstrator
uses from `gist_sim.paths`, `gist_sim.glove` and `gist_sim.gist`.
"""

from gist_sim.demo.demonstration import (
    CAP_DIAMETERS_MM,
    DEMO_SEED,
    Demonstration,
    demo_name,
    generate_trial,
    trial_rngs,
)
from gist_sim.demo.files import (
    DEMOS_DIR,
    MAX_TRIALS,
    bundled_demo,
    bundled_demos,
    demo_files,
    demo_files_in,
    load_demo,
    save_demo,
    truth_path,
    write_demos,
)
from gist_sim.demo.kinematics import (
    JOINT_GROUPS,
    JOINT_INDEX,
    JOINTS,
    SHADOW_CALIBRATION,
    calibration_gain_offset,
    counts_of_joints,
)
from gist_sim.demo.plan import PHASES, Disturbances, Primitive, TrialPlan, minimum_jerk, plan_trial
from gist_sim.demo.postures import grasp_posture, preshape_posture, rest_posture, twist_delta
from gist_sim.demo.recording_statistics import SensorStatistics, channel_quantum, sensor_statistics
from gist_sim.demo.sensor import DEFAULT_SENSOR, FLICKER_PER_S, MAX_SENSOR_SCALE, SensorModel, sense
from gist_sim.demo.sets import DEMO_SETS, FLICKER_SENSOR, DemoSet
from gist_sim.demo.truth import GroundTruth, classify_velocities, truth_labels
from gist_sim.demo.variants import PAPER, TWIST_GIST, VARIANTS, TwistVariant
from gist_sim.gist import IDLE, kinetic_motions
from gist_sim.glove import FINGERS
from gist_sim.paths import DATA_DIR

__all__ = [
    "CAP_DIAMETERS_MM", "DATA_DIR", "DEFAULT_SENSOR", "DEMOS_DIR", "DEMO_SEED", "DEMO_SETS", "FINGERS",
    "FLICKER_PER_S", "FLICKER_SENSOR", "IDLE", "JOINTS", "JOINT_GROUPS", "JOINT_INDEX", "MAX_SENSOR_SCALE",
    "MAX_TRIALS",
    "PAPER", "PHASES", "SHADOW_CALIBRATION", "TWIST_GIST", "VARIANTS", "DemoSet", "Demonstration",
    "Disturbances", "GroundTruth", "Primitive", "SensorModel", "SensorStatistics", "TrialPlan",
    "TwistVariant", "bundled_demo", "bundled_demos", "calibration_gain_offset", "channel_quantum",
    "classify_velocities", "counts_of_joints", "demo_files", "demo_files_in", "demo_name", "generate_trial",
    "grasp_posture",
    "kinetic_motions", "load_demo", "minimum_jerk", "plan_trial", "preshape_posture", "rest_posture",
    "save_demo", "sense", "sensor_statistics", "trial_rngs", "truth_labels", "truth_path", "twist_delta",
    "write_demos",
]  # fmt: skip
