import sys, json, time
import jax; jax.config.update("jax_enable_x64", True)
sys.path.insert(0, '.')
from tests.test_discovery import _hidden, CASES
from rcast_jax.discovery.workflow import discover_many
from rcast_jax.terramechanics import load_soil
for seed in map(int, sys.argv[1].split(',')):
    t=time.time()
    res=discover_many(_hidden(seed), load_soil("dry_sand"))
    ok=0; rows=[]
    for case,r in zip(CASES,res):
        good = set(r.selected_effects)==set(case) and r.numerics["ok"]
        ok+=good
        rows.append(dict(hidden=list(case), named=r.selected_effects, gap_before=r.gap_before, gap_after=r.gap_after, ok=good))
        print(seed, case, '->', r.selected_effects, round(r.gap_before,2), round(r.gap_after,2), 'OK' if good else 'MISS', flush=True)
    print(f'seed {seed}: {ok}/{len(CASES)} in {time.time()-t:.0f} s', flush=True)
    json.dump(dict(seed=seed, ok=ok, n=len(CASES), wall_s=time.time()-t, cases=rows), open(f'/tmp/sx/seed{seed}.json','w'), indent=1)
