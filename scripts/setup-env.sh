# Sourced by demo.sh and test.sh: a virtual environment in .venv with this package and its test
# tools installed (editable), and offscreen rendering through OSMesa for videos.
#
# Environment: PYTHON (default python3, >= 3.10), VENV (default <repo>/.venv), MUJOCO_GL (default
# osmesa). As root on Debian/Ubuntu, missing system packages (libosmesa6, python3-venv) are
# installed with apt-get (waiting up to APT_LOCK_TIMEOUT_S, default 600 s, for another install
# that holds the dpkg lock); otherwise the script says what to install.
#
# Sets REACTIVE_STEPPING_FIRST_RUN=1 when the compiled kernels were not cached yet (they are then
# compiled here, once; see the note it prints).

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PYTHON="${PYTHON:-python3}"
VENV="${VENV:-$ROOT/.venv}"
APT_LOCK_TIMEOUT_S="${APT_LOCK_TIMEOUT_S:-600}"

_can_apt() { [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; }
_apt_updated=0
_apt_get() {
    # Wait for the dpkg / apt locks instead of failing with exit 100 while another install runs.
    DEBIAN_FRONTEND=noninteractive apt-get -o "DPkg::Lock::Timeout=$APT_LOCK_TIMEOUT_S" "$@" </dev/null
}
_apt_install() {
    if [ "$_apt_updated" = 0 ]; then
        echo "setup: apt-get update (waits up to ${APT_LOCK_TIMEOUT_S} s if another install holds the lock)" >&2
        _apt_get update -qq
        _apt_updated=1
    fi
    echo "setup: apt-get install $*" >&2
    _apt_get install -y -qq "$@"
}

# Videos render offscreen with OSMesa (physics and plots do not need it). The library list is
# captured first and searched as a whole: 'ldconfig -p | grep -q' under 'set -o pipefail' fails
# at random when grep exits at its first match and ldconfig dies of SIGPIPE.
_shared_libs="$(ldconfig -p 2>/dev/null || true)"
if ! grep -q 'libOSMesa\.so' <<<"$_shared_libs"; then
    if _can_apt; then
        echo "setup: installing libosmesa6 (offscreen rendering for videos)" >&2
        _apt_install libosmesa6
    else
        echo "setup: warning: libOSMesa not found; videos need it (apt-get install libosmesa6)" >&2
    fi
fi
unset _shared_libs

if [ ! -x "$VENV/bin/python" ]; then
    echo "setup: creating the virtual environment $VENV" >&2
    if ! "$PYTHON" -m venv "$VENV" 2>/dev/null; then
        rm -rf "$VENV"
        if _can_apt; then
            echo "setup: installing python3-venv" >&2
            _apt_install python3-venv
            "$PYTHON" -m venv "$VENV"
        else
            echo "setup: error: '$PYTHON -m venv' failed; install python3-venv" >&2
            exit 1
        fi
    fi
fi

echo "setup: installing reactive-stepping[test] into $VENV (the first time: several minutes)" >&2
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -e "$ROOT[test,robots]"

export MUJOCO_GL="${MUJOCO_GL:-osmesa}"
export PATH="$VENV/bin:$PATH"

# The simulator bookkeeping kernels (sim/kernels.py) are compiled by numba on first use and cached (*.nbi / *.nbc beside
# the sources in __pycache__, or in NUMBA_CACHE_DIR). Without a cache, compile them now, with a
# short pushed run through every phase of a step, so that the first real run is not mostly
# compilation.
export REACTIVE_STEPPING_FIRST_RUN=0
_numba_cache="${NUMBA_CACHE_DIR:-$ROOT/src/reactive_stepping}"
if [ -z "$(find "$_numba_cache" -name '*.nbi' -print -quit 2>/dev/null)" ]; then
    REACTIVE_STEPPING_FIRST_RUN=1
    echo "setup: first run: compiling the simulator's kernels (numba, once; cached for later" \
        "runs; about a minute)" >&2
    "$VENV/bin/python" - <<'PY' >&2
from reactive_stepping.experiments.closed_loop import run_scenario
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.sim.disturbances import Push

run_scenario(Scenario(sim_time_s=0.8, pushes=(Push(140.0, 0.4, 0.0, 0.05),)))
PY
    echo "setup: note: compiled. A run's real-time factor counts the compilation of whatever" \
        "it still compiles the first time; later runs show the real figure." >&2
fi
unset _numba_cache
