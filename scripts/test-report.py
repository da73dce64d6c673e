#!/usr/bin/env python3
"""scripts/test-report.py - the end-of-run summary of scripts/test.sh, from ctest's JUnit files.

usage: test-report.py FIRST.xml [RERUN.xml]

FIRST.xml is the JUnit file of the one full run (ctest --output-junit), RERUN.xml that of the
one re-run of its failures (ctest --rerun-failed). Prints four lists, each with its count:
  skipped tests     tests that exited 77 (ctest "Skipped"), with the reason they printed
  skipped cases     tests that ran but left cases out: their "skipped N of M cases: ..." line
                    (tests/testutil.h, tests/cli/lib/skips.sh)
  FLAKY             failed in the first run and passed on the re-run
  FAILED            failed in both runs (or in the first, when there was no re-run)
Exit status: 1 when FAILED is not empty, else 0. A flaky test is listed, not counted as a
failure: the re-run passing says the code can pass, the list says the test needs fixing.
"""
import re
import sys
import xml.etree.ElementTree as ET

CASES = re.compile(r"^skipped \d+ of \d+ cases: .*$", re.M)


def read(path):
    """name -> (status, output) for every testcase in a ctest JUnit file."""
    out = {}
    for tc in ET.parse(path).getroot().iter("testcase"):
        so = tc.find("system-out")
        out[tc.get("name")] = (tc.get("status"), so.text if so is not None and so.text else "")
    return out


def reason(text):
    for line in text.splitlines():
        if "SKIP" in line:
            return line.strip()
    lines = [l.strip() for l in text.splitlines() if l.strip()]
    return lines[-1] if lines else "(no reason printed)"


def main(argv):
    if len(argv) not in (2, 3):
        sys.stderr.write(__doc__)
        return 2
    first = read(argv[1])
    rerun = read(argv[2]) if len(argv) == 3 else {}
    skipped = [(n, reason(o)) for n, (s, o) in first.items() if s == "notrun"]
    cases = []
    for n, (s, o) in first.items():
        if s == "run":
            cases += [(n, m) for m in CASES.findall(o)]
    failed1 = [n for n, (s, _) in first.items() if s == "fail"]
    flaky = [n for n in failed1 if rerun.get(n, ("", ""))[0] == "run"]
    failed = [n for n in failed1 if n not in flaky]

    print("== test report: %d tests, %d passed, %d skipped, %d flaky, %d failed" %
          (len(first), len(first) - len(skipped) - len(failed1), len(skipped), len(flaky),
           len(failed)))
    print("skipped tests (%d):" % len(skipped))
    for n, r in skipped:
        print("  %-32s %s" % (n, r))
    print("skipped cases in tests that ran (%d tests):" % len(cases))
    for n, m in cases:
        print("  %-32s %s" % (n, m))
    print("FLAKY: failed, then passed on the one re-run (%d):" % len(flaky))
    for n in flaky:
        print("  FLAKY %s" % n)
    print("FAILED (%d):" % len(failed))
    for n in failed:
        print("  FAILED %s" % n)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
