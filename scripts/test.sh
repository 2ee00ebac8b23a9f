#!/usr/bin/env bash
# The whole test suite: installs what is missing, then runs every test (unit tests, the
# integration suite tests/suite, which includes the CLI and golden-file tests, doc tests)
# and checks that the examples and the criterion benches still build.
#
# Everything is built in one cargo invocation first (so cargo can keep both cores busy
# across all targets, benches included), then run. A check whose external tool is missing
# fails rather than skips (scripts/setup.sh installs them all).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
cargo test --all-targets --no-run --quiet
cargo test --no-fail-fast
