#!/usr/bin/env bash
# GPU check for sweeps, for a machine with an NVIDIA GPU (the project itself never needs one).
# It installs gist-sim with the [sweep,warp] extras (pyarrow, Ray, mujoco-warp, warp-lang), then
# runs the same replay cells through the package's two backends, `--backend warp` (MuJoCo Warp on
# the GPU: one world per cell, one launch per kernel per step) and `--backend local` (MuJoCo C,
# `gist_sim.sim.Simulator` on every core), and prints rollouts per second for both and the largest
# difference in final cap angle (`python scripts/bench_sweep.py --warp cuda`, which does the work).
#
#     bash scripts/device_check.sh                          # 1024 cells of 600 steps; CELLS=4096 for more
#     NCONMAX=64 NJMAX=128 bash scripts/device_check.sh     # if MJWarp reports an overflow
#
# The cells: generated demonstrations (demonstrator seeds 0..CELLS-1, cap 3 trial 1) replayed on the
# 55 mm cap with the size law's travels and pre-grasp, so every world runs its own control sequence
# on one model. Needs PyPI (or a wheel cache: PIP_FIND_LINKS=DIR). The first MJWarp run compiles its
# kernels (minutes; cached in ~/.cache/warp).
set -euo pipefail
cd "$(dirname "$0")/.."
python="${PYTHON:-python3}"
export MUJOCO_GL="${MUJOCO_GL:-egl}"

nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader || {
    echo "device_check: no NVIDIA GPU here (nvidia-smi failed)" >&2; exit 2; }
"$python" -m pip install -q -c constraints.txt -e '.[sweep,warp]' || {
    echo "device_check: could not install gist-sim[sweep,warp] (no PyPI? set PIP_FIND_LINKS)" >&2; exit 2; }

args=(--warp cuda --warp-cells "${CELLS:-1024}")
[[ -n "${NCONMAX:-}" ]] && args+=(--nconmax "$NCONMAX")
[[ -n "${NJMAX:-}" ]] && args+=(--njmax "$NJMAX")
"$python" -c 'import mujoco, mujoco_warp, warp; print(f"mujoco {mujoco.__version__}, mujoco_warp '\
'{mujoco_warp.__version__}, warp {warp.__version__}")'
"$python" scripts/bench_sweep.py "${args[@]}"
