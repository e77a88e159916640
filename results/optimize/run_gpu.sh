#!/usr/bin/env bash
# issue 13 on one GPU: the 10,000-variant sweep of rb_optimize's space and objective, then the optimiser with
# 256 starts in one batch, then the budget variant (8 of 256 screened). Run from the repository root on the
# device machine: `bash results/optimize/run_gpu.sh "$OUT"` (it sources .gpu/gpu_env.sh). Every stage is under
# `timeout` and appends its wall time to walls.txt, so a call that runs out of time still returns what ran.
set -u
OUT=${1:-/tmp/rcast_opt_gpu}
mkdir -p "$OUT"
source .gpu/gpu_env.sh
export RCAST_COMPILE_CACHE=0   # cold compiles: the wall times include them
{ nvidia-smi --query-gpu=name,memory.total --format=csv; python3 -c "import jax; print(jax.__version__, jax.devices())"; } \
    > "$OUT/gpu.txt" 2>&1
stage() {  # name, timeout, rcast arguments...
    local name=$1 limit=$2; shift 2
    local t0=$(date +%s.%N)
    timeout "$limit" python3 -m rcast_jax.cli.main "$@" > "$OUT/$name.log" 2>&1
    local rc=$?
    echo "$name rc=$rc wall_s=$(python3 -c "import sys; print(round(float(sys.argv[2]) - float(sys.argv[1]), 1))" "$t0" "$(date +%s.%N)")" >> "$OUT/walls.txt"
}
stage sweep10k 110 sweep sweeps/rb_optimize_10k.toml --out "$OUT/sweep10k"
stage opt256 200 optimize sweeps/rb_optimize_10k.toml --out "$OUT/opt256" --sweep "$OUT/sweep10k"
stage optbudget 120 optimize sweeps/rb_optimize_10k_budget.toml --out "$OUT/optbudget" --sweep "$OUT/sweep10k"
rm -f "$OUT"/*/state.npz
rm -rf "$OUT/sweep10k/shards"
