#!/usr/bin/env bash
# The whole test suite: host tests under ctest (release preset), then the
# cross presets, so a change that breaks the firmware build fails here.
# Assumes tools/setup.sh ran (the README's test command runs both).
set -euo pipefail
cd "$(dirname "$0")/.."

status=0
ctest --preset release --output-on-failure --timeout 900 || status=1

for preset in cortex-m7 cortex-m4 aarch64; do
  echo "run_tests: cross build $preset" >&2
  if ! { cmake --preset "$preset" >/dev/null && cmake --build --preset "$preset"; }; then
    echo "run_tests: cross build $preset FAILED" >&2
    status=1
  # ... and installs as a package like the host build (docs/RUNTIME.md, Install and consume)
  elif ! cmake --install "build/$preset" --prefix "build/$preset/install" --component runtime >/dev/null; then
    echo "run_tests: cross install $preset FAILED" >&2
    status=1
  fi
done

[ "$status" = 0 ] && echo "run_tests: all passed" >&2 || echo "run_tests: FAILURES (see above)" >&2
exit $status
