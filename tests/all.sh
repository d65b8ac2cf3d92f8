#!/usr/bin/env bash
# Every test of the project: lints, then the whole Rust suite in release mode (the engine
# scores a million hypotheses in some tests; release keeps the suite fast and shares its
# build with `cargo run --release`).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo clippy --all-targets --release -- -D warnings
cargo test --release
