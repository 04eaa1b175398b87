#!/usr/bin/env bash
# Regenerates assets/demo/{shell,euclidean}.npz, the models the viewer
# bundles, with `shellpca demo` (the embedded bent tubes). A test
# (tests/demo_assets.rs in crates/cli) checks that the committed files are
# what the current code builds.
set -euo pipefail
cd "$(dirname "$0")/.."
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cargo run --release --locked -q -p shellpca-cli -- demo -o "$work/shellpca-demo" > /dev/null
mkdir -p assets/demo
cp "$work/shellpca-demo/models/shell.npz" "$work/shellpca-demo/models/euclidean.npz" assets/demo/
echo "wrote assets/demo/shell.npz and assets/demo/euclidean.npz"
