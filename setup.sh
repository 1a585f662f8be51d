#!/bin/sh
# octonav set-up and jobs on a fresh Debian 12 machine with Python 3.11:
#   ./setup.sh demo [options]   install, then run `octonav demo`
#   ./setup.sh test [pytest options]   install (with the peers the tests compare against,
#                               the `bench` extra), then run the whole test suite
#   ./setup.sh bench            install with the benchmark peers, then run benchmarks/
#   ./setup.sh venv             install only
# It installs the system libraries Open3D needs when they are missing, makes a virtual
# environment in .venv (Debian's Python refuses pip outside one) and installs octonav into it.
set -eu
cd "$(dirname "$0")"
PY=${PYTHON:-python3}
VENV=${VENV:-.venv}

as_root() {
    if [ "$(id -u)" = 0 ]; then "$@"; else sudo "$@"; fi
}

system_libraries() {
    command -v dpkg >/dev/null 2>&1 || return 0
    missing=""
    for pkg in libusb-1.0-0 libgl1 libegl1; do
        dpkg -s "$pkg" >/dev/null 2>&1 || missing="$missing $pkg"
    done
    "$PY" -c "import ensurepip, venv" 2>/dev/null || missing="$missing python3-venv"
    if [ -n "$missing" ]; then
        echo "setup: installing system packages:$missing"
        as_root apt-get update -qq
        # shellcheck disable=SC2086
        as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing
    fi
}

venv() {
    system_libraries
    stamp="$VENV/.installed-$1"
    if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
        [ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
        "$VENV/bin/pip" install -q --upgrade pip
        "$VENV/bin/pip" install -q -e ".[$1]"
        # ouster-sdk 1.0 pins rosbags==0.9.23 (octonav needs >= 0.10; the SDK's bag reader works
        # with 0.11): install it without its pins, then the few of its dependencies it imports.
        "$VENV/bin/pip" install -q --no-deps "ouster-sdk==1.0.1"
        "$VENV/bin/pip" install -q "more-itertools>=8.6" "prettytable>=2.1" "laspy>=2.5,<3" \
            "threadpoolctl>=3.5" "zeroconf>=0.150" requests Pillow
        touch "$stamp"
    fi
}

job=${1:-}
[ $# -gt 0 ] && shift
case "$job" in
    demo) venv test; exec "$VENV/bin/octonav" demo "$@" ;;
    test) venv "test,bench"; exec "$VENV/bin/python" -m pytest "$@" ;;
    bench)
        venv "test,bench"
        for b in benchmarks/*.py; do "$VENV/bin/python" "$b" "$@"; done ;;
    venv) venv "test,bench" ;;
    *) echo "usage: ./setup.sh demo|test|bench|venv [options]" >&2; exit 2 ;;
esac
