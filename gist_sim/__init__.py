"""gist-sim: data-glove action gists transferred to a simulated Shadow Dexterous Hand.

The package reads like the pipeline:
glove recording (`glove`) -> gist (`gist`; the executed window of a demonstration: `trial`)
-> policy (`policy`) -> simulation (`scene`, `sim`) -> refiner (`refine`) -> certification
(`certify`; its benchmark `certify_table`) -> replay (`replay`) -> video/report (`render`, `plot`);
the task as a dm_control / Gymnasium environment with RL baselines: `env`.
"""

import os
import platform
import sys

from gist_sim.errors import GistSimError

__all__ = ["GistSimError"]
__version__ = "0.1.0"

#: The `MUJOCO_GL` values `import mujoco` takes on each system (mujoco's classic gl_context).
_MUJOCO_GL_VALUES = {"Linux": ("glx", "egl", "osmesa"), "Windows": ("wgl",), "Darwin": ("cgl",)}
_MUJOCO_GL_ANY = (
    "", "disable", "disabled", "off", "false", "0", "enable", "enabled", "on", "true", "1", "glfw"
)  # fmt: skip


def _check_mujoco_gl() -> None:
    """Exit with one line where `MUJOCO_GL` holds a value that `import mujoco` refuses: its
    RuntimeError would otherwise end every command, `--help` included, in a traceback, and no
    part of gist-sim can run without mujoco."""
    value = os.environ.get("MUJOCO_GL", "").lower().strip()
    if value not in _MUJOCO_GL_ANY + _MUJOCO_GL_VALUES.get(platform.system(), ()):
        sys.stderr.write(
            f"error: MUJOCO_GL={os.environ['MUJOCO_GL']!r} is not a rendering backend mujoco knows: "
            "set it to egl or osmesa (offscreen) or glfw (a display), or unset it\n"
        )
        raise SystemExit(2)  # the commands' exit status for bad input


_check_mujoco_gl()
