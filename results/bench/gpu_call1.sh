#!/usr/bin/env bash
# GPU call 1 of session 2026-12-16 (issue 12): rb_example sweep + rank end to end, then the bench suites.
# Run from the repo root on the device machine: bash results/bench/gpu_call1.sh  (everything in $O/call1.tgz)
source .gpu/gpu_env.sh
export RCAST_PROGRESS=1
O=/tmp/o1; rm -rf $O; mkdir -p $O/rbx $O/bench
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv > $O/rbx/gpu.txt 2>&1
T0=$(date +%s)
# 1. rb_example: sweep then rank, wall time end to end (fresh process each, compile included)
( set -o pipefail; timeout 420 /usr/bin/time -v bash -c "python3 -c 'import sys; from rcast_jax.cli.main import main; sys.exit(main())' \
    sweep sweeps/rb_example.toml --out /tmp/rbx && python3 -c 'import sys; from rcast_jax.cli.main import main; sys.exit(main())' \
    rank /tmp/rbx --out $O/rbx/report" ) > $O/rbx/log.txt 2>&1
echo "rb_example end to end: $(( $(date +%s) - T0 )) s" >> $O/rbx/log.txt
cp /tmp/rbx/manifest.json /tmp/rbx/timing.json $O/rbx/ 2>/dev/null
python3 - <<'PY' >> $O/rbx/log.txt 2>&1
import pyarrow.parquet as pq, numpy as np
t = pq.read_table("/tmp/rbx/results.parquet").to_pydict()
print("rows", len(t["variant_id"]), "valid", int(np.sum(t["valid"])))
for c in ("step_climb.max_step_over_diameter", "step_climb.reached_cap", "flat_drive.speed_m_s"):
    x = np.asarray(t[c], float); print(c, "nan", int(np.isnan(x).sum()), "mean", np.nanmean(x), "max", np.nanmax(x))
PY
tar czf $OUT/call1.tgz -C $O .
[ "$1" = "sweep-only" ] && exit 0
# 2. bench (kernel batches, testbed to 262144, a whole shard end to end, CPU baselines with the GPU held)
left=$(( 560 - ($(date +%s) - T0) ))
timeout $left bash -c "python3 -c 'import sys; from rcast_jax.cli.main import main; sys.exit(main())' bench \
    --suite rover,sweep,testbed,baselines --batch 8192,32768,131072 --testbed-batch 16384,65536,262144 --steps 200 \
    --sweep-variants 10000 --baseline-steps 2000 --cpu-batch 1024 --out $O/bench" > $O/bench/log.txt 2>&1
echo "bench rc $? total $(( $(date +%s) - T0 )) s" >> $O/bench/log.txt
tar czf $OUT/call1.tgz -C $O .
