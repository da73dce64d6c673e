#!/usr/bin/env bash
# tests/cli/accounting.sh - skips and flaky tests are reported, never counted as passes
# (docs/ARCHITECTURE.md, "Test accounting").
#
#  1. tests/testutil.h: a program whose every case skips exits 77; one with a skipped case
#     and a passing one exits 0 and prints "skipped 1 of 2 cases: ..."; a failed check exits 1
#     even beside skips.
#  2. tests/cli/lib/skips.sh: the same line from a shell test, 77 when no check ran.
#  3. The real data tests: with MDC_SHARED_DIR empty, unit/core/skelmap reports its real-file
#     case as skipped (exit 0, the line printed); with a corrupt 09_01.bvh there it fails
#     (a parser regression is not a skip).
#  4. scripts/test-report.py on the JUnit files of a small ctest project: a test that fails
#     once and passes on the re-run is listed FLAKY (exit 0), one that fails twice FAILED
#     (exit 1); skipped tests and skipped cases are listed with their reasons.
set -u
src=$(cd "$(dirname "$0")/../.." && pwd)
build=${MDC_BUILD_DIR:-$src/build}
. "$(dirname "$0")/lib/skips.sh"
fail=0
check() { # check DESCRIPTION COMMAND...
    local what=$1; shift
    cli_ran=$((cli_ran + 1))
    if "$@"; then echo "ok      $what"; else echo "not ok  $what"; fail=1; fi
}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cc=$(command -v cc || command -v gcc || true)

# ---- 1. testutil.h
if [[ -n $cc ]]; then
    cat >"$tmp/t.c" <<'EOF'
#include "testutil.h"
static void a(void) { T_CHECK(1, "never"); }
static void b(void) { T_SKIP_CASE("no data"); }
static void c(void) { T_CHECK(0, "a failure"); }
int main(int argc, char **argv) {
    (void) argv;
    if (argc == 1) { T_RUN(b); T_SKIP_RUN(a, "no tool"); }
    else if (argc == 2) { T_RUN(a); T_RUN(b); }
    else { T_RUN(c); T_RUN(b); }
    return T_DONE();
}
EOF
    if "$cc" -Wall -Wextra -Werror -I"$src/tests" "$tmp/t.c" -lm -o "$tmp/t" 2>"$tmp/cc.err"; then
        "$tmp/t" >"$tmp/o1" 2>&1; r1=$?
        "$tmp/t" x >"$tmp/o2" 2>&1; r2=$?
        "$tmp/t" x y >"$tmp/o3" 2>&1; r3=$?
        check "every case skipped: exit 77 (got $r1)" test $r1 -eq 77
        check "every case skipped: 'skipped 2 of 2 cases: b, a'" grep -qx "skipped 2 of 2 cases: b, a" "$tmp/o1"
        check "one skipped, one passed: exit 0 (got $r2)" test $r2 -eq 0
        check "one skipped, one passed: 'skipped 1 of 2 cases: b'" grep -qx "skipped 1 of 2 cases: b" "$tmp/o2"
        check "a failure beside a skip: exit 1 (got $r3)" test $r3 -eq 1
    else
        check "testutil.h compiles cleanly: $(head -1 "$tmp/cc.err")" false
    fi
else
    skip_case "testutil.h" "no C compiler (Debian package build-essential)"
fi

# ---- 2. lib/skips.sh
bash -c '. "$1"; cli_ran=3; skip_case "part one" "no tool"; skip_summary; echo end' _ \
    "$src/tests/cli/lib/skips.sh" >"$tmp/s1"; s1=$?
bash -c '. "$1"; skip_case "all of it" "no tool"; skip_summary; echo end' _ \
    "$src/tests/cli/lib/skips.sh" >"$tmp/s2"; s2=$?
check "shell: 'skipped 1 of 4 cases: part one', exit 0" \
    bash -c "test $s1 -eq 0 && grep -qx 'skipped 1 of 4 cases: part one' '$tmp/s1' && grep -qx end '$tmp/s1'"
check "shell: nothing ran: exit 77 (got $s2)" bash -c "test $s2 -eq 77 && ! grep -q end '$tmp/s2'"

# ---- 3. a real data test
skelmap=$build/tests/test_unit_core_skelmap
if [[ -x $skelmap ]]; then
    mkdir -p "$tmp/none" "$tmp/bad/data/cmu/train/09"
    printf 'HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n' >"$tmp/bad/data/cmu/train/09/09_01.bvh"
    MDC_SHARED_DIR=$tmp/none MDC_SOURCE_DIR=$src "$skelmap" >"$tmp/k1" 2>&1; k1=$?
    MDC_SHARED_DIR=$tmp/bad MDC_SOURCE_DIR=$src "$skelmap" >"$tmp/k2" 2>&1; k2=$?
    check "skelmap without the data: exit 0 (got $k1), real-file case skipped" \
        bash -c "test $k1 -eq 0 && grep -q '^skipped 1 of [0-9]* cases: test_detect_real_files$' '$tmp/k1'"
    check "skelmap with a corrupt clip: a failure (exit $k2), not a skip" \
        bash -c "test $k2 -eq 1 && grep -q '^not ok  test_detect_real_files' '$tmp/k2'"
else
    skip_case "real data test" "$skelmap is not built"
fi

# ---- 4. test-report.py
if command -v ctest >/dev/null && command -v cmake >/dev/null && command -v python3 >/dev/null; then
    mkdir -p "$tmp/ct"
    cat >"$tmp/ct/CMakeLists.txt" <<EOF
cmake_minimum_required(VERSION 3.16)
project(accounting NONE)
enable_testing()
add_test(NAME skipme COMMAND sh -c "echo 'SKIP: no tool'; exit 77")
set_tests_properties(skipme PROPERTIES SKIP_RETURN_CODE 77)
add_test(NAME partial COMMAND sh -c "echo 'skipped 1 of 3 cases: real'")
add_test(NAME flaky COMMAND sh -c "test -f $tmp/once || { touch $tmp/once; exit 1; }")
add_test(NAME good COMMAND true)
EOF
    cmake -S "$tmp/ct" -B "$tmp/ct/b" >/dev/null 2>&1
    ctest --test-dir "$tmp/ct/b" --output-junit "$tmp/j1.xml" >/dev/null 2>&1
    ctest --test-dir "$tmp/ct/b" --rerun-failed --output-junit "$tmp/j2.xml" >/dev/null 2>&1
    python3 "$src/scripts/test-report.py" "$tmp/j1.xml" "$tmp/j2.xml" >"$tmp/r1"; r1=$?
    python3 "$src/scripts/test-report.py" "$tmp/j1.xml" >"$tmp/r2"; r2=$?
    sed 's/^/    /' "$tmp/r1"
    check "report: a test that passes on the re-run is FLAKY, exit 0 (got $r1)" \
        bash -c "test $r1 -eq 0 && grep -q '^  FLAKY flaky$' '$tmp/r1' && grep -q '^FAILED (0):' '$tmp/r1'"
    check "report: skipped test and skipped cases listed" \
        bash -c "grep -q 'skipme.*SKIP: no tool' '$tmp/r1' && grep -q 'partial.*skipped 1 of 3 cases: real' '$tmp/r1'"
    check "report: a failure with no passing re-run is FAILED, exit 1 (got $r2)" \
        bash -c "test $r2 -eq 1 && grep -q '^  FAILED flaky$' '$tmp/r2'"
else
    skip_case "test-report.py" "cmake, ctest or python3 missing"
fi

skip_summary
exit $fail
