#!/usr/bin/env bash
# Mutation testing of keytraj's modules with cosmic-ray (not run in CI).
#
#   benchmarks/mutation.sh [-n SAMPLE] [-s SEED] [-b BUDGET_S] [-o OUT_DIR] MODULE...
#   e.g.  benchmarks/mutation.sh weighting spline
#         benchmarks/mutation.sh -n 120 -b 1800 learner
#
# MODULE is a file name under src/keytraj without ".py" (learner, weighting, spline,
# lbg, preprocessing, correspondence, or any new module), or a package folder under it
# (screening, hmm: every file of it is mutated). Each module is mutated in a throw-away
# copy of the repository (the worktree is never touched) and every mutant runs a fast,
# targeted subset of the tests (TESTS_<module> below, or the environment variable
# MUTATION_TESTS_<module> to override: pytest arguments, shell-quoted). -n samples that many mutants at random
# (seed -s, default 0; 0 = all), -b caps each module's run time in seconds (mutants
# not reached are reported as "not run"). Scores go to OUT_DIR/scores.tsv and the
# survivors, with their source lines, to OUT_DIR/<module>-survivors.txt.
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
        *) sed -n '2,17p' "$0"; exit 2 ;;
    esac
done
shift $((OPTIND - 1))
[ $# -ge 1 ] || { sed -n '2,17p' "$0"; exit 2; }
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
# packages: their test folders (the CLI's screening tests and the real-data ones are left
# to the whole-suite check of the survivors)
TESTS_hmm="tests/hmm"
TESTS_screening="tests/screening --ignore=tests/screening/test_cli_screening.py"

# Operators left out: replacements by bit or identity operators and %, which make
# mostly type errors on floats; random variable insertion (not deterministic); and the
# removal of decorators (removing numba.njit only makes a kernel slower).
exclude='[".*_(RShift|LShift|BitOr|BitAnd|BitXor|Mod|Is|IsNot)$", "core/VariableReplacer", "core/VariableInserter", "core/RemoveDecorator"]'

for module in "$@"; do
    rel="src/keytraj/$module.py"
    [ -f "$here/$rel" ] || rel="src/keytraj/$module"
    src="$here/$rel"
    [ -e "$src" ] || { echo "mutation.sh: error: src/keytraj/$module(.py): no such module" \
        "or package" >&2; exit 2; }
    var="MUTATION_TESTS_$module"
    tests="${!var:-}"
    if [ -z "$tests" ]; then
        var="TESTS_$module"
        tests="${!var:-}"
    fi
    if [ -z "$tests" ]; then
        tests="tests/test_$module.py"
        [ -d "$here/tests/$module" ] && tests="tests/$module"
    fi
    work="$(mktemp -d "${TMPDIR:-/tmp}/keytraj-mutation-$module.XXXXXX")"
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
module-path = "$rel"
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
    python "$here/benchmarks/mutation_tools.py" report "$work/session.sqlite" "$module" \
        "$rel" "$out"
    cp "$work/session.sqlite" "$out/$module-session.sqlite"
    cd "$here"
    rm -rf "$work"
    trap - EXIT
done
echo
column -t -s $'\t' "$out/scores.tsv"
