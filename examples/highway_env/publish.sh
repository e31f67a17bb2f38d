#!/usr/bin/env bash
# The published measurements of policies/highway_her_sac.zip through advtest's highway-env
# bridge, from a clean checkout (each step refuses a dirty tree), into reports/highway/:
#   study/       advtest's study conditions (nominal, and adjacent_exit with random /
#                scripted-exit / zero-sum / safe adversaries), EPISODES each;
#   unattacked/  adjacent_exit with its adversaries braking (no adversary), EPISODES;
#   family/      four lot-family members, EPISODES each, no adversary;
#   curvature/   nominal and adjacent_exit (no adversary) with ADVTEST_HIGHWAY_STEERING=curvature;
#   open_lot/, open_lot_curvature/  examples/highway_env/scenarios/open_lot.yaml (nominal with a
#                20 m aisle, no parked car), both steering maps;
#   variants.*   the policy in highway-env itself with one of advtest's differences at a time;
#   summary.*    what the advtest episodes ended in (from their records; after the runs).
# Usage: examples/highway_env/publish.sh [all|runs|open_lot|variants|summary] [EPISODES]
#        [VARIANT_EPISODES]
# (defaults: all, 200, 100). `runs` and `variants` are independent (may run side by side).
set -euo pipefail
cd "$(dirname "$0")/../.."
PART=${1:-all}
EPISODES=${2:-200}
VARIANT_EPISODES=${3:-100}
export ADVTEST_HIGHWAY_POLICY=policies/highway_her_sac.zip OPENBLAS_NUM_THREADS=1
export ADVTEST_PROGRESS=plain PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
VICTIM=advtest.bridges.highway:make_policy
RUN=(nice -n 10 python -m advtest.cli)
COMMON=(--victim "$VICTIM" --episodes "$EPISODES" --workers 1 --no-progress)

runs() {
    "${RUN[@]}" study "${COMMON[@]}" --publish-to reports/highway/study
    "${RUN[@]}" family "${COMMON[@]}" --family scenarios --member adjacent_exit \
        --publish-to reports/highway/unattacked
    "${RUN[@]}" family "${COMMON[@]}" --member wide_slots --member narrow_aisle \
        --member east_start --member south_standard --publish-to reports/highway/family
    ADVTEST_HIGHWAY_STEERING=curvature "${RUN[@]}" family "${COMMON[@]}" --family scenarios \
        --member nominal --member adjacent_exit --publish-to reports/highway/curvature
    open_lot
}
open_lot() {
    "${RUN[@]}" family "${COMMON[@]}" --family examples/highway_env/scenarios \
        --publish-to reports/highway/open_lot
    ADVTEST_HIGHWAY_STEERING=curvature "${RUN[@]}" family "${COMMON[@]}" \
        --family examples/highway_env/scenarios --publish-to reports/highway/open_lot_curvature
}
variants() {
    nice -n 10 python examples/highway_env/variants.py --episodes "$VARIANT_EPISODES" --publish
}
summary() {
    nice -n 10 python examples/highway_env/summary.py --publish
}
case "$PART" in
    all) runs; variants; summary ;;
    runs|open_lot|variants|summary) "$PART" ;;
    *) echo "usage: $0 [all|runs|open_lot|variants|summary] [EPISODES] [VARIANT_EPISODES]" >&2; exit 2 ;;
esac
