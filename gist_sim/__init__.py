"""gist-sim: data-glove action gists transferred to a simulated Shadow Dexterous Hand.

The package reads like the pipeline:
glove recording (`glove`) -> gist (`gist`; the executed window of a demonstration: `trial`)
-> policy (`policy`) -> simulation (`scene`, `sim`) -> refiner (`refine`) -> certification
(`certify`; its benchmark `certify_table`) -> replay (`replay`) -> video/report (`render`, `plot`);
the task as a dm_control / Gymnasium environment with RL baselines: `env`.
"""

from gist_sim.errors import GistSimError

__all__ = ["GistSimError"]
__version__ = "0.1.0"
