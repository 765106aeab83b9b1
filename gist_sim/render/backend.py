"""The OpenGL backend of offscreen rendering, chosen once per process from `MUJOCO_GL`.

Headless machines have two kinds of context: EGL (Mesa's llvmpipe on the CPU, or a GPU
driver) and OSMesa (pure software). Unset or `egl` means EGL with OSMesa as the fallback,
`osmesa` means OSMesa only, `glfw`/`glx` a desktop window context. A process can bind OpenGL
(PyOpenGL and libmujoco's loader) to one platform only, and `import mujoco` with
`MUJOCO_GL=egl` already binds it, so the backend is chosen *before* the first GL use by
probing each candidate in a short subprocess (about 0.3 s, once per process); the choice is
exported as `MUJOCO_GL` and `PYOPENGL_PLATFORM`. mujoco is imported only after that choice
(`import_mujoco`).
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from gist_sim.errors import GistSimError

#: apt packages that provide each headless backend (Debian/Ubuntu names).
GL_PACKAGES = {"egl": "libegl1 libegl-mesa0 libgl1-mesa-dri", "osmesa": "libosmesa6"}
#: how each backend is spelled in messages.
BACKEND_NAMES = {"egl": "EGL", "osmesa": "OSMesa", "glfw": "GLFW"}
#: the mujoco module whose `GLContext` each backend uses.
_CONTEXT_MODULES = {"egl": "mujoco.egl", "osmesa": "mujoco.osmesa", "glfw": "mujoco.glfw"}
#: `MUJOCO_GL` value -> the backends to try, in order.
_CANDIDATES = {
    "": ("egl", "osmesa"),
    "egl": ("egl", "osmesa"),
    "osmesa": ("osmesa",),
    "glfw": ("glfw",),
    "glx": ("glfw",),
}
_PROBE = "from {module} import GLContext; GLContext(8, 8).free()"
_PROBE_TIMEOUT_S = 60

_backend: str | None = None


def backend_candidates(mujoco_gl: str | None) -> tuple[str, ...]:
    """The backends to try for a `MUJOCO_GL` value, preferred first."""
    key = (mujoco_gl or "").strip().lower()
    if key not in _CANDIDATES:
        raise GistSimError(
            f"MUJOCO_GL={mujoco_gl!r} is not a rendering backend; use egl (default), osmesa or glfw"
        )
    return _CANDIDATES[key]


def _gl_environment(backend: str, environ: Mapping[str, str]) -> dict[str, str]:
    """`environ` with `MUJOCO_GL` and `PYOPENGL_PLATFORM` set for `backend`."""
    env = dict(environ, MUJOCO_GL=backend)
    if backend == "glfw":
        env.pop("PYOPENGL_PLATFORM", None)
    else:
        env["PYOPENGL_PLATFORM"] = backend
    return env


def probe_backend(backend: str) -> str | None:
    """Create and free a tiny GL context of `backend` in a subprocess; None if that worked.

    On failure the reason is returned: the last line the subprocess printed.
    """
    try:
        result = subprocess.run(
            [sys.executable, "-c", _PROBE.format(module=_CONTEXT_MODULES[backend])],
            env=_gl_environment(backend, os.environ),
            capture_output=True,
            text=True,
            timeout=_PROBE_TIMEOUT_S,
        )
    except subprocess.TimeoutExpired:
        return f"creating a context took more than {_PROBE_TIMEOUT_S} s"
    if result.returncode == 0:
        return None
    lines = [line.strip() for line in result.stderr.splitlines() if line.strip()]
    return lines[-1][:160] if lines else f"exit status {result.returncode}"


def no_backend_message(reasons: Mapping[str, str]) -> str:
    """One line: why each backend failed and which apt packages provide them."""
    why = "; ".join(f"{name}: {reason}" for name, reason in reasons.items())
    install = " or ".join(
        f"`sudo apt-get install {GL_PACKAGES[name]}` ({BACKEND_NAMES[name]})"
        for name in reasons
        if name in GL_PACKAGES
    )
    advice = f"install {install}" if install else "set MUJOCO_GL=egl or osmesa"
    return f"no offscreen OpenGL backend works ({why}); {advice}"


def select_backend(candidates: Sequence[str], probe: Callable[[str], str | None] = probe_backend) -> str:
    """The first candidate whose probe succeeds; a `GistSimError` naming the packages if none."""
    reasons: dict[str, str] = {}
    for backend in candidates:
        reason = probe(backend)
        if reason is None:
            return backend
        reasons[backend] = reason
    raise GistSimError(no_backend_message(reasons))


def platform_backends(platform_class: str) -> tuple[str, ...]:
    """The backends a PyOpenGL platform class (by name) can serve.

    PyOpenGL 3 has one class per platform (`EGLPlatform`, `OSMesaPlatform`, `GLXPlatform`);
    PyOpenGL 4's `LinuxPlatform` serves EGL and GLX alike, choosing per context at run time.
    """
    name = platform_class.lower()
    if "osmesa" in name:
        return ("osmesa",)
    if "egl" in name:
        return ("egl",)
    if name == "linuxplatform":
        return ("egl", "glfw")
    return ("glfw",)


def bound_candidates(
    candidates: Sequence[str], servable: Sequence[str], imported: Sequence[str] = ()
) -> tuple[str, ...]:
    """`candidates` narrowed to what an already loaded PyOpenGL platform can serve.

    A backend whose mujoco context module is already imported comes first; when no candidate
    can be served, the platform's own backend is the only choice (it cannot change).
    """
    usable = [backend for backend in candidates if backend in servable] or [servable[0]]
    return tuple(sorted(usable, key=lambda backend: backend not in imported))


def _bound_candidates(candidates: Sequence[str]) -> tuple[str, ...] | None:
    """`bound_candidates` for this process, or None while PyOpenGL has no platform yet."""
    platform = getattr(sys.modules.get("OpenGL.platform"), "PLATFORM", None)
    if platform is None:
        return None
    imported = [name for name, module in _CONTEXT_MODULES.items() if module in sys.modules]
    return bound_candidates(candidates, platform_backends(type(platform).__name__), imported)


def gl_backend() -> str:
    """The backend this process renders with: chosen once from `MUJOCO_GL`, then exported.

    Call it before anything imports mujoco with `MUJOCO_GL=egl` to get the OSMesa fallback;
    with `MUJOCO_GL` unset the order of imports does not matter. Once PyOpenGL has bound a
    platform, only the backends it serves are tried (one of them is used without a probe).
    """
    global _backend
    if _backend is None:
        candidates = backend_candidates(os.environ.get("MUJOCO_GL"))
        bound = _bound_candidates(candidates)
        backend = bound[0] if bound is not None and len(bound) == 1 else select_backend(bound or candidates)
        if bound is None:
            os.environ.update(_gl_environment(backend, os.environ))
        _backend = backend
    return _backend


def require_window_display(environ: Mapping[str, str] = os.environ, platform: str = sys.platform) -> None:
    """On Linux, a one-line `GistSimError` when `MUJOCO_GL` asks for a window context (glfw, glx)
    and no display is named: GLFW only warns when it cannot start (five warning lines, then
    MuJoCo's own failure, blaming a missing context, after the whole replay had run). macOS and
    Windows name no display in the environment."""
    asked = (environ.get("MUJOCO_GL") or "").strip().lower()
    named = environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY")
    if platform.startswith("linux") and asked in ("glfw", "glx") and not named:
        raise GistSimError(
            f"MUJOCO_GL={asked} renders in a window, but no display is named (DISPLAY and "
            "WAYLAND_DISPLAY are unset): start again with MUJOCO_GL=egl or osmesa"
        )


def create_gl_context(width: int, height: int) -> Any:
    """A current GL context of the selected backend; a one-line `GistSimError` if it fails."""
    require_window_display()
    backend = gl_backend()
    try:
        context = importlib.import_module(_CONTEXT_MODULES[backend]).GLContext(width, height)
        context.make_current()
    except Exception as error:  # any failure here means: no usable OpenGL
        packages = GL_PACKAGES.get(backend)
        hint = f"`sudo apt-get install {packages}`, or " if packages else ""
        other = "osmesa" if backend == "egl" else "egl"
        raise GistSimError(
            f"the {BACKEND_NAMES[backend]} OpenGL context failed ({one_line(error)}); "
            f"{hint}start again with MUJOCO_GL={other}"
        ) from error
    return context


def one_line(error: BaseException) -> str:
    """An exception's message on one line (its type name when it has none)."""
    return " ".join(str(error).split()) or type(error).__name__


def import_mujoco() -> Any:
    """mujoco, imported after the GL backend is chosen (its import binds MUJOCO_GL)."""
    gl_backend()
    import mujoco

    return mujoco
