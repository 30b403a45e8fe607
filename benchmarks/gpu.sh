#!/usr/bin/env bash
# The GPU figure: MJX rollouts/s on this host's GPU beside native MuJoCo C on its CPU cores, in one
# run, with both engines' bare-step ceilings. On a fresh CUDA host, from the repository root:
#   bash benchmarks/gpu.sh            (writes runs/bench_gpu.json and runs/bench_gpu.txt)
set -euo pipefail
cd "$(dirname "$0")/.."

python3 -m venv .venv-gpu
. .venv-gpu/bin/activate
pip install -q -e ".[gpu]"

mkdir -p runs
{
  echo "== $(date -u +%FT%TZ) $(hostname)"
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
  echo "CPU: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2)"
  python -c "import jax; print('JAX devices:', jax.devices())"
  # mjx on the GPU and native on every CPU core, same process, same workloads
  # one timed call per size: a device session is 15 minutes, and native survivors at 16384 take
  # minutes on 16 cores
  mjxcpg bench --backends mjx,native --sizes 1024,4096,16384 --repeats 1 --out runs/bench_gpu.json
} 2>&1 | tee runs/bench_gpu.txt
