#!/usr/bin/env bash
# Mutation testing of keytraj's modules with cosmic-ray (not run in CI).
#
#   benchmarks/mutation.sh [-n SAMPLE] [-s SEED] [-b BUDGET_S] [-o OUT_DIR] MODULE...
#   e.g.  benchmarks/mutation.sh weighting spline
#         benchmarks/mutation.sh -n 120 -b 1800 learner
#
# MODULE is a path under src/keytraj without ".py" (learner, limits, io/_npzsafe,
# _runtime/files, ...), or a package (io, _runtime): each of its modules in turn.
# Each module is mutated in a throw-away copy of the repository (the worktree is never
# touched) and every mutant runs a fast, targeted subset of the tests (TESTS_<name>
# below, <name> the path with "/" as "_", e.g. TESTS_io__npzsafe; or the environment
# variable MUTATION_TESTS_<name> to override: pytest arguments, shell-quoted). -n samples
# that many mutants at random (seed -s, default 0; 0 = all), -b caps each module's run
# time in seconds (mutants not reached are reported as "not run"). Scores go to
# OUT_DIR/scores.tsv and the survivors, with their source lines, to
# OUT_DIR/<name>-survivors.txt (<name> with "/" as ".").
#
# Needs the `mutation` extra: pip install -e '.[mutation]'.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
sample=0
seed=0
budget=0
out="$here/benchmarks/mutation-results"
while getopts "n:s:b:o:h" opt; do
    case "$opt" in
        n) sample="$OPTARG" ;;
        s) seed="$OPTARG" ;;
        b) budget="$OPTARG" ;;
        o) out="$OPTARG" ;;
        *) sed -n '2,19p' "$0"; exit 2 ;;
    esac
