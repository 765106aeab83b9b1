"""gist-sim: data-glove action gists transferred to a simulated Shadow Dexterous Hand.

The package reads like the pipeline:
glove recording (`glove`) -> gist (`gist`) -> policy (`policy`) -> simulation (`scene`, `sim`)
-> refiner (`refine`) -> video/report (`render`, `plot`).
"""

from gist_sim.errors import GistSimError

__all__ = ["GistSimError"]
__version__ = "0.1.0"
