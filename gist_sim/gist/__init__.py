"""Per-finger action gists from glove values (paper Sec. 3-4) and their consensus (Sec. 5).

`extract(recording, preset="paper" | "robust", **overrides)` gives an `ActionGist`: one label
1..9 per frame and finger, and its segments. Modules, down the pipeline: `paper` (Eq. 1-3,
`extract_finger`, `reference_finger`, `GistParams`), `tracking` (noise floor and dead-zone
tracking), `potts` (the exact Potts-chain MAP), `robust` (the robust labelling and
`RobustParams`), `params` (the presets' parameter sets and checks), `schema` (the types and
their JSON), `combine` (`consensus`) and `presets` (`extract`). Every public name is
importable from here.
"""

from gist_sim.gist.combine import consensus, edit_distance, lcs_pairs, simplify
from gist_sim.gist.paper import (
    BLOCK_MIN,
    IDLE,
    KINETIC_MOTIONS,
    MAX_EPS,
    MAX_SIGMA,
    MIN_SIGMA,
    TIE_RTOL,
    TRUNCATE_SIGMAS,
    GistParams,
    banded_likelihoods,
    extract_finger,
    fill_from_nearest,
    gaussian,
    idle_indicator,
    idle_nodes,
    kinetic_intensities,
    kinetic_labels,
    node_differences,
    reference_finger,
    reference_likelihoods,
)
from gist_sim.gist.params import PRESETS, Params, preset_params
from gist_sim.gist.presets import extract, label_finger
from gist_sim.gist.robust import RobustParams
from gist_sim.gist.schema import (
    SCHEMA,
    SCHEMA_VERSION,
    ActionGist,
    ConsensusInfo,
    FingerConsensus,
    FingerGist,
    Segment,
    kinetic_motions,
    runs,
)

__all__ = [
    "BLOCK_MIN", "IDLE", "KINETIC_MOTIONS", "MAX_EPS", "MAX_SIGMA", "MIN_SIGMA", "PRESETS", "SCHEMA",
    "SCHEMA_VERSION", "TIE_RTOL", "TRUNCATE_SIGMAS", "ActionGist", "ConsensusInfo", "FingerConsensus",
    "FingerGist", "GistParams", "Params", "RobustParams", "Segment", "banded_likelihoods", "consensus",
    "edit_distance", "extract", "extract_finger", "fill_from_nearest", "gaussian", "idle_indicator",
    "idle_nodes", "kinetic_intensities", "kinetic_motions", "kinetic_labels", "label_finger", "lcs_pairs",
    "node_differences", "preset_params", "reference_finger", "reference_likelihoods", "runs", "simplify",
]  # fmt: skip
