#!/usr/bin/env bash
# Check the core package alone: a venv with `pip install -e .` (no extras) must not bring
# Streamlit, and the command line must solve the default preset there.
# Usage: bash scripts/check_core.sh   (the venv is .venv-core, git-ignored; FLEXJOINT_CORE_VENV
# chooses another folder)
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON="${PYTHON:-python3.11}"
command -v "$PYTHON" >/dev/null 2>&1 || PYTHON=python3
VENV="${FLEXJOINT_CORE_VENV:-.venv-core}"

if [ ! -x "$VENV/bin/python" ]; then
    "$PYTHON" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet -e .

for module in streamlit altair pandas vl_convert; do
    if "$VENV/bin/python" -c "import $module" 2>/dev/null; then
        echo "check_core: the core install brings $module; it belongs to the 'app' extra" >&2
        exit 1
    fi
done

# a temporary user-presets folder: the check neither reads nor writes the user's own presets
FLEXJOINT_USER_PRESETS="$(mktemp -d)"
export FLEXJOINT_USER_PRESETS
trap 'rm -rf "$FLEXJOINT_USER_PRESETS"' EXIT
"$VENV/bin/python" -m flexjoint solve --preset table1_base
echo "check_core: the core install has no app dependencies and solves table1_base"
