#!/usr/bin/env bash
# The GPU figures the open goals ask for, in one run on one card, each stage bounded so the whole
# fits a time budget (BUDGET s, default 330):
#   contact-history cost: BASE's tree (5a09b35, before history) against this one at 1M spheres
#   sensors (bench/sensors.py), saved worlds at 1M and the CPU <-> CUDA continuation (snapshot_io)
#   capacity: CAPACITY spheres (default 100M) resting and stepping, with the memory they take
# Usage, from the project root, with a Python that has warp:
#   git archive 5a09b35 | tar -x -C /tmp/base
#   BASE=/tmp/base PY=python bash impetus_ros/bench/gpu_suite.sh | tee gpu_suite.log
set -u
PY=${PY:-python}
BASE=${BASE:?"a tree of the commit to compare with (git archive 5a09b35 | tar -x -C DIR)"}
HEAD=${HEAD_TREE:-$PWD}
export PYTHONUNBUFFERED=1
start=$(date +%s); budget=${BUDGET:-330}
left() { echo $(( budget - ($(date +%s) - start) )); }
run() { local t; t=$(left); [ "$t" -lt 20 ] && { echo "skip (budget): $*"; return; }
        echo "== $* (left ${t}s)"; timeout "$t" "$@" 2>&1 | grep -v "^Module \|^Warp\|^   "; }
command -v nvidia-smi > /dev/null && nvidia-smi --query-gpu=name,memory.total,memory.free,driver_version --format=csv
BENCH=$HEAD/impetus_ros/bench/commit_rate.py
# each case compiles a kernel of its own on a cold cache (tens of seconds): BASE_CASES / HEAD_CASES trim
N=${N:-1000000}  # the size of the cost, sensor and saved-world figures (smaller: a quick check on the CPU)
run env PYTHONPATH=$BASE $PY $BENCH base $N --cases ${BASE_CASES:-pile tilted} --steps 512
run env PYTHONPATH=$HEAD $PY $BENCH head $N --cases ${HEAD_CASES:-pile tilted tilted_rolling rolling two_materials} --steps 512
run env PYTHONPATH=$HEAD $PY -m impetus_ros.bench.sensors --sizes $(( N / 10 )) $N --repeats 10
run env PYTHONPATH=$HEAD $PY -m impetus_ros.bench.snapshot_io --sizes $N --cross 20000
run env PYTHONPATH=$HEAD $PY $BENCH head ${CAPACITY:-100000000} --cases pile --steps 64
run env PYTHONPATH=$HEAD $PY $BENCH head $N --cases hertz hertz_rolling --steps 512
