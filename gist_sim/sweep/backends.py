"""Where the cells run: `local` (the `Simulator`'s threads), `ray` (a Ray cluster) or `warp` (MJWarp).

All get the cells grouped by scene key and hand back rows batch by batch through `on_rows`, in
any order. Local builds each scene once and runs its cells in batches of `BATCH` on all cores.
Ray builds each scene once in a task (the scene, about 0.8 MB pickled, then lives in the object
store and every batch task on it receives the same object) and runs one task per batch, each on
one core (`nthread = 1`): parallel over batches instead of over threads. A rollout does not
depend on its batch or thread, so these two give the same rows bit for bit but for the wall
times. `ray.init()` starts a local cluster (as many CPUs as this process may use) unless Ray is
already initialised or `address` names a cluster to join (every node needs gist-sim installed).
Warp builds each scene once, puts it on the device once (`WarpSimulator`) and runs its replay
cells in batches of up to `WarpSettings.worlds` rollouts, one MJWarp world each; its solver is
not MuJoCo C's, so its final angles differ slightly (docs/sweeps.md gives the measured spread).
"""

from __future__ import annotations

import itertools
import socket
from collections.abc import Callable, Sequence
from typing import Any

from gist_sim.errors import GistSimError
from gist_sim.scene import Scene
from gist_sim.sim import default_threads
from gist_sim.sweep.cells import CellRunner, SceneKey, build_scene
from gist_sim.sweep.config import Cell, SweepConfig
from gist_sim.sweep.extra import require
from gist_sim.sweep.warp import WarpSettings, WarpSimulator, warp_modules

BACKENDS = ("local", "ray", "warp")
#: Cells per batch: per batch one `Simulator.run` (local) or one Ray task, and one part file.
BATCH = 16
Groups = Sequence[tuple[SceneKey, Sequence[Cell]]]
OnRows = Callable[[list[dict[str, Any]]], None]


def batches(groups: Groups, size: int = BATCH) -> list[tuple[SceneKey, Sequence[Cell]]]:
    """Each scene's cells cut into the fewest batches of at most `size`, of equal sizes (+-1)."""
    cut = []
    for key, cells in groups:
        count = -(-len(cells) // size)
        bounds = [round(k * len(cells) / count) for k in range(count + 1)]
        cut += [(key, cells[a:b]) for a, b in itertools.pairwise(bounds)]
    return cut


def run_local(config: SweepConfig, groups: Groups, on_rows: OnRows, nthread: int | None = None) -> None:
    """Build each scene once and run its batches on `nthread` threads (default: every core)."""
    runner, nthread = CellRunner(config), nthread or default_threads()
    scenes: dict[SceneKey, Scene] = {}
    for key, cells in batches(groups):
        if key not in scenes:
            scenes.clear()  # one scene at a time: the groups arrive scene by scene
            scenes[key] = build_scene(key)
        on_rows(runner.run(scenes[key], cells, nthread))


def check_warp(cells: Sequence[Cell], settings: WarpSettings) -> None:
    """One line if the warp backend cannot run `cells`: refine cells, no mujoco_warp, no such device."""
    if any(c.mode != "replay" for c in cells):
        raise GistSimError('--backend warp runs replay cells only: mode "refine" needs local or ray')
    warp_modules(settings.device)


def run_warp(config: SweepConfig, groups: Groups, on_rows: OnRows, settings: WarpSettings) -> None:
    """Each scene built and put on the device once; its cells' rollouts as the worlds of few batches."""
    check_warp([c for _, cells in groups for c in cells], settings)  # before any scene is built
    runner = CellRunner(config)
    current: tuple[SceneKey, WarpSimulator] | None = None  # one scene at a time: groups come scene by scene
    try:
        for key, cells in batches(groups, max(1, settings.worlds // runner.rollouts_per_replay)):
            if current is None or current[0] != key:
                if current is not None:
                    current[1].close()
                current = (key, WarpSimulator(build_scene(key), settings))
            on_rows(runner.replay(current[1], cells))
    finally:
        if current is not None:
            current[1].close()


def _build_task(key: SceneKey) -> Scene:
    return build_scene(key)


#: A Ray worker process runs many batch tasks: it keeps one runner (its demonstrations' trials) per sweep.
_RUNNERS: dict[str, CellRunner] = {}


def _cells_task(config: SweepConfig, scene: Scene, cells: Sequence[Cell]) -> list[dict[str, Any]]:
    if config.fingerprint not in _RUNNERS:
        _RUNNERS.clear()
        _RUNNERS[config.fingerprint] = CellRunner(config)
    return _RUNNERS[config.fingerprint].run(scene, cells, nthread=1)


#: Seconds to wait for a cluster's head to answer at `--address` (Ray itself retries for minutes).
CONNECT_TIMEOUT_S = 5.0


def check_reachable(address: str, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
    """Fail in one line when nothing listens at a HOST:PORT (or ray://HOST:PORT) address: Ray
    would retry for minutes with log lines and no error. "auto" and other forms go to Ray."""
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        return
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except OSError as error:
        raise GistSimError(
            f"--address {address}: nothing answers there ({error.strerror or error}); start the cluster's "
            "head (ray start --head) or give its HOST:PORT"
        ) from None


def run_ray(config: SweepConfig, groups: Groups, on_rows: OnRows, address: str | None = None) -> None:
    """One task per scene build and per batch; rows handed on as each batch task finishes."""
    ray = require("ray")
    started = not ray.is_initialized()
    if not started and address:  # the sweep would run on whatever cluster this process joined
        raise GistSimError(f"--address {address}: Ray is already initialised in this process; call "
                           "ray.shutdown() first, or leave out the address to use that cluster")  # fmt: skip
    if started:
        if address:
            check_reachable(address)
        options = {"address": address} if address else {"num_cpus": default_threads()}
        try:
            ray.init(**options, include_dashboard=False, log_to_driver=False, configure_logging=False)
        except ValueError as error:  # e.g. "Invalid address format: bogus"
            raise GistSimError(
                f"--address {address}: {error}; give the HOST:PORT of a running Ray cluster's head"
            ) from None
    build = ray.remote(num_cpus=1)(_build_task)
    run = ray.remote(num_cpus=1)(_cells_task)
    pending: list[Any] = []
    try:
        shared_config = ray.put(config)
        scenes: dict[SceneKey, Any] = {}
        for key, cells in batches(groups):
            if key not in scenes:
                scenes[key] = build.remote(key)
            pending.append(run.remote(shared_config, scenes[key], list(cells)))
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            on_rows(_get(ray, done[0]))
    finally:
        for task in pending:
            ray.cancel(task, force=True)
        if started:
            ray.shutdown()


def _get(ray: Any, ref: Any) -> list[dict[str, Any]]:
    """A task's rows; a task's `GistSimError` arrives as itself (Ray wraps it as a subclass)."""
    from gist_sim.errors import GistSimError

    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as error:
        cause = error.as_instanceof_cause()
        if isinstance(cause, GistSimError):
            raise GistSimError(str(cause.args[0]) if cause.args else str(cause)) from None
        raise
