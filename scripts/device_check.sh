#!/usr/bin/env bash
# GPU check for sweeps, prepared for a machine with an NVIDIA GPU (not run by the project: it
# never needs a GPU). It installs MuJoCo Warp (`mujoco-warp` from PyPI, with warp-lang) beside
# gist-sim, then runs the same open-loop cells on the GPU (one MJWarp world per cell, all in one
# launch per step) and on the CPU (`gist_sim.sim.Simulator`, mujoco.rollout on every core), and
# prints rollouts per second for both and the largest difference in the final cap angle.
#
#     bash scripts/device_check.sh                  # 1024 cells of 600 steps; CELLS=4096 for more
#     NCONMAX=200000 NJMAX=2000 bash scripts/device_check.sh   # if mujoco-warp reports full buffers
#
# The cells: the shipped demonstrations' gists on the 55 mm cap (the size law's travels and
# pre-grasp), each at travel gains 0.8-1.2, so every world runs its own control sequence on
# one model. Needs network access to PyPI (or a wheel cache: PIP_FIND_LINKS=DIR).
set -euo pipefail
cd "$(dirname "$0")/.."
python="${PYTHON:-python3}"
export MUJOCO_GL="${MUJOCO_GL:-egl}" CELLS="${CELLS:-1024}"

nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader || {
    echo "device_check: no NVIDIA GPU here (nvidia-smi failed)" >&2; exit 2; }
"$python" -m pip install -q -e . mujoco-warp || {
    echo "device_check: could not install gist-sim and mujoco-warp (no PyPI? set PIP_FIND_LINKS)" >&2; exit 2; }

"$python" - <<'PY'
import inspect, os, time
import mujoco, numpy as np, warp as wp
import mujoco_warp as mjw
from gist_sim.demo import bundled_demos
from gist_sim.policy import StepMagnitudes, scene_controls
from gist_sim.replay import law_magnitudes
from gist_sim.scene import build, cap_spec
from gist_sim.sim import Simulator, StateLayout
from gist_sim.trial import load_trial

cells = int(os.environ["CELLS"])
law = law_magnitudes(55.0)
scene = build(cap_spec(cap_diameter=55.0), grasp_params=law.grasp)
gists = [load_trial(3, path, None, "robust").executed for path in bundled_demos()]
gains = np.linspace(0.8, 1.2, -(-cells // len(gists)))
travel = law.magnitudes
controls = [scene_controls(scene, g, StepMagnitudes.from_degrees(travel.degrees * k, travel.quantum_deg),
                           law.timing) for k in gains for g in gists][:cells]
nstep = max(c.nstep for c in controls)
ctrl = np.stack([np.vstack([c.ctrl, np.repeat(c.ctrl[-1:], nstep - c.nstep, 0)]) for c in controls])
print(f"{cells} cells x {nstep} steps on {mujoco.__version__=}, mujoco_warp {getattr(mjw, '__version__', '?')}")

with Simulator(scene) as cpu:  # CPU: the project's batch rollouts, every core
    start = time.perf_counter()
    states = cpu.states(controls)
    cpu_s = time.perf_counter() - start
cap = scene.cap_qpos_index
qpos = StateLayout.of(scene.model).qpos
cpu_angle = np.degrees([s[-1, qpos][cap] for s in states])

mjm, mjd = scene.model, mujoco.MjData(scene.model)
scene.reset(mjd)
m = mjw.put_model(mjm)
# Contact and constraint buffers: mujoco-warp's defaults unless NCONMAX / NJMAX are set (names differ
# between its versions; only those put_data takes are passed).
sizes = {k.lower(): int(os.environ[k]) for k in ("NCONMAX", "NJMAX", "NACONMAX")
         if k in os.environ and k.lower() in inspect.signature(mjw.put_data).parameters}
d = mjw.put_data(mjm, mjd, nworld=cells, **sizes)
ctrl_gpu = wp.array(np.ascontiguousarray(ctrl.transpose(1, 0, 2)), dtype=float)  # (nstep, world, nu)
for t in range(3):  # compile the kernels
    wp.copy(d.ctrl, ctrl_gpu[t]); mjw.step(m, d)
wp.synchronize()
d = mjw.put_data(mjm, mjd, nworld=cells, **sizes)
start = time.perf_counter()
for t in range(nstep):
    wp.copy(d.ctrl, ctrl_gpu[t])
    mjw.step(m, d)
wp.synchronize()
gpu_s = time.perf_counter() - start
gpu_angle = np.degrees(d.qpos.numpy()[:, cap])
diff = np.abs(gpu_angle - cpu_angle)
print(f"CPU ({os.cpu_count()} threads, mujoco.rollout): {cells / cpu_s:,.0f} rollouts/s ({cpu_s:.2f} s)")
print(f"GPU ({wp.get_device().name}, MuJoCo Warp): {cells / gpu_s:,.0f} rollouts/s ({gpu_s:.2f} s), "
      f"{gpu_s / cpu_s:.3f}x the CPU's time")
print(f"final cap angle, GPU - CPU: largest |difference| {diff.max():.3f} deg (cell {int(diff.argmax())}), "
      f"median {np.median(diff):.3f} deg; CPU angles {cpu_angle.min():+.1f}..{cpu_angle.max():+.1f} deg")
PY
