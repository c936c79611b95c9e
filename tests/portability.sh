#!/usr/bin/env bash
# Run the test suite under other floating-point environments (issue 17).
#
#   tests/portability.sh [--quick] [--env NAME]... [--list] [-- PYTEST_ARGS...]
#
# Each environment runs `python -m pytest -q -p no:cacheprovider` (the whole
# suite, or with --quick only its numerics-heavy modules, QUICK below) in a
# fresh process with one setting changed. Before the tests, a probe checks that
# the setting took effect (NumPy's SIMD dispatch, OpenBLAS's core name,
# flexarm's physics path); a setting that did not take effect counts as a
# failure. At the end a table gives environment -> passed/failed/errors/skipped;
# the exit status is non-zero if any environment failed.
#
# A test that cannot pass in one of these environments is a defect of the test
# (or of the code), not of the environment. Run from the repository root.
set -uo pipefail

# The whole script is one function, parsed before it runs: editing this file while
# a run is under way (bash reads scripts as it goes) cannot change that run.
main() {

if [[ ! -f pyproject.toml || ! -d tests || ! -d flexarm ]]; then
    echo "portability.sh: run it from the repository root (where pyproject.toml is)" >&2
    exit 2
fi

PYTEST=(python -m pytest -q -p no:cacheprovider)

# The numerics-heavy modules: FD checks, kernel vs Python, eigen solvers,
# KKT/LM solves, closed forms against BLAS/Eigen products.
QUICK=(
    tests/test_linearize.py tests/test_grasp.py tests/test_kernel.py
    tests/test_dynamics.py tests/test_modes.py tests/test_mechanics.py
    tests/test_link_chains.py tests/test_discretize.py tests/test_contact.py
    tests/test_compliant.py tests/test_kkt.py tests/test_integrator.py
    tests/test_beam_theory.py tests/test_linear_plant.py tests/test_workspace.py
    tests/test_hybrid.py tests/test_gravity_compensation.py tests/test_model.py
    tests/test_sample_loop.py tests/test_scenario.py tests/test_row_certificate.py
)

# name | environment assignment(s) | what the probe must show
ENVS=(
    "default||"
    "npy-no-avx512|NPY_DISABLE_CPU_FEATURES=X86_V4 AVX512_ICL AVX512_SPR|npy-off:X86_V4 AVX512_ICL AVX512_SPR"
    "npy-baseline|NPY_DISABLE_CPU_FEATURES=X86_V3 X86_V4 AVX512_ICL AVX512_SPR|npy-off:X86_V3 X86_V4 AVX512_ICL AVX512_SPR"
    "openblas-haswell|OPENBLAS_CORETYPE=Haswell|blas:Haswell"
    "openblas-sandybridge|OPENBLAS_CORETYPE=SandyBridge|blas:SandyBridge"
    "openblas-prescott|OPENBLAS_CORETYPE=Prescott|blas:Prescott"
    "kernel-python|FLEXARM_KERNEL=python|kernel:python"
)

usage() {
    sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'
    echo "Environments:"
    for e in "${ENVS[@]}"; do
        IFS='|' read -r name assign _ <<<"$e"
        printf '  %-22s %s\n' "$name" "${assign:-(nothing changed)}"
    done
}

quick=0
selected=()
extra=()
while [[ $# -gt 0 ]]; do
    case "$1" in
        --quick) quick=1 ;;
        --env)
            [[ $# -ge 2 ]] || { echo "portability.sh: --env needs a NAME (see --list)" >&2; exit 2; }
            selected+=("$2"); shift ;;
        --env=*) selected+=("${1#--env=}") ;;
        --list|-h|--help) usage; exit 0 ;;
        --) shift; extra=("$@"); break ;;
        *) echo "portability.sh: unknown option '$1' (expected --quick, --env NAME, --list, -- PYTEST_ARGS)" >&2; exit 2 ;;
    esac
    shift
done

known=" "
for e in "${ENVS[@]}"; do known+="${e%%|*} "; done
for s in "${selected[@]+"${selected[@]}"}"; do
    if [[ "$known" != *" $s "* ]]; then
        echo "portability.sh: unknown environment '$s'; expected one of:$known" >&2
        exit 2
    fi
done

targets=()
if [[ $quick -eq 1 ]]; then targets=("${QUICK[@]}"); fi

export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
logdir="${PORTABILITY_LOGDIR:-$(mktemp -d "${TMPDIR:-/tmp}/flexarm-portability.XXXXXX")}"
mkdir -p "$logdir"

# The probe prints one line "numpy=<dispatch found> blas=<core name> kernel=<path>".
probe_py="$logdir/probe.py"
cat >"$probe_py" <<'EOF'
import ctypes, glob, os
import numpy
from numpy._core import _multiarray_umath as mu

