#!/usr/bin/env bash
# Set up (.venv) and run the push-recovery demo: the paper's diagonal push (its Fig. 10), 120 N for
# 0.5 s toward the robot's front-left, on the bundled humanoid under the reactive stepping
# controller, which yields to it with a step. Writes into ./out:
#   out/push.json  the run's summary (fell, survived, recovered, settle time, final trunk and
#                  pelvis tilt, steps, step lengths, foot events, impulse, Δv, ...)
#   out/push.png   CoM, CoP and desired-CoP traces, trunk and pelvis tilt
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
settle = "-" if r["settle_time_s"] is None else f"{r['settle_time_s']:.2f} s"
print(
    f"push {r['impulse']:.0f} N·s (Δv {r['delta_v']:.2f} m/s), controller {r['controller']}: "
    f"fell {r['fell']}, survived {r['survived']}, recovered {r['recovered']} (upright again; "
    f"settle time {settle}, final trunk tilt {r['final_trunk_tilt_deg']:.0f}°), steps {steps}; "
    f"simulated {r['sim_time']:.2f} s at {r['real_time_factor']:.2f}× real time "
    "(rendering the video included; without --video it runs several times faster)"
)
PY
if [ "${REACTIVE_STEPPING_FIRST_RUN:-0}" = 1 ]; then
    echo "note: first run on this machine: the real-time factor above may include one-time" \
        "compilation (numba, cached from now on); the next run shows the real figure"
fi
echo "outputs: $ROOT/out/push.json  $ROOT/out/push.png  $ROOT/out/push.mp4"
