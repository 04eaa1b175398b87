#!/usr/bin/env bash
# The default bending-weight rule, measured: Shell models of the shared sets
# built with gamma = kappa * diag^2 for several kappa (the CLI's
# --bending-factor), and goast-finger shot with each. One JSON line per run
# goes to target/sweep/bending.jsonl and a table to target/sweep/bending.md.
#
#   bash scripts/bending-sweep.sh [kappa ...]     (default: 1e-3/3 ... 1e-6/3)
#   SETS="faces" FINGER=no bash scripts/bending-sweep.sh 3.333e-6
#                       (some sets only; appends to the table and the JSON)
#
# Needs ../shared/data (or SHELLPCA_DATA). Each run is capped at 10 minutes.
set -uo pipefail
cd "$(dirname "$0")/.."
data=${SHELLPCA_DATA:-../shared/data}
out=target/sweep
mkdir -p "$out"
cargo build --release --locked -q -p shellpca-cli
cli=target/release/shellpca
kappas=("$@")
[ ${#kappas[@]} -gt 0 ] || kappas=(3.333e-4 3.333e-5 3.333e-6 3.333e-7)
jsonl=$out/bending.jsonl
sets_wanted=${SETS:-cactus faust5 faust10 horse10 faces}
fresh=yes
[ -n "${SETS:-}" ] && fresh=no
[ $fresh = yes ] && : > "$jsonl"
field() { grep -o "\"$2\":[^,}]*" <<< "$1" | head -1 | cut -d: -f2-; }
list() { grep -o "\"$2\":\[[^]]*\]" <<< "$1" | head -1 | cut -d: -f2-; }

faust=$data/faust-registrations-subset
horse=$data/sumner-horse-gallop
declare -A sets=(
  [cactus]="$data/goast-cactus"
  [faust5]="$faust/tr_reg_000.ply $faust/tr_reg_003.ply $faust/tr_reg_012.off $faust/tr_reg_018.off $faust/tr_reg_019.off"
  [faust10]="$faust"
  [horse10]="$(echo "$horse"/00{01..10}.obj)"
  [faces]="$data/sumner-face-poses"
)
[ $fresh = yes ] && {
  echo "| set | κ | γ | mean: iterations, how it stopped | the mean's defects | shot frames reached, mode 1 / mode 2 (of 9, the mean included) | compactness K=1 | time (s) |"
  echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
} > "$out/bending.md"
for set in $sets_wanted; do
  for k in "${kappas[@]}"; do
    # shellcheck disable=SC2086 # the set is a list of paths
    line=$(timeout 600 "$cli" build ${sets[$set]} --kind shell --defects repair --bending-factor "$k" \
      --path-modes 2 --max-sigma 2 --frames-per-side 4 --steps-per-frame 2 --json \
      -o "$out/$set.npz" 2> "$out/$set-$k.log")
    status=$?
    if [ $status -eq 0 ]; then
      echo "{\"set\":\"$set\",\"kappa\":$k,${line#\{}" >> "$jsonl"
      reached=$(list "$line" shot_frames_reached | tr -d '[]' | sed 's|,| / |')
      k1=$(list "$line" compactness | cut -d, -f1 | tr -d '[')
      printf '| %s | %s | %.3g | %s, %s | %s | %s | %.3f | %.1f |\n' "$set" "$k" "$(field "$line" bending_weight)" \
        "$(field "$line" mean_iterations)" "$(field "$line" mean_termination | tr -d '"')" "$(field "$line" mean_defects)" \
        "$reached" "$k1" "$(field "$line" seconds)" >> "$out/bending.md"
    else
      why=$(grep -m1 -o "error: .*" "$out/$set-$k.log" | cut -c1-120)
      echo "{\"set\":\"$set\",\"kappa\":$k,\"failed\":$status}" >> "$jsonl"
      echo "| $set | $k | – | failed ($status): ${why//|/ } | | | | |" >> "$out/bending.md"
    fi
    tail -1 "$out/bending.md"
  done
done
[ "${FINGER:-yes}" = yes ] || exit 0
echo >> "$out/bending.md"
echo "| finger pair | κ | shot steps converged (of 3) | time (s) |" >> "$out/bending.md"
echo "| --- | --- | --- | --- |" >> "$out/bending.md"
for target in finger_var finger1; do
  for k in "${kappas[@]}"; do
    t0=$(date +%s.%N)
    "$cli" shoot "$data/goast-finger/finger0.ply" "$data/goast-finger/$target.ply" --steps 3 \
      --bending-factor "$k" -o "$out/shoot-$target-$k" > "$out/shoot-$target-$k.log" 2>&1
    frames=$(find "$out/shoot-$target-$k" -name '*.ply' | wc -l)
    t1=$(date +%s.%N)
    echo "| finger0 → $target | $k | $((frames > 2 ? frames - 2 : 0)) | $(echo "$t1 - $t0" | bc | cut -c1-5) |" >> "$out/bending.md"
    tail -1 "$out/bending.md"
    rm -rf "$out/shoot-$target-$k"
  done
done
