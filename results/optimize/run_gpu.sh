#!/usr/bin/env bash
# issue 13 on one GPU: the 10,000-variant sweep of rb_optimize's space and objective, then the optimiser with
# 256 starts in one batch, then the budget variant (8 of 256 screened). Run from the repository root on the
# device machine: `source .gpu/gpu_env.sh; bash results/optimize/run_gpu.sh "$OUT"`.
set -u
OUT=${1:-/tmp/rcast_opt_gpu}
mkdir -p "$OUT"
nvidia-smi --query-gpu=name,memory.total --format=csv > "$OUT/gpu.txt" 2>&1
python3 -c "import jax; print(jax.__version__, jax.devices())" >> "$OUT/gpu.txt" 2>&1
t0=$(date +%s.%N)
timeout 240 bash -c "source .gpu/gpu_env.sh; rcast sweep sweeps/rb_optimize_10k.toml --out '$OUT/sweep10k'" > "$OUT/sweep10k.log" 2>&1
t1=$(date +%s.%N)
timeout 290 bash -c "source .gpu/gpu_env.sh; rcast optimize sweeps/rb_optimize_10k.toml --out '$OUT/opt256' --sweep '$OUT/sweep10k'" > "$OUT/opt256.log" 2>&1
t2=$(date +%s.%N)
timeout 200 bash -c "source .gpu/gpu_env.sh; rcast optimize sweeps/rb_optimize_10k_budget.toml --out '$OUT/optbudget' --sweep '$OUT/sweep10k'" > "$OUT/optbudget.log" 2>&1
t3=$(date +%s.%N)
python3 -c "import json,sys; t=[float(x) for x in sys.argv[1:]]; json.dump({'sweep_wall_s': t[1]-t[0], 'opt256_wall_s': t[2]-t[1], 'optbudget_wall_s': t[3]-t[2]}, open('$OUT/walls.json','w'), indent=1)" $t0 $t1 $t2 $t3
rm -f "$OUT"/*/state.npz
