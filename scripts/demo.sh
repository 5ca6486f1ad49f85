#!/usr/bin/env bash
# Set up (.venv) and run the push-recovery demo: the paper's diagonal push (its Fig. 10), 120 N for
# 0.5 s toward the robot's front-left, on the bundled humanoid under the reactive stepping
# controller, which yields to it with a step. Writes into ./out:
#   out/push.json  the run's summary (fell, recovered, steps, step lengths, impulse, Δv, ...)
#   out/push.png   CoM, CoP and desired-CoP traces
#   out/push.mp4   an offscreen video
# Extra arguments are passed to 'reactive-stepping push' (e.g. --controller postural, which falls).
set -euo pipefail
# shellcheck source=scripts/setup-env.sh
source "$(dirname "${BASH_SOURCE[0]}")/setup-env.sh"
cd "$ROOT"
mkdir -p out
tmp="$(mktemp out/.push-XXXXXX.json)"
trap 'rm -f "$tmp"' EXIT
reactive-stepping push --force 120 --duration 0.5 --direction 45 --sim-time 4 \
    --json --plot out/push.png --video out/push.mp4 "$@" >"$tmp"
chmod 0644 "$tmp"
mv "$tmp" out/push.json
python - out/push.json <<'PY'
import json
import sys

r = json.load(open(sys.argv[1]))
lengths = ", ".join(f"{x:.2f}" for x in r["step_lengths"])
steps = f"{r['steps']} ({lengths} m)" if lengths else str(r["steps"])
print(
    f"push {r['impulse']:.0f} N·s (Δv {r['delta_v']:.2f} m/s), controller {r['controller']}: "
    f"fell {r['fell']}, recovered {r['recovered']}, steps {steps}; "
    f"simulated {r['sim_time']:.2f} s at {r['real_time_factor']:.2f}× real time"
)
PY
echo "outputs: $ROOT/out/push.json  $ROOT/out/push.png  $ROOT/out/push.mp4"
