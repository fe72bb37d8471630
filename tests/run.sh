#!/bin/sh
# Runs every test: the C test programs (build/tests/test_*), then pytest on
# tests/python (bindings) and tests/cli (the command-line tool).  Each part
# prints its own results; the last line adds them up as
# "N passed, N failed, N skipped".  Exit status 1 if anything failed.
B=${B:-build}
PY=${PY:-$B/venv/bin/python}
passed=0 failed=0 skipped=0 broken=0
log=$(mktemp) || exit 1
trap 'rm -f "$log"' EXIT

add_counts() { # $1: a summary line
    p=$(printf '%s\n' "$1" | sed -n 's/.*\b\([0-9][0-9]*\) passed.*/\1/p')
    f=$(printf '%s\n' "$1" | sed -n 's/.*\b\([0-9][0-9]*\) failed.*/\1/p')
    s=$(printf '%s\n' "$1" | sed -n 's/.*\b\([0-9][0-9]*\) skipped.*/\1/p')
    e=$(printf '%s\n' "$1" | sed -n 's/.*\b\([0-9][0-9]*\) errors\{0,1\}\b.*/\1/p')
    passed=$((passed + ${p:-0})); failed=$((failed + ${f:-0} + ${e:-0}))
    skipped=$((skipped + ${s:-0}))
}

for t in "$B"/tests/test_*; do
    [ -x "$t" ] || continue
    echo "== $t"
    "$t" >"$log" 2>&1
    rc=$?
    cat "$log"
    line=$(grep -E '^[0-9]+ passed, [0-9]+ failed' "$log" | tail -n 1)
    if [ -z "$line" ] || { [ $rc -ne 0 ] && ! printf '%s' "$line" | grep -qv ' 0 failed'; }; then
        echo "   $t exited with status $rc without a complete summary"
        broken=$((broken + 1))
    fi
    add_counts "$line"
done

pydirs=""
# PYDIRS narrows the pytest part (make check-sanitize: tests/cli only).
for d in ${PYDIRS-tests/python tests/cli tests/gpu}; do
    ls "$d"/test_*.py >/dev/null 2>&1 && pydirs="$pydirs $d"
done
if [ -n "$pydirs" ]; then
    echo "== pytest$pydirs"
    "$PY" -m pytest -q -rs $pydirs >"$log" 2>&1
    rc=$?
    cat "$log"
    line=$(grep -E '[0-9]+ (passed|failed|skipped|errors?)' "$log" | tail -n 1)
    if [ -z "$line" ] || { [ $rc -ne 0 ] && [ $rc -ne 1 ]; }; then
        echo "   pytest exited with status $rc"
        broken=$((broken + 1))
    fi
    add_counts "$line"
fi

failed=$((failed + broken))
echo "$passed passed, $failed failed, $skipped skipped"
[ "$failed" -eq 0 ]
