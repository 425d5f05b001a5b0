#!/bin/bash
# Verdict re-run: clamps min_px 3, max_px 100 (few radii decided by clamps) vs defaults.
cd /work/main
B=./target/release/icpreview
out=/tmp/verdict/results.csv
echo "scene,weighting,param,max_px,seconds,relmse,records,at_min,at_max" > $out
run() { # scene ref w p mx
  local sc=$1 ref=$2 w=$3 p=$4 mx=$5 tag=$(basename $1 .toml)_$3_$4_$5
  local flag="--k $p"; [ $w = ward ] && flag="--accuracy $p"
  local log=$($B render $sc --ic on --spp 16 --weighting $w $flag --max-px $mx -o /tmp/verdict/$tag.exr --records /tmp/verdict/$tag.csv 2>&1)
  local secs=$(echo "$log" | grep -oP 'in \K[0-9.]+(?=s:)')
  local rel=$($B compare /tmp/verdict/$tag.exr $ref --json | python3 -c "import json,sys; print(json.load(sys.stdin)['relmse'])")
  local frac=$(python3 - <<PY
import csv
rows=list(csv.DictReader(open('/tmp/verdict/$tag.csv')))
k=[float(r['radius'])/float(r['pixel_size']) for r in rows]
print(len(rows), f"{sum(1 for x in k if x<=3.003)/len(k):.3f}", f"{sum(1 for x in k if x>=$mx*0.999)/len(k):.3f}", sep=',')
PY
)
  echo "$sc,$w,$p,$mx,$secs,$rel,$frac" >> $out
}
for sc in "scenes/cornell-box.toml references/cornell-box/full_256.exr" "scenes/sibenik-200x150.toml references/sibenik/full_200x150.exr"; do
  set -- $sc
  for mx in 20 100; do
    for p in 1.5 1 2.5; do run $1 $2 tl $p $mx; run $1 $2 hessian $p $mx; done
    for p in 0.6 0.4; do run $1 $2 ward $p $mx; done
  done
done
echo done >> $out
