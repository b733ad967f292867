#!/usr/bin/env bash
# Runs every test: pytest unit tests, then each rostest launch file, under one virtual display.
# Prints one closing line "N passed, N failed" over both, and fails when nothing ran. A skipped test counts as
# failed unless tests/skip_allowlist.txt names it (that file says why each entry may skip).
# The tiers of the Makefile pick a part (each still fails when its part collects nothing):
#   PYTEST_MARK="expr"    only the pytest tests matching the marker expression (pytest -m; markers in pytest.ini)
#   PYTEST_ARGS="..."     more pytest arguments, e.g. test files (split on spaces)
#   PYTEST_ONLY=1         no rostests and no install space;  ROSTEST_ONLY=1: no pytest
#   ROSTEST_FILTER="a b"  only the rostests whose launch file names contain a word; a word matching none fails
#   NO_ROSLAUNCH=1        pytest runs with roslaunch, rosmaster, roscore and rostest replaced by stubs that fail
#                         and name the test: a unit tier's test that needs them lacks its e2e mark
set -o pipefail  # no -u: ROS setup scripts read unset variables
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
# shellcheck disable=SC1091
source catkin_ws/devel/setup.bash
export PYTHONUNBUFFERED=1
results="$root/runs/test-results"
rm -rf "$results"; mkdir -p "$results"
export ROS_HOME="$results/ros_home"
export ROS_LOG_DIR="$ROS_HOME/log"

# One Xvfb for the tests that open windows (tk panel, rviz); ours to stop, by PID.
xvfb_pid=""
cleanup() { [ -n "$xvfb_pid" ] && kill "$xvfb_pid" 2>/dev/null && wait "$xvfb_pid" 2>/dev/null; return 0; }
trap cleanup EXIT INT TERM
if [ -z "${DISPLAY:-}" ]; then
  for n in $(seq 90 120); do
    [ -e "/tmp/.X11-unix/X$n" ] || [ -e "/tmp/.X$n-lock" ] && continue
    Xvfb ":$n" -screen 0 1600x1000x24 -nolisten tcp >/dev/null 2>&1 &
    xvfb_pid=$!
    for _ in $(seq 50); do [ -e "/tmp/.X11-unix/X$n" ] && break; sleep 0.1; done
    if kill -0 "$xvfb_pid" 2>/dev/null; then export DISPLAY=":$n"; break; fi
    xvfb_pid=""
  done
  [ -n "${DISPLAY:-}" ] || echo "[tests] warning: could not start Xvfb; display tests will fail"
fi

passed=0; failed=0
allowlist="$root/tests/skip_allowlist.txt"

# 1. The pytest tests (skipped with ROSTEST_ONLY=1). A skipped or xfail test not on the allow-list is a failure,
#    named.
if [ -z "${ROSTEST_ONLY:-}" ]; then
  mark=(); [ -n "${PYTEST_MARK:-}" ] && mark=(-m "$PYTEST_MARK")
  pytest_path="$PATH"
  if [ -n "${NO_ROSLAUNCH:-}" ]; then
    stubs="$results/no-roslaunch"; mkdir -p "$stubs"
    for b in roslaunch rosmaster roscore rostest; do
      printf '#!/bin/sh\necho "%s: not in this tier: mark ${PYTEST_CURRENT_TEST:-the test} e2e" >&2\nexit 97\n' "$b" \
        >"$stubs/$b"
      chmod +x "$stubs/$b"
    done
    pytest_path="$stubs:$PATH"
  fi
  PATH="$pytest_path" "$root/.venv/bin/python3" -m pytest -q -p no:cacheprovider --junitxml="$results/pytest.xml" \
    "${mark[@]}" ${PYTEST_ARGS:-}
  pytest_rc=$?
  read -r p f < <("$root/.venv/bin/python3" - "$results/pytest.xml" "$allowlist" <<'PY'
import sys, xml.etree.ElementTree as ET

def entries(path):
    """Allow-list lines without comments and blanks."""
    try:
        lines = open(path, encoding="utf-8").read().splitlines()
    except FileNotFoundError:
        return []
    return [e for e in (line.split("#", 1)[0].strip() for line in lines) if e]

def allowed(classname, name, entry):
    """pytest's junit names a test classname="dir.sub.test_mod[.Class]", name="test_x[param]"."""
    if "::" not in entry:
        return entry in (name, name.split("[")[0])
    path, *rest = entry.split("::")
    module = (path[:-3] if path.endswith(".py") else path).replace("/", ".")
    return ".".join([module] + rest[:-1]) == classname and rest[-1] in (name, name.split("[")[0])

root = ET.parse(sys.argv[1]).getroot()
allow = [e for e in entries(sys.argv[2]) if not e.endswith(".py")]
t = e = fl = ok_skips = 0
bad = []
for suite in ([root] if root.tag == "testsuite" else root.iter("testsuite")):
    t += int(suite.get("tests", 0)); e += int(suite.get("errors", 0)); fl += int(suite.get("failures", 0))
for case in root.iter("testcase"):
    skip = case.find("skipped")
    if skip is None:
        continue
    cls, name = case.get("classname", ""), case.get("name", "")
    if any(allowed(cls, name, a) for a in allow):
        ok_skips += 1
    else:
        bad.append(f"{cls}::{name}: {skip.get('message', '')}")
for line in bad:
    print(f"[tests] FAILED: skipped, not on tests/skip_allowlist.txt: {line}", file=sys.stderr)
if ok_skips:
    print(f"[tests] {ok_skips} skipped test(s) on the allow-list", file=sys.stderr)
print(t - e - fl - ok_skips - len(bad), e + fl + len(bad))
PY
  ) || { p=0; f=1; }
  passed=$((passed + p)); failed=$((failed + f))
  [ "$pytest_rc" -ne 0 ] && [ "$f" -eq 0 ] && failed=$((failed + 1))   # e.g. collection errors or zero tests
