#!/usr/bin/env bash
# The DEME comparison in device calls on one warm GPU machine, once /root/venv has Warp
# (.device/device-install.sh) and DEME (install_deme.sh, its two calls): README.md beside this file.
# Each stage is bounded so a call fits its time (BUDGET s, default 540); STAGE picks what runs:
#   beds    our World settles each size's lattice to rest (bed_rate --engine settle) into /root/beds
#   bed     ours, then DEME, timed from those beds (resting and stirred), and the comparison table
#   terra   the plate-sinkage and wheel measurements, ours then DEME, --quick first (DEME's JIT)
# Usage, from the project root on the GPU machine:
#   STAGE="beds bed" OUT=$OUT bash impetus_ros/bench/peers/offline/gpu_deme.sh
set -u
PY=${PY:-/root/venv/bin/python}
OUT=${OUT:-/tmp}
SIZES=${SIZES:-10000 100000 1000000}
BEDS=${BEDS:-/root/beds}  # the beds stay on the machine (a 1M bed is 24 MB)
export PYTHONUNBUFFERED=1 PYTHONPATH=$PWD DEME_PERSISTENT_JITIFY_CACHE=${DEME_PERSISTENT_JITIFY_CACHE:-/root/deme_jitify.cache}
start=$(date +%s); budget=${BUDGET:-540}
left() { echo $(( budget - ($(date +%s) - start) )); }
run() { local t; t=$(left); [ "$t" -lt 20 ] && { echo "skip (budget): $*"; return; }
        echo "== $* (left ${t}s)"; timeout "$t" "$@" 2>&1 | grep -v "^Module \|^Warp\|^   "; }
command -v nvidia-smi > /dev/null && nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv
for stage in ${STAGE:-beds bed}; do
  case $stage in
    beds)  run $PY -m impetus_ros.bench.peers.bed_rate --engine settle --sizes $SIZES --out $BEDS ;;
    bed)   run $PY -m impetus_ros.bench.peers.bed_rate --engine ours --sizes $SIZES --beds $BEDS --out $OUT
           run $PY -m impetus_ros.bench.peers.bed_rate --engine deme --sizes $SIZES --beds $BEDS --out $OUT
           run $PY -m impetus_ros.bench.peers.bed_rate --compare $OUT ;;
    terra) run $PY -m impetus_ros.bench.terramechanics --device cuda --quick --out $OUT
           run $PY -m impetus_ros.bench.peers.deme_terramechanics --quick --out $OUT ;;
    *)     echo "gpu_deme.sh: unknown stage $stage (beds, bed, terra)"; exit 2 ;;
  esac
done
