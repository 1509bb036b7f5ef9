#!/usr/bin/env bash
# Run the test suite on the sourced workspace with DDS isolated to this run:
# a random ROS_DOMAIN_ID and discovery on localhost only.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( (RANDOM % 100) + 1 ))}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export MPLBACKEND=Agg
# Two cores and many processes: threaded BLAS only adds contention (and run-to-run noise).
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}" OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
echo "run_tests: ROS_DOMAIN_ID=$ROS_DOMAIN_ID (parallel worker k: the k-th next) ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE"
cd "$root"
exec python -m pytest "$@"
