#!/usr/bin/env bash
# Set up (.venv) and run the test suite. Extra arguments go to pytest (e.g. -k cli, -m "not slow").
set -euo pipefail
# shellcheck source=scripts/setup-env.sh
source "$(dirname "${BASH_SOURCE[0]}")/setup-env.sh"
cd "$ROOT"
python -m pytest -q "$@"
