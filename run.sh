#!/usr/bin/env bash
# Build and start the browser editor on the bundled maps:
#   installs the web dependencies if needed (npm ci), builds web/dist, builds the release
#   binary (with Rerun) and runs `vlgloc serve --rerun web`, which also hosts the Rerun web
#   viewer (http://127.0.0.1:9090) that each localization links to. Extra arguments go to
#   `vlgloc serve`, e.g.
#   ./run.sh --addr 127.0.0.1:9000    or    ./run.sh --maps /path/to/maps
#   ./run.sh --rerun save:runs/loc.rrd   (record to files instead of the web viewer)
set -euo pipefail
cd "$(dirname "$0")"

if [ ! -f web/node_modules/.package-lock.json ] || [ web/package-lock.json -nt web/node_modules/.package-lock.json ]; then
  (cd web && npm ci)
fi
(cd web && npm run build)
# The very build `cargo test --release` makes, so after `bash tests/all.sh` this compiles
# nothing (tests/one-build.sh).
cargo build --release

target_dir="$(cargo metadata --no-deps --format-version 1 | node -e 'let s="";process.stdin.on("data",d=>s+=d).on("end",()=>console.log(JSON.parse(s).target_directory))')"

# Defaults that the caller may override.
addr=127.0.0.1:8080
have_maps=false
have_web=false
have_rerun=false
args=("$@")
for ((i = 0; i < ${#args[@]}; i++)); do
  case "${args[i]}" in
    --addr) addr="${args[i + 1]:-$addr}" ;;
    --addr=*) addr="${args[i]#--addr=}" ;;
    --maps | --maps=*) have_maps=true ;;
    --web | --web=*) have_web=true ;;
    --rerun | --rerun=*) have_rerun=true ;;
  esac
done
extra=()
$have_maps || extra+=(--maps maps)
$have_web || extra+=(--web web/dist)
$have_rerun || extra+=(--rerun web)
case " $* " in *" --addr"*) ;; *) extra+=(--addr "$addr") ;; esac

echo
echo "  vlgloc editor: http://${addr}/"
echo
exec "$target_dir/release/vlgloc" serve "${extra[@]}" "$@"
