#!/usr/bin/env bash
# Set up (.venv) and run the test suite, one pytest worker per core (pytest-xdist; PYTEST_WORKERS
# overrides, 0 runs in this process). Extra arguments go to pytest (e.g. -k cli, -m "not slow").
set -euo pipefail
# shellcheck source=scripts/setup-env.sh
source "$(dirname "${BASH_SOURCE[0]}")/setup-env.sh"
cd "$ROOT"
python -m pytest -q -n "${PYTEST_WORKERS:-auto}" "$@"
