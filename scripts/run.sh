#!/usr/bin/env bash
# Sets everything up on a fresh machine and runs the main job: the paper's baseline on Simulation 1
# (figure-8), writing out/figure8/{trace.csv,metrics.json,*.png} and printing ours beside the paper's.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/bootstrap.sh
.venv/bin/tandemlift run "${1:-figure8}" --out "out/${1:-figure8}" "${@:2}"
