#!/usr/bin/env bash
# Builds the browser viewer into target/web-dist/ (index.html, JS glue and
# the wasm module): cargo for wasm32 (profile "web"), then wasm-bindgen.
# Installs the wasm32 target and wasm-bindgen-cli (the version of the
# wasm-bindgen crate in Cargo.lock) when missing.
# Serve it with e.g. `python3 -m http.server -d target/web-dist 8080` and
# open http://127.0.0.1:8080/ (query options: ?mode=1&sigma=2&path=shot).
set -euo pipefail
cd "$(dirname "$0")/.."

if ! rustup target list --installed | grep -q '^wasm32-unknown-unknown$'; then
  rustup target add wasm32-unknown-unknown
fi
version=$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/[^0-9.]/, ""); print; exit }' Cargo.lock)
if ! command -v wasm-bindgen > /dev/null || [ "$(wasm-bindgen --version | awk '{print $2}')" != "$version" ]; then
  # Not --locked: its lock file does not resolve here (see STACK.md).
  cargo install wasm-bindgen-cli --version "$version"
fi

cargo build --locked --profile web --target wasm32-unknown-unknown -p shellpca-viewer
out=target/web-dist
rm -rf "$out.tmp"
mkdir -p "$out.tmp"
wasm-bindgen --target web --no-typescript --out-dir "$out.tmp" \
  target/wasm32-unknown-unknown/web/shellpca-viewer.wasm
cp crates/viewer/web/index.html "$out.tmp/"
rm -rf "$out"
mv "$out.tmp" "$out"
echo "built $out ($(du -sh "$out" | cut -f1))"
