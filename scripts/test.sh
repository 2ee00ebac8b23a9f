#!/usr/bin/env bash
# The whole test suite: installs what is missing, then runs every test (unit, integration,
# CLI, examples, doc tests) and checks that the criterion benches still build.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
cargo test --no-fail-fast
cargo test --benches --no-run --quiet
