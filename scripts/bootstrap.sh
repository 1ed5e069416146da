#!/usr/bin/env bash
# Sets up everything a fresh machine needs: the Rust build, a venv in .venv, the Python package
# (built by maturin from the Rust core) and its Python dependencies. Idempotent; safe to rerun.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
PY=${PYTHON:-python3}

if ! command -v cargo >/dev/null; then
    echo "bootstrap: cargo not found; install Rust (rustup) first" >&2
    exit 1
fi
if [ ! -x .venv/bin/python ]; then
    echo "bootstrap: creating .venv"
    "$PY" -m venv .venv
fi
# shellcheck disable=SC1091
source .venv/bin/activate
export VIRTUAL_ENV="$ROOT/.venv"

stamp=.venv/.requirements-stamp
if [ ! -f "$stamp" ] || [ requirements.txt -nt "$stamp" ]; then
    echo "bootstrap: installing Python requirements"
    python -m pip install --quiet --upgrade pip
    python -m pip install --quiet -r requirements.txt
    touch "$stamp"
fi

# A target folder of its own: alternating cargo and maturin builds in one folder rebuilds pyo3.
echo "bootstrap: building the Rust core into the venv (maturin develop --release)"
CARGO_TARGET_DIR="$ROOT/target-py" maturin develop --release --quiet
echo "bootstrap: ready (.venv/bin/tandemlift)"
