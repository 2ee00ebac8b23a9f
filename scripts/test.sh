#!/usr/bin/env bash
# The whole test suite: installs what is missing, then runs every test (unit tests, the
# integration suite tests/suite, which includes the CLI and golden-file tests, doc tests)
# and checks that the examples and the criterion benches still build.
#
# The test targets and the benches are built in one cargo invocation first, so that cargo
# keeps both cores busy across all of them; the second builds the examples (as plain
# binaries, which `--all-targets` would build a second time as tests) and runs the tests.
# A check whose external tool is missing fails rather than skips (scripts/setup.sh
# installs them all). The `bench` feature builds the stage internals three benches time;
# last, the library's unit tests run with no optional part at all (stills, light XML,
# SPICE, rig XML and glTF), as a library user with `default-features = false` builds it;
# and the API
# documentation, where every public item is documented (`missing_docs`).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
cargo test --features bench --tests --benches --no-run --quiet
cargo test --features bench --no-fail-fast
cargo test --lib --no-default-features --quiet
# The API documentation builds without a broken or private link.
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --lib --quiet
