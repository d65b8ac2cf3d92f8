#!/usr/bin/env bash
# `bash run.sh` (cargo build --release) must reuse what `bash tests/all.sh`
# (cargo test --release) built, and the other way round: no crate compiled twice with two
# feature sets (issue 36). Cargo keeps both builds side by side in a target directory, so
# a warm one says "Fresh" either way; what tells is the artifacts' file names, which carry
# the hash of each crate's features and dependencies. Every artifact `cargo build
# --release` uses must be one `cargo test --release` built. Seconds when both are built
# (tests/all.sh calls this after the test run).
set -euo pipefail
cd "$(dirname "$0")/.."
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cargo test --release --no-run --message-format=json >"$tmp/test.json"
cargo build --release --message-format=json >"$tmp/build.json"
node -e '
const fs = require("fs");
const artifacts = (path) =>
  fs.readFileSync(path, "utf8").split("\n")
    .filter((line) => line.startsWith("{"))
    .map((line) => JSON.parse(line))
    .filter((m) => m.reason === "compiler-artifact");
// "registry+…#serde@1.0.230" or "path+file:///…/crates/vlgloc-sim#0.1.0".
const name = (id) => {
  const tail = id.slice(id.lastIndexOf("#") + 1);
  return tail.includes("@") ? tail : `${id.slice(0, id.lastIndexOf("#")).split("/").pop()}@${tail}`;
};
// The hash in the file name of an artifact covers its features, profile and dependencies (a
// binary, and a workspace library `cargo build` also copies up, also go by their plain name).
const hashes = (m) => [...new Set(m.filenames.flatMap((f) => [...f.matchAll(/-([0-9a-f]{16})(?=[./]|$)/g)].map((h) => h[1])))].sort();
const unit = (m) => JSON.stringify([m.package_id, m.target.kind, m.target.name, [...m.features].sort(), m.profile, hashes(m)]);
const test = artifacts(process.argv[1]);
const build = artifacts(process.argv[2]);
const built = new Set(test.map(unit));
const twice = build.filter((m) => !built.has(unit(m)));
const compiled = build.filter((m) => !m.fresh).length;
if (twice.length === 0) {
  console.log(`one build: the ${build.length} artifacts of cargo build --release are all from cargo test --release (${compiled} compiled now)`);
  process.exit(0);
}
console.error(`one build: ${twice.length} of the ${build.length} artifacts of cargo build --release differ from those cargo test --release built.`);
const above = [];
for (const m of twice) {
  const same = test.filter((t) => t.package_id === m.package_id && t.target.name === m.target.name &&
    JSON.stringify(t.target.kind) === JSON.stringify(m.target.kind));
  const features = JSON.stringify([...m.features].sort());
  if (same.some((t) => JSON.stringify([...t.features].sort()) === features)) {
    above.push(name(m.package_id)); // the same features, on a dependency that differs
    continue;
  }
  const theirs = [...new Set(same.map((t) => JSON.stringify(t.features)))].join(" or ") || "none";
  console.error(`  ${name(m.package_id)} (${m.target.kind.join(",")}): features ${features} in the build, ${theirs} in the tests`);
}
if (above.length > 0) console.error(`  and, built on those: ${[...new Set(above)].join(", ")}`);
console.error("A dev-dependency turns on a feature of a crate the binary uses: name the same feature on");
console.error("the normal dependency (Cargo.toml, [workspace.dependencies]).");
process.exit(1);
' "$tmp/test.json" "$tmp/build.json"
