#!/usr/bin/env bash
# Time the test suite of one commit from a fresh clone, as CI would run it:
#
#     bash benchmarks/suite_time.sh COMMIT [COMMIT ...]
#
# For each commit, one after the other: clone this repository into a new temporary folder,
# check out COMMIT, make a venv and install ".[dev]" (timed), then time `pytest -q` (the full
# suite, both tiers) and, where the commit has the `verification` marker, the fast tier
# (`pytest -q -m "not verification"`), each from empty caches. Prints wall and CPU seconds
# (user + sys of pytest and everything it started) and the load (`uptime`) before each, and
# appends one line a run to benchmarks/results/suite_time.tsv. Run the baseline and the
# final commit back to back on a quiet machine: only side-by-side numbers compare (this
# VM's speed drifts 2-3x between sessions).
#
# SPINEJAX_SUITE_LOG=DIR also records every XLA compile and each test's CPU seconds
# (benchmarks/compile_log.py, injected with `-p`, so it works for commits older than it);
# summarise with `python benchmarks/suite_report.py DIR/<commit>-<tier>`.
# PYTEST_ARGS adds arguments to both pytest runs (e.g. "-x").
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
REPO="$(cd "$HERE/.." && pwd)"
RESULTS="$HERE/results/suite_time.tsv"
[ $# -ge 1 ] || { echo "usage: $0 COMMIT [COMMIT ...]" >&2; exit 2; }

timed() {  # timed LABEL CMD...: run CMD, print and record wall and CPU seconds
  local label="$1"; shift
  local tf; tf="$(mktemp)"
  echo "== $label: $(uptime)"
  local rc=0
  /usr/bin/time -f "%e %U %S" -o "$tf" "$@" || rc=$?
  read -r wall user sys < "$tf"; rm -f "$tf"
  local cpu; cpu="$(python3 -c "print(round($user + $sys, 1))")"
  echo "== $label: wall ${wall} s, cpu ${cpu} s (user ${user}, sys ${sys}), exit $rc"
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$(date -Iseconds)" "$COMMIT" "$label" "$wall" "$cpu" \
    "$rc" "$(uptime | sed 's/.*load average: //')" >> "$RESULTS"
}

for COMMIT in "$@"; do
  WORK="$(mktemp -d -t spinejax-suite-XXXXXX)"
  git clone -q "$REPO" "$WORK/repo"
  cd "$WORK/repo"
  git checkout -q "$COMMIT"
  COMMIT="$(git rev-parse --short HEAD)"
  timed install bash -c 'python3 -m venv .venv && .venv/bin/python -m pip install -q -e ".[dev]"'
  # the caches a run may leave behind (the suite's own run cache is a new temporary folder
  # each run; a commit that keeps one in the tree keeps it under .pytest_cache)
  export HOME="$WORK/home" XDG_CACHE_HOME="$WORK/home/.cache"
  mkdir -p "$HOME"
  tiers=(full)
  if grep -q '"verification' pyproject.toml; then tiers+=(fast); fi
  for tier in "${tiers[@]}"; do
    rm -rf .pytest_cache "$XDG_CACHE_HOME"
    args=(-q)
    [ "$tier" = fast ] && args+=(-m "not verification")
    plugin=()
    if [ -n "${SPINEJAX_SUITE_LOG:-}" ]; then
      plugin=(env "SPINEJAX_COMPILE_LOG=$SPINEJAX_SUITE_LOG/$COMMIT-$tier" "PYTHONPATH=$HERE")
      args+=(-p compile_log)
    fi
    # shellcheck disable=SC2086
    timed "pytest-$tier" "${plugin[@]}" .venv/bin/python -m pytest "${args[@]}" ${PYTEST_ARGS:-}
  done
  cd "$REPO"
  rm -rf "$WORK"
done
