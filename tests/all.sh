#!/usr/bin/env bash
# Every test of the project: lints, then the whole Rust suite in release mode (the engine
# scores a million hypotheses in some tests; release keeps the suite fast and shares its
# build with `cargo run --release`).
set -euo pipefail
cd "$(dirname "$0")/.."
# Recognizer answers are cached on disk (~/.cache/vlgloc/vlm); the suite leaves the user's
# cache alone (the cache tests use their own temporary directories).
export VLGLOC_NO_CACHE=1
cargo fmt --all --check
# Every crate of the workspace (default-members); `too_many_lines` is on (clippy.toml).
cargo clippy --all-targets --release -- -D warnings
# The engine without Rerun (`--no-default-features`) must stay warning-free too.
cargo clippy --release --no-default-features -- -D warnings
cargo test --release
# `bash run.sh` (cargo build --release) reuses this build: no crate built twice with two
# feature sets (seconds; tests/one-build.sh).
bash tests/one-build.sh
# The API docs build without a broken link or a malformed doc comment.
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --workspace --release
# Browser tests of the editor (web/): headless Chromium against the release binary and the
# freshly built web/dist, on a temporary copy of maps/demo-store. `cargo test --release`
# has built the binary already (the CLI tests run it), the very one `cargo build --release`
# gives.
VLGLOC_BIN="$(cargo metadata --no-deps --format-version 1 | node -e 'let s="";process.stdin.on("data",d=>s+=d).on("end",()=>console.log(JSON.parse(s).target_directory))')/release/vlgloc"
export VLGLOC_BIN
(cd web && npm ci && npm run lint && npm run build && npm test)
