#!/usr/bin/env bash
# Split one render into sample pieces, render them with GNU parallel (here,
# or across machines with its --sshlogin), and merge them: the result is
# the full render's image, to the rounding of the sums' grouping.
#
#   scripts/render_parallel.sh SCENE.toml OUT.exr [PIECES] [SPP]
#
# PIECES defaults to 4, SPP to the scene's render.spp (read with
# `render info`). Pieces go to a temporary folder next to OUT.
set -euo pipefail
scene=$1; out=$2; pieces=${3:-4}
render=${RENDER:-render}
command -v "$render" >/dev/null || render="$(dirname "$0")/../target/release/render"
spp=${4:-$("$render" info "$scene" | sed -nE '1s/.*, ([0-9]+) spp.*/\1/p')}
dir=$(mktemp -d "$(dirname "$out")/.pieces.XXXXXX")
trap 'rm -rf "$dir"' EXIT
# Piece i renders samples [i*spp/pieces, (i+1)*spp/pieces).
seq 0 $((pieces - 1)) | parallel --halt now,fail=1 \
  "$render" "$scene" -o "$dir/piece{}.exr" --spp "$spp" -q --threads 1 \
  --samples '$(( {} * '"$spp"' / '"$pieces"' ))..$(( ({} + 1) * '"$spp"' / '"$pieces"' ))'
"$render" merge "$dir"/piece*.exr -o "$out"
