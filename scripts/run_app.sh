#!/usr/bin/env bash
# Start the Flexjoint app (http://localhost:8501).
# Usage: bash scripts/run_app.sh [extra streamlit arguments...]
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON="${PYTHON:-python3.11}"
command -v "$PYTHON" >/dev/null 2>&1 || PYTHON=python3

if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet -e '.[app,direct]'   # the app, with casadi for the second-method checks

if [ -f app.py ]; then
    exec .venv/bin/streamlit run app.py --server.headless true "$@"
fi
echo "app.py not found: solving the default preset with the command-line interface instead" >&2
exec .venv/bin/python -m flexjoint solve --preset table1_base
