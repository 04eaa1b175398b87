#!/usr/bin/env bash
# Redoes the paper's experiments on the real data sets (issue 7):
#   figures 2/3 analogue  mode paths of Shell (shot) vs Euclidean (linear)
#                         PCA, modes 1-2 at -2..2 sigma, rendered by the viewer
#   figure 5 analogue     a held-out face expression reconstructed with 1, 5
#                         and all modes by both models (faces: full resolution;
#                         faces-3k: simplified to the paper's 3000 vertices,
#                         with shot reconstructions)
#   figures 6-8 analogue  compactness, generalisation, specificity (shellpca eval;
#                         eval-3k: crane and faces simplified to 3000 vertices)
# Writes docs/figures/*.png|svg and target/paper/ (models, logs, times.tsv,
# JSON of every projection); docs/results.md is written from these by hand.
# One parameter rule for every set: mu = lambda = 1, gamma = (1e-5/3) diag^2
# (the CLI's default; (1e-3/3) diag^2 before session 5), mode paths at
# -2..2 sigma with 4 frames per side, shot in 2 Exp2 steps per frame (1/4
# sigma each); shapes with collapsed faces or folded hinges repaired
# (--defects repair, see `shellpca check`) for both models of every set.
#
# Needs: ../shared/data (or SHELLPCA_DATA), an X display or Xvfb (the viewer
# renders through wgpu; Mesa's software rasteriser is enough) and ImageMagick
# (montage) for the reconstruction figure.
# Usage: [PROFILE=test] scripts/paper-experiments.sh [all|modes|faces|faces-3k|eval|eval-3k] [SET...]
# (SETs limit the modes part to some of: demo horse10 horse49 cactus faust5 faust10
#  horse10-log horse49-log faust5-log faust10-log faust5-6k faust5-6k-log; the -log sets build
#  the Shell model from discrete logarithms, --tangents logarithms, instead of displacements;
#  the -6k sets first simplify FAUST 5 together to the paper's 6000 vertices)
set -euo pipefail
cd "$(dirname "$0")/.."
data=${SHELLPCA_DATA:-../shared/data}
work=target/paper
figs=docs/figures
what=${1:-all}
shift $(($# > 0 ? 1 : 0))
only=("$@")
# wanted SET: whether the modes part does SET (all of them without a list).
wanted() {
  ((${#only[@]} == 0)) && return 0
  local s
  for s in "${only[@]}"; do [ "$s" = "$1" ] && return 0; done
  return 1
}
mkdir -p "$work" "$figs"

# PROFILE=test reuses the optimised test build (target/debug) instead of a
# second cold build of the viewer in release.
profile=${PROFILE:-release}
cargo build --profile "$profile" --locked -q -p shellpca-cli -p shellpca-viewer
bin=target/$([ "$profile" = release ] && echo release || echo debug)
cli=$bin/shellpca
viewer=$bin/shellpca-viewer

if [ -z "${DISPLAY:-}" ]; then
  Xvfb :77 -screen 0 1800x1000x24 -nolisten tcp > /dev/null 2>&1 &
  xvfb=$!
  trap 'kill $xvfb' EXIT
  export DISPLAY=:77
  sleep 1
fi
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}

# timed NAME COMMAND...: runs it, logs to $work/NAME.log, appends seconds to times.tsv.
timed() {
  local name=$1
  shift
  local t0 t1
  t0=$(date +%s%N)
  if "$@" > "$work/$name.log" 2>&1; then status=ok; else status="failed ($?)"; fi
  t1=$(date +%s%N)
  printf '%s\t%s\t%s\n' "$name" "$(echo "scale=1; ($t1 - $t0) / 1000000000" | bc)" "$status" >> "$work/times.tsv"
  echo "$name: $status in $(tail -1 "$work/times.tsv" | cut -f2) s"
}

# tile IMAGE LABEL OUT: the model view of a single-mesh screenshot, labelled
# (the face reconstruction figures).
tile() {
  convert "$1" -crop 560x560+330+30 +repage -gravity North -fill white \
    -pointsize 20 -annotate +0+8 "$2" "$3"
}

paths=(--path-modes 2 --max-sigma 2 --frames-per-side 4 --steps-per-frame 2)
# Extra flags of the Shell build (the -log sets).
shell_flags=()

# modes SET INPUTS...: both models of a set and the figure of their modes.
modes() {
  local set=$1
  shift
  "$cli" check "$@" > "$work/$set-check.log" || true   # exit 1: defects found
  timed "$set-shell" "$cli" build "$@" --kind shell --defects repair "${paths[@]}" \
    ${shell_flags[@]+"${shell_flags[@]}"} --json -o "$work/$set-shell.npz"
  timed "$set-euclidean" "$cli" build "$@" --kind euclidean --defects repair "${paths[@]}" -o "$work/$set-euclidean.npz"
  if [ -f "$work/$set-shell.npz" ] && [ -f "$work/$set-euclidean.npz" ]; then
    timed "$set-figure" "$viewer" "$work/$set-shell.npz" "$work/$set-euclidean.npz" \
      --path shot --grid "$figs/${set}_modes.png" --size 1700x560
    # Vertex trajectories of mode 1 (figure 3): only where the shot path has
    # at least two frames besides the mean (shot_frames_reached counts it).
    if grep -q '"shot_frames_reached":\[[3-9]' "$work/$set-shell.log"; then
      timed "$set-trajectories" "$cli" trajectories "$work/$set-shell.npz" "$work/$set-euclidean.npz" \
        --vertices 30 -o "$figs/${set}_trajectories.png"
    fi
  fi
}

if [ "$what" = all ] || [ "$what" = modes ]; then
  if wanted demo; then
    timed demo "$cli" demo -o "$work/demo"
    timed demo-figure "$viewer" "$work/demo/models/shell.npz" "$work/demo/models/euclidean.npz" \
      --path shot --grid "$figs/demo_modes.png" --size 1700x560
    timed demo-trajectories "$cli" trajectories "$work/demo/models/shell.npz" \
      "$work/demo/models/euclidean.npz" --vertices 30 -o "$figs/demo_trajectories.png"
  fi
  horse=$data/sumner-horse-gallop
  faust=$data/faust-registrations-subset
  if wanted horse10; then modes horse10 "$horse"/00{01..10}.obj; fi
  if wanted horse49; then modes horse49 "$horse"; fi
  if wanted cactus; then modes cactus "$data"/goast-cactus; fi
  if wanted faust5; then
    modes faust5 "$faust"/tr_reg_000.ply "$faust"/tr_reg_003.ply "$faust"/tr_reg_012.off \
      "$faust"/tr_reg_018.off "$faust"/tr_reg_019.off
  fi
  if wanted faust10; then modes faust10 "$faust"; fi
  # FAUST 5 at the paper's resolution: simplified together to 6000 vertices.
  faust6k=$work/faust5-6k-shapes
  if wanted faust5-6k || wanted faust5-6k-log; then
    timed faust5-6k-simplify "$cli" simplify "$faust"/tr_reg_000.ply "$faust"/tr_reg_003.ply \
      "$faust"/tr_reg_012.off "$faust"/tr_reg_018.off "$faust"/tr_reg_019.off --vertices 6000 -o "$faust6k"
  fi
  if wanted faust5-6k; then modes faust5_6k "$faust6k"/tr_reg_{000,003,012,018,019}.obj; fi
  shell_flags=(--tangents logarithms)
  if wanted horse10-log; then modes horse10_log "$horse"/00{01..10}.obj; fi
  if wanted horse49-log; then modes horse49_log "$horse"; fi
  if wanted faust5-log; then
    modes faust5_log "$faust"/tr_reg_000.ply "$faust"/tr_reg_003.ply "$faust"/tr_reg_012.off \
      "$faust"/tr_reg_018.off "$faust"/tr_reg_019.off
  fi
  if wanted faust10-log; then modes faust10_log "$faust"; fi
  if wanted faust5-6k-log; then modes faust5_6k_log "$faust6k"/tr_reg_{000,003,012,018,019}.obj; fi
  shell_flags=()
fi

if [ "$what" = all ] || [ "$what" = faces ]; then
  faces=$data/sumner-face-poses
  held=$faces/9.obj
  train=("$faces"/face-poses.obj "$faces"/{1..8}.obj)
  "$viewer" "$held" --screenshot "$work/faces-truth.png" --size 900x600 > /dev/null 2>&1
  tile "$work/faces-truth.png" "held out (9.obj)" "$work/tile-truth.png"
  rows=()
  for kind in shell euclidean; do
    timed "faces-$kind" "$cli" build "${train[@]}" --kind "$kind" --defects repair --paths none -o "$work/faces-$kind.npz"
    [ -f "$work/faces-$kind.npz" ] || continue
    row=("$work/tile-truth.png")
    for k in 1 5 8; do
      timed "faces-$kind-k$k" "$cli" project "$work/faces-$kind.npz" "$held" -k "$k" \
        --defects repair -o "$work/faces-$kind-k$k.ply" --json
      "$viewer" "$work/faces-$kind-k$k.ply" --screenshot "$work/faces-$kind-k$k.png" --size 900x600 > /dev/null 2>&1
      tile "$work/faces-$kind-k$k.png" "$kind, K = $k" "$work/tile-$kind-$k.png"
      row+=("$work/tile-$kind-$k.png")
    done
    rows+=("${row[@]}")
  done
  if ((${#rows[@]})); then
    montage "${rows[@]}" -tile 4x -geometry +4+4 -background '#111' "$figs/faces_reconstruction.png"
  fi
fi

# Figure 5 at the paper's resolution: the faces simplified together to 3000
# vertices (`shellpca simplify`, the held-out face follows the collapses
# without choosing them), reconstructed linearly by both models and shot
# (EXP, 8 steps) by a Shell model built from discrete logarithms.
if [ "$what" = all ] || [ "$what" = faces-3k ]; then
  faces=$data/sumner-face-poses
  coarse=$work/faces3k-shapes
  timed faces3k-simplify "$cli" simplify "$faces"/face-poses.obj "$faces"/{1..8}.obj \
    --also "$faces"/9.obj --vertices 3000 -o "$coarse"
  held=$coarse/9.obj
  train=("$coarse"/face-poses.obj "$coarse"/{1..8}.obj)
  rm -f "$work"/faces3k-*.npz
  "$viewer" "$held" --screenshot "$work/faces3k-truth.png" --size 900x600 > /dev/null 2>&1
  tile "$work/faces3k-truth.png" "held out (9.obj), 3000 vertices" "$work/tile3k-truth.png"
  rows=()
  # model: NAME KIND TANGENTS SYNTHESIS-FLAGS LABEL
  for spec in "euclidean euclidean displacements linear Euclidean" \
    "shell shell displacements linear Shell,_linear" \
    "shell-shot shell displacements shot Shell,_shot" \
    "shell-log shell logarithms shot Shell_from_logarithms,_shot"; do
    read -r name kind tangents synthesis label <<< "$spec"
    label=${label//_/ }
    npz=$work/faces3k-$kind-$tangents.npz
    # (shell-shot projects onto the model shell built.)
    [ -f "$npz" ] || timed "faces3k-$kind-$tangents" "$cli" build "${train[@]}" --kind "$kind" \
      --tangents "$tangents" --defects repair --paths none -o "$npz"
    [ -f "$npz" ] || continue
    flags=()
    [ "$synthesis" = shot ] && flags=(--shot)
    row=("$work/tile3k-truth.png")
    for k in 1 5 8; do
      rec=$work/faces3k-$name-k$k.ply
      rm -f "$rec"
      timed "faces3k-$name-k$k" "$cli" project "$npz" "$held" -k "$k" ${flags[@]+"${flags[@]}"} \
        --defects repair -o "$rec" --json
      if [ -f "$rec" ]; then
        "$viewer" "$rec" --screenshot "$work/faces3k-$name-k$k.png" --size 900x600 > /dev/null 2>&1
        tile "$work/faces3k-$name-k$k.png" "$label, K = $k" "$work/tile3k-$name-$k.png"
      else
        convert -size 560x560 xc:'#111' -gravity Center -fill white -pointsize 20 \
          -annotate +0+0 "$label, K = $k:\nshooting did not converge" "$work/tile3k-$name-$k.png"
      fi
      row+=("$work/tile3k-$name-$k.png")
    done
    rows+=("${row[@]}")
  done
  if ((${#rows[@]})); then
    montage "${rows[@]}" -tile 4x -geometry +4+4 -background '#111' "$figs/faces3k_reconstruction.png"
  fi
fi

# Figures 6-8 of one set: `eval` of both models into $work/eval-SET, its
# plots copied to the figures as SET_*.
eval_figures() {
  local set=$1 shapes=$2
  timed "eval-$set" "$cli" eval "$shapes" -o "$work/eval-$set" --samples 1000 --defects repair
  for f in "$work/eval-$set"/*.svg "$work/eval-$set"/*.png; do
    if [ -f "$f" ]; then cp "$f" "$figs/${set}_$(basename "$f")"; fi
  done
}

if [ "$what" = all ] || [ "$what" = eval ]; then
  eval_figures crane "$data/vlasic-crane-40"
  eval_figures faces "$data/sumner-face-poses"
fi
# Figures 6-8 at the paper's resolution: the crane (40 frames) and the faces
# simplified together to 3000 vertices first.
if [ "$what" = all ] || [ "$what" = eval-3k ]; then
  timed crane3k-simplify "$cli" simplify "$data/vlasic-crane-40" --vertices 3000 -o "$work/crane3k-shapes"
  timed faces3k-all-simplify "$cli" simplify "$data/sumner-face-poses" --vertices 3000 -o "$work/faces3k-all-shapes"
  eval_figures crane3k "$work/crane3k-shapes"
  eval_figures faces3k "$work/faces3k-all-shapes"
fi
echo "times: $work/times.tsv"
