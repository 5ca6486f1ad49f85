# Sourced by demo.sh and test.sh: a virtual environment in .venv with this package and its test
# tools installed (editable), and offscreen rendering through OSMesa for videos.
#
# Environment: PYTHON (default python3, >= 3.10), VENV (default <repo>/.venv), MUJOCO_GL (default
# osmesa). As root on Debian/Ubuntu, missing system packages (libosmesa6, python3-venv) are
# installed with apt-get; otherwise the script says what to install.

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PYTHON="${PYTHON:-python3}"
VENV="${VENV:-$ROOT/.venv}"

_can_apt() { [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; }
_apt_updated=0
_apt_install() {
    if [ "$_apt_updated" = 0 ]; then
        apt-get update -qq
        _apt_updated=1
    fi
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" </dev/null
}

# Videos render offscreen with OSMesa (physics and plots do not need it).
if ! ldconfig -p 2>/dev/null | grep -q 'libOSMesa\.so'; then
    if _can_apt; then
        echo "setup: installing libosmesa6 (offscreen rendering for videos)" >&2
        _apt_install libosmesa6
    else
        echo "setup: warning: libOSMesa not found; videos need it (apt-get install libosmesa6)" >&2
    fi
fi

if [ ! -x "$VENV/bin/python" ]; then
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

echo "setup: installing reactive-stepping[test] into $VENV" >&2
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -e "$ROOT[test,robots]"

export MUJOCO_GL="${MUJOCO_GL:-osmesa}"
export PATH="$VENV/bin:$PATH"
