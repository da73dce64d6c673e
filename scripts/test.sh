#!/usr/bin/env bash
# Installs dependencies, builds, and runs the test suite (everything but the `slow` label).
#   scripts/test.sh                  default suite
#   MDC_TEST_ALL=1 scripts/test.sh   include slow tests
#   scripts/test.sh -R REGEX         extra arguments go to the first ctest run
#
# No silent retry. The suite runs once; the tests that failed run once more, on their own
# (ctest --rerun-failed, one at a time). A test that passes on that re-run is reported as
# FLAKY and does not fail the run; one that fails again is FAILED and the exit status is 1.
# The report at the end (scripts/test-report.py, also written to
# BUILD/Testing/test-report.txt for .ci/run) lists the skipped tests with their reasons, the
# skipped cases of the tests that ran, the FLAKY and the FAILED tests.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
build=$(cd "${MDC_BUILD_DIR:-build}" && pwd)
exclude=(-LE slow)
if [[ "${MDC_TEST_ALL:-0}" == 1 ]]; then exclude=(); fi
out=$build/Testing
mkdir -p "$out"
rm -f "$out/junit-run.xml" "$out/junit-rerun.xml"
rc=0
ctest --test-dir "$build" --output-on-failure -j2 "${exclude[@]}" "$@" \
    --output-junit "$out/junit-run.xml" || rc=$?
reports=("$out/junit-run.xml")
if [[ $rc != 0 ]]; then
    echo "test.sh: re-running the failed tests once, to tell flaky from failing"
    ctest --test-dir "$build" --output-on-failure --rerun-failed \
        --output-junit "$out/junit-rerun.xml" || true
    [[ -f $out/junit-rerun.xml ]] && reports+=("$out/junit-rerun.xml")
fi
if [[ ! -f $out/junit-run.xml ]]; then
    echo "test.sh: ctest wrote no report (exit $rc)" >&2
    exit 1
fi
rrc=0
python3 scripts/test-report.py "${reports[@]}" | tee "$out/test-report.txt" || rrc=${PIPESTATUS[0]}
exit "$rrc"
