#!/usr/bin/env bash
# issue 15 on one GPU: `rcast bench --suite discover` (100-row data sets, each run twice in a fresh process:
# cold with an empty persistent compilation cache, then warm), then the same on the GPU machine's CPU
# (JAX_PLATFORMS=cpu, 16 cores) as the reference in the same call. Run from the repository root on the device
# machine: `bash results/bench/gpu_discover.sh "$OUT"` (it sources .gpu/gpu_env.sh).
set -u
OUT=${1:-/tmp/rcast_discover_gpu}
mkdir -p "$OUT"
source .gpu/gpu_env.sh
{ nvidia-smi --query-gpu=name,memory.total --format=csv; python3 -c "import jax; print(jax.__version__, jax.devices())"; } \
    > "$OUT/gpu.txt" 2>&1
t0=$(date +%s)
timeout 330 python3 -m rcast_jax.cli.main bench --suite discover --discover-slips 5 --out "$OUT/discover_gpu" \
    > "$OUT/discover_gpu.log" 2>&1
echo "gpu rc=$? wall_s=$(( $(date +%s) - t0 ))" >> "$OUT/walls.txt"
t0=$(date +%s)
JAX_PLATFORMS=cpu timeout 200 python3 -m rcast_jax.cli.main bench --suite discover --discover-slips 5 \
    --out "$OUT/discover_hostcpu" > "$OUT/discover_hostcpu.log" 2>&1
echo "hostcpu rc=$? wall_s=$(( $(date +%s) - t0 ))" >> "$OUT/walls.txt"