done
shift $((OPTIND - 1))
[ $# -ge 1 ] || { sed -n '2,19p' "$0"; exit 2; }
mkdir -p "$out"
out="$(cd "$out" && pwd)"

# The tests that exercise each module, chosen to run in seconds (not the whole suite).
TESTS_weighting="tests/test_weighting.py"
TESTS_spline="tests/test_spline.py"
TESTS_lbg="tests/test_lbg.py tests/test_lbg_oracle.py"
TESTS_preprocessing="tests/test_preprocessing.py"
# the learner: its unit tests and the end-to-end tests on small data (the full-size
# panel fit and its DTW-scaled eq. (8) take minutes on a loaded machine)
TESTS_correspondence="tests/test_correspondence.py tests/test_learner_units.py"
TESTS_learner="tests/test_learner_units.py tests/test_learner.py -k 'not (corners or eq8 or length_is or yaw_is or starts_and_ends or intermediate or scattered)'"
TESTS_limits="tests/test_limits.py"
# batch: the serial paths and the hash first (-x stops at the first failure), then the
# tests on a 2-worker LocalCluster
TESTS_batch="tests/test_batch_serial.py tests/test_batch.py"
TESTS__runtime_files="tests/_runtime/test_files.py tests/_runtime/test_files_cli.py"
TESTS_io__npzsafe="tests/io/test_npzsafe.py tests/io/test_npz.py"
TESTS_io__npz="tests/io/test_npz.py tests/io/test_npzsafe.py"
TESTS_io__c3d="tests/io/test_c3d.py tests/io/test_c3d_parameters.py tests/io/test_c3d_regressions.py"
TESTS_io__rosbag="tests/io/test_rosbag.py"
TESTS_io__writers="tests/io/test_writers.py tests/io/test_rosbag.py"
TESTS_io__columns="tests/io/test_demonstration.py tests/io/test_tables.py tests/io/test_npz.py"
TESTS_io__demonstration="tests/io/test_demonstration.py tests/io/test_tables.py"
TESTS_io__load="tests/io/test_demonstration.py tests/io/test_tables.py tests/io/test_npz.py"
TESTS_io__table="tests/io/test_tables.py tests/io/test_table_fuzz.py"
# the baselines: each method's tests and the guard pins
TESTS_baselines__calinon="tests/baselines/test_calinon.py tests/baselines/test_guards.py"
TESTS_baselines__asfour="tests/baselines/test_asfour.py tests/baselines/test_guards.py"
TESTS_baselines__gmr="tests/baselines/test_gmr.py tests/baselines/test_guards.py"
TESTS_baselines__dba="tests/baselines/test_dba.py tests/baselines/test_guards.py"
TESTS_baselines__base="tests/baselines/test_guards.py tests/baselines/test_methods.py"
TESTS_baselines_methods="tests/baselines/test_methods.py"
TESTS_baselines_compare="tests/baselines/test_compare.py tests/baselines/test_guards.py"
# screening and hmm: every module against its package's test folder (screening's CLI tests
# and the real-data ones are left to the whole-suite check of the survivors)
screening_tests="tests/screening --ignore=tests/screening/test_cli_screening.py"
TESTS_screening__checks="$screening_tests"
TESTS_screening__motion="$screening_tests"
TESTS_screening__repair="$screening_tests"
TESTS_screening__result="$screening_tests"
TESTS_screening__rules="$screening_tests"
TESTS_screening__screen="$screening_tests"
TESTS_hmm__drivers="tests/hmm"
TESTS_hmm__extended="tests/hmm"
TESTS_hmm__model="tests/hmm"
TESTS_hmm__params="tests/hmm"
TESTS_hmm__reference="tests/hmm"
TESTS_hmm__scaled="tests/hmm"

# Operators left out: replacements by bit or identity operators and %, which make
# mostly type errors on floats; random variable insertion (not deterministic); and the
# removal of decorators (removing numba.njit only makes a kernel slower).
exclude='[".*_(RShift|LShift|BitOr|BitAnd|BitXor|Mod|Is|IsNot)$", "core/VariableReplacer", "core/VariableInserter", "core/RemoveDecorator"]'

modules=()
for module in "$@"; do
    module="${module%.py}"
    module="${module%/}"
    if [ -d "$here/src/keytraj/$module" ]; then     # a package: each of its modules
        for f in "$here/src/keytraj/$module"/*.py; do
            [ "$(basename "$f")" = "__init__.py" ] || modules+=("$module/$(basename "$f" .py)")
        done
    else
        modules+=("$module")
    fi
done

for module in "${modules[@]}"; do
    src="$here/src/keytraj/$module.py"
    [ -f "$src" ] || { echo "mutation.sh: error: $src: no such module" >&2; exit 2; }
    name="${module//\//_}"                        # io/_npzsafe -> io__npzsafe
    label="${module//\//.}"                       # io/_npzsafe -> io._npzsafe
    var="MUTATION_TESTS_$name"
    tests="${!var:-}"
    if [ -z "$tests" ]; then
        var="TESTS_$name"
        tests="${!var:-}"
    fi
    [ -n "$tests" ] || tests="tests/test_$name.py"
    work="$(mktemp -d "${TMPDIR:-/tmp}/keytraj-mutation-$name.XXXXXX")"
    trap 'rm -rf "$work"' EXIT
    cp -r "$here/src" "$here/tests" "$here/pyproject.toml" "$work/"
    cd "$work"
    export PYTHONPATH="$work/src"
    export PYTHONDONTWRITEBYTECODE=1
    cmd="python -m pytest -x -q -p no:cacheprovider $tests"
    start=$(date +%s)
    bash -c "$cmd" >"$work/baseline.log" 2>&1 || { echo "mutation.sh: error: the tests fail unmutated:" \
        "$cmd (see $work/baseline.log)" >&2; trap - EXIT; exit 1; }
    base=$(( $(date +%s) - start ))
    timeout_s=$(( base * 4 > 60 ? base * 4 : 60 ))
    cat >"$work/cr.toml" <<EOF
[cosmic-ray]
module-path = "src/keytraj/$module.py"
timeout = $timeout_s
excluded-modules = []
test-command = "$cmd"

[cosmic-ray.distributor]
name = "local"

[cosmic-ray.filters.operators-filter]
exclude-operators = $exclude
EOF
    cosmic-ray init "$work/cr.toml" "$work/session.sqlite" >/dev/null
    cr-filter-operators "$work/session.sqlite" "$work/cr.toml" >/dev/null 2>&1
    python "$here/benchmarks/mutation_tools.py" sample "$work/session.sqlite" "$sample" "$seed"
    echo "$module: tests [$tests] take ${base} s unmutated; timeout ${timeout_s} s per mutant"
    if [ "$budget" -gt 0 ]; then
        timeout "$budget" cosmic-ray exec "$work/cr.toml" "$work/session.sqlite" || true
    else
        cosmic-ray exec "$work/cr.toml" "$work/session.sqlite"
    fi
    python "$here/benchmarks/mutation_tools.py" report "$work/session.sqlite" "$label" \
        "$src" "$out"
    cp "$work/session.sqlite" "$out/$label-session.sqlite"
    cd "$here"
    rm -rf "$work"
    trap - EXIT
done
echo
column -t -s $'\t' "$out/scores.tsv"