fi

# rosunit 1.15 records a skipTest as a pass and prints no skipped count, so a rostest's skips cannot be seen when
# it runs: a node test file that can skip at all fails the run unless the allow-list names its path.
for nt in catkin_ws/src/*/test/*_node_test.py; do
  [ -e "$nt" ] || continue
  grep -qE 'skipTest|unittest\.skip|SkipTest' "$nt" || continue
  listed=$(sed -e 's/#.*//' -e 's/^[[:space:]]*//' -e 's/[[:space:]]*$//' "$allowlist" 2>/dev/null)
  if ! grep -qxF "$nt" <<<"$listed"; then
    echo "[tests] FAILED: $nt can skip (rosunit reports a skip as a pass) and is not on tests/skip_allowlist.txt"
    failed=$((failed + 1))
  fi
done

# 2. Integration tests: every catkin_ws/src/<pkg>/test/*.test, one rostest (own master) each.
rostests=(); [ -z "${PYTEST_ONLY:-}" ] && rostests=(catkin_ws/src/*/test/*.test)
for f in ${ROSTEST_FILTER:-}; do   # a misspelt name must not leave its rostest out quietly
  [ -z "${PYTEST_ONLY:-}" ] || break
  hit=0; for t in "${rostests[@]}"; do [[ "$(basename "$t")" == *"$f"* ]] && hit=1; done
  [ "$hit" -eq 1 ] || { echo "[tests] FAILED: ROSTEST_FILTER word '$f' matches no rostest"; failed=$((failed + 1)); }
done
for t in "${rostests[@]}"; do
  [ -e "$t" ] || continue
  pkg=$(basename "$(dirname "$(dirname "$t")")")
  name=$(basename "$t")
  if [ -n "${ROSTEST_FILTER:-}" ]; then   # space-separated substrings of the launch file names
    keep=0; for f in $ROSTEST_FILTER; do [[ "$name" == *"$f"* ]] && keep=1; done
    [ "$keep" -eq 0 ] && continue
  fi
  echo "[tests] rostest $pkg $name"
  out="$results/rostest-${pkg}-${name%.test}.log"
  timeout -k 10 600 rostest --text "$pkg" "$name" >"$out" 2>&1
  rc=$?
  tests=$(grep -oP '^ \* TESTS: \K[0-9]+' "$out" | tail -1); tests=${tests:-0}
  errs=$(grep -oP '^ \* ERRORS: \K[0-9]+' "$out" | tail -1); errs=${errs:-0}
  fails=$(grep -oP '^ \* FAILURES: \K[0-9]+' "$out" | tail -1); fails=${fails:-0}
  bad=$((errs + fails)); [ "$rc" -ne 0 ] && [ "$bad" -eq 0 ] && bad=1
  [ "$tests" -eq 0 ] && bad=$((bad > 0 ? bad : 1))
  good=$((tests - errs - fails)); [ "$good" -lt 0 ] && good=0
  passed=$((passed + good)); failed=$((failed + bad))
  if [ "$bad" -gt 0 ]; then
    echo "[tests] FAILED: $pkg $name (rc=$rc, tests=$tests, errors=$errs, failures=$fails); log tail:"
    tail -n 60 "$out"
  else
    echo "[tests] ok: $pkg $name ($tests tests)"
  fi
done

# 3. The install space (make install-check): built in a temporary workspace, only its setup.bash sourced, one rostest
#    run from it. Counted as one test; INSTALL_CHECK=0 leaves it out (it is left out with ROSTEST_FILTER too).
if [ "${INSTALL_CHECK:-1}" != 0 ] && [ -z "${ROSTEST_FILTER:-}" ] && [ -z "${PYTEST_ARGS:-}" ] \
   && [ -z "${PYTEST_MARK:-}" ] && [ -z "${PYTEST_ONLY:-}" ]; then
  echo "[tests] install space (tools/install_check.sh)"
  if bash tools/install_check.sh >"$results/install-check.log" 2>&1; then
    passed=$((passed + 1)); echo "[tests] ok: install space"
  else
    failed=$((failed + 1)); echo "[tests] FAILED: install space; log tail:"; tail -n 40 "$results/install-check.log"
  fi
fi

echo
if [ $((passed + failed)) -eq 0 ]; then
  echo "no tests ran: failing"
  echo "0 passed, 1 failed"
  exit 1
fi
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