found = [k for k in mu.__cpu_dispatch__ if mu.__cpu_features__.get(k)]
core = "unknown"
dirs = [os.path.join(os.path.dirname(numpy.__file__), "..", "numpy.libs")]
try:
    import scipy

    dirs.append(os.path.join(os.path.dirname(scipy.__file__), "..", "scipy.libs"))
except ImportError:
    pass
names = []
for d in dirs:
    for lib in sorted(glob.glob(os.path.join(d, "lib*openblas*.so*"))):
        L = ctypes.CDLL(lib)
        for sym in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename",
                    "openblas_get_corename64_", "openblas_get_corename"):
            f = getattr(L, sym, None)
            if f is not None:
                f.restype = ctypes.c_char_p
                names.append(f().decode().strip())
                break
if names:
    core = ",".join(sorted(set(names)))
from flexarm.kernel_path import use_kernel

print(f"numpy={'+'.join(found) or 'baseline'} blas={core} "
      f"kernel={'compiled' if use_kernel() else 'python'}")
EOF

# Whether the probe line $1 shows the expectation $2 (given the default line $3).
check() {
    local line="$1" want="$2" default="$3"
    case "$want" in
        "") return 0 ;;
        npy-off:*)
            local feat numpy_found="${line#numpy=}"
            numpy_found="${numpy_found%% *}"
            for feat in ${want#npy-off:}; do
                [[ "+$numpy_found+" == *"+$feat+"* ]] && return 1
            done
            return 0 ;;
        blas:*)
            local core="${line#*blas=}" req="${want#blas:}" dcore="${default#*blas=}"
            core="${core%% *}"; dcore="${dcore%% *}"
            # Some builds map an old core to a neighbour (Prescott -> Katmai):
            # it took effect if the name is the one asked for or differs from the default.
            [[ "${core,,}" == "${req,,}" ]] && return 0
            [[ "$core" != unknown && "$core" != "$dcore" ]] && return 0
            return 1 ;;
        kernel:*) [[ "$line" == *"kernel=${want#kernel:}"* ]] ;;
    esac
}

default_probe="$(python "$probe_py" 2>/dev/null)" || default_probe="probe failed"
echo "machine default: $default_probe"
echo "logs: $logdir"

# count WORD: the number before WORD in $summary (0 if absent).
count() {
    local n
    n="$(grep -oE "[0-9]+ $1" <<<"$summary" | grep -oE '^[0-9]+')"
    echo "${n:-0}"
}

rows=()
status=0
for e in "${ENVS[@]}"; do
    IFS='|' read -r name assign want <<<"$e"
    if [[ ${#selected[@]} -gt 0 && " ${selected[*]} " != *" $name "* ]]; then continue; fi
    envcmd=(env)
    if [[ -n "$assign" ]]; then envcmd+=("$assign"); fi
    log="$logdir/$name.log"
    line="$("${envcmd[@]}" python "$probe_py" 2>"$logdir/$name.probe.err")" || line="probe failed: $(tail -n 1 "$logdir/$name.probe.err")"
    effect="yes"
    if ! check "$line" "$want" "$default_probe"; then effect="NO"; fi
    [[ -z "$want" ]] && effect="-"
    [[ "$line" == "probe failed"* ]] && effect="NO"
    # Accepted but nothing changed (AVX-512 absent, or the default BLAS core asked for).
    [[ -n "$want" && "$effect" == yes && "$default_probe" == "$line" ]] && effect="no-op"
    echo
    echo "=== $name: ${assign:-(nothing changed)}"
    echo "    probe: $line  (took effect: $effect)"
    start=$SECONDS
    "${envcmd[@]}" "${PYTEST[@]}" "${targets[@]+"${targets[@]}"}" "${extra[@]+"${extra[@]}"}" >"$log" 2>&1
    rc=$?
    secs=$((SECONDS - start))
    summary="$(grep -E '^(=+ )?[0-9]+ (passed|failed|error|skipped|deselected)|no tests ran' "$log" | tail -n 1 | sed 's/=//g; s/^ *//; s/ *$//')"
    passed=$(count passed); failed=$(count failed); errors=$(count 'errors?'); skipped=$(count skipped)
    ok="ok"
    if [[ $rc -ne 0 || "$effect" == NO ]]; then ok="FAIL"; status=1; fi
    echo "    pytest exit $rc in ${secs}s: ${summary:-no summary, see $log}"
    if [[ $rc -ne 0 ]]; then grep -E '^(FAILED|ERROR) ' "$log" | sed 's/^/    /'; fi
    rows+=("$(printf '| %-20s | %-7s | %6s | %6s | %6s | %7s | %5ss | %-4s |' \
        "$name" "$effect" "$passed" "$failed" "$errors" "$skipped" "$secs" "$ok")")
done

echo
echo "| environment          | effect  | passed | failed | errors | skipped |   time | ok   |"
echo "|----------------------|---------|--------|--------|--------|---------|--------|------|"
for r in "${rows[@]}"; do echo "$r"; done
return $status
}

main "$@"
