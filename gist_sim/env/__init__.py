"""The cap task as a standard environment: dm_control (dm_env API) and Gymnasium.

Modules, down the package: `spaces` (observations, actions and their specs), `task` (the
dm_control task, physics and `cap_environment`), `agent` (the gist policy as an agent) and
`gym_env` (the Gymnasium environment, imported only when Gymnasium is). Importing this package
registers `gist_sim/CapUnscrew-v0` with Gymnasium where Gymnasium is installed; `import
gist_sim` alone never imports Gymnasium.
"""

from gist_sim.env.agent import GistAgent, run_episode
from gist_sim.env.spaces import ACTION_MODES, OBSERVATIONS, Observer, action_spec, group_ranges
from gist_sim.env.task import OUTCOMES, CapEnvironment, CapPhysics, CapTask, cap_environment

GYM_ID = "gist_sim/CapUnscrew-v0"

try:
    import gymnasium
except ImportError:  # the environment's dm_env side works without it
    gymnasium = None
if gymnasium is not None and GYM_ID not in gymnasium.registry:
    gymnasium.register(id=GYM_ID, entry_point="gist_sim.env.gym_env:CapUnscrewEnv")

__all__ = [
    "ACTION_MODES", "GYM_ID", "OBSERVATIONS", "OUTCOMES", "CapEnvironment", "CapPhysics", "CapTask",
    "GistAgent", "Observer", "action_spec", "cap_environment", "group_ranges", "run_episode",
]  # fmt: skip
