#!/usr/bin/env bash
# Install checks of issue 17, item 6 (takes minutes: not part of the pytest run).
#
#   bash tests/install_check.sh            # both checks
#   bash tests/install_check.sh wheel      # 1 only
#   bash tests/install_check.sh nocompiler # 2 only
#
# 1. wheel:      `pip install .` (not editable) into a fresh virtualenv, then
#                `flexarm reproduce --out r` from another folder: it must run and
#                use the compiled kernel.
# 2. nocompiler: the same install with no working C++ compiler (CC and CXX point
#                at /bin/false): the install must succeed, importing flexarm must
#                warn that the kernel is unavailable, and reproduce must run on the
#                Python path.
# Each prints its timings; the script exits non-zero on the first failed check.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
which=${1:-all}
work=$(mktemp -d /tmp/flexarm-install-check.XXXXXX)
trap 'rm -rf "$work"' EXIT

fresh_venv() {  # $1: folder
    python -m venv "$1"
    "$1/bin/python" -m pip install --quiet --upgrade pip
}

check_wheel() {
    local venv="$work/wheel-venv" t0 t1
    fresh_venv "$venv"
    t0=$(date +%s)
    "$venv/bin/python" -m pip install --quiet "$repo"
    t1=$(date +%s)
    echo "wheel: pip install . took $((t1 - t0)) s"
    mkdir -p "$work/elsewhere"
    (cd "$work/elsewhere" && "$venv/bin/python" -W error::UserWarning -c \
        "import flexarm.kernel as k; assert k.AVAILABLE, k.UNAVAILABLE_REASON; print('wheel: kernel available:', k.__file__)")
    (cd "$work/elsewhere" && "$venv/bin/flexarm" reproduce --out r --quiet)
    test -s "$work/elsewhere/r/paper.csv"
    echo "wheel: flexarm reproduce wrote $(ls "$work/elsewhere/r" | tr '\n' ' ')"
}

check_nocompiler() {
    local venv="$work/nocc-venv" t0 t1 log="$work/nocc.log"
    fresh_venv "$venv"
    t0=$(date +%s)
    CC=/bin/false CXX=/bin/false "$venv/bin/python" -m pip install --quiet "$repo"
    t1=$(date +%s)
    echo "nocompiler: pip install . (CC=CXX=/bin/false) succeeded in $((t1 - t0)) s"
    mkdir -p "$work/elsewhere2"
    if ! (cd "$work/elsewhere2" && "$venv/bin/python" -c \
        "import flexarm.kernel as k; assert not k.AVAILABLE, k.__file__; print('nocompiler: AVAILABLE =', k.AVAILABLE)") 2> "$log"; then
        cat "$log"; echo "nocompiler: the import failed or found a kernel"; exit 1
    fi
    grep -q "compiled kernel is unavailable" "$log" || { cat "$log"; echo "nocompiler: no warning"; exit 1; }
    echo "nocompiler: import warns: $(grep -m1 -o "flexarm.s compiled kernel is unavailable.*" "$log")"
    (cd "$work/elsewhere2" && "$venv/bin/flexarm" reproduce --out r --quiet 2>/dev/null)
    test -s "$work/elsewhere2/r/paper.csv"
    echo "nocompiler: flexarm reproduce ran on the Python path"
}

case "$which" in
    wheel) check_wheel ;;
    nocompiler) check_nocompiler ;;
    all) check_wheel; check_nocompiler ;;
    *) echo "usage: $0 [wheel|nocompiler|all]" >&2; exit 2 ;;
esac
echo "install checks passed"
