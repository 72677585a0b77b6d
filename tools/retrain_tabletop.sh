#!/usr/bin/env bash
# Retrain the shipped tabletop model (models/slotlifter-tabletop.pt, stage 10) from random weights:
#
#     bash tools/retrain_tabletop.sh [DATA] [RUNS]      # defaults: data/tabletop-64 runs/retrain
#     bash tools/retrain_tabletop.sh --print [DATA] [RUNS]   # what it would run now, nothing run
#     bash tools/retrain_tabletop.sh --also CHANGE.yaml [DATA] [RUNS]   # CHANGE applied over every training stage's recipe
#
# DATA is made by `slotlifter sim generate` (README, "Simulated data"). Stop it at any point and
# run it again: a finished stage is skipped, a stopped one resumes from its last checkpoint
# (`--resume` continues exactly). What each stage is for: models/slotlifter-tabletop.md.
# A run whose density dies (nothing rendered for 100 steps: `DeadDensityError`; the first stage did
# so with seed 0 here in session 48) stops the script: move its folder away, give its config
# another `train.seed`, run the script again.
set -euo pipefail

run=""
also=()
if [[ "${1:-}" == "--print" ]]; then run="echo"; shift; fi
# --also: a change tried on the whole chain (say a model option); its run folders are then its own, not the recipe's.
if [[ "${1:-}" == "--also" ]]; then
    if [[ ! -f "${2:-}" ]]; then echo "retrain_tabletop.sh: --also needs a YAML file, got '${2:-}'" >&2; exit 2; fi
    also=(--config "$2"); shift 2
fi
# A flag anywhere else (a --print after the folders, --print after --also) would otherwise start a real run: refuse it.
for arg in "$@"; do
    if [[ "$arg" == -* ]]; then echo "retrain_tabletop.sh: unknown or misplaced option $arg (--print goes first)" >&2; exit 2; fi
done
if (( $# > 2 )); then echo "retrain_tabletop.sh: at most two arguments, DATA and RUNS; got $#: $*" >&2; exit 2; fi
data="${1:-data/tabletop-64}"
runs="${2:-runs/retrain}"
recipe="models/slotlifter-tabletop.run"
labels="$runs/rgbd-labels"

# stage NAME STEPS CONFIG INIT [labels]: train $runs/NAME to STEPS steps from INIT's weights
# (INIT "-" for random weights; "labels" adds the RGB-D labels); leaves $runs/NAME/checkpoints/step_<STEPS>.pt.
stage() {
    local name="$1" steps="$2" config="$3" init="$4" with_labels="${5:-}"
    local out="$runs/$name" final
    final="$out/checkpoints/$(printf 'step_%07d.pt' "$steps")"
    local args=(--preset tabletop-small --data "$data" --out "$out" --steps "$steps" --config "$recipe/$config" "${also[@]}")
    if [[ -n "$with_labels" ]]; then args+=(--pseudo-labels "$labels"); fi
    if [[ -f "$final" ]]; then return; fi
    if compgen -G "$out/checkpoints/step_*.pt" > /dev/null; then
        args+=(--resume)
    elif [[ "$init" != "-" ]]; then
        args+=(--init-from "$init")
    fi
    $run slotlifter train "${args[@]}"
}

# export_stage CHECKPOINT CONFIG OUT: CHECKPOINT with CONFIG's inference options, in fp16, as OUT
export_stage() {
    local checkpoint="$1" config="$2" out="$3"
    if [[ -f "$out" ]]; then return; fi
    $run python tools/set_model_options.py "$checkpoint" --half --out "$out" --config "$recipe/$config"
}

$run slotlifter pseudo-labels --rgbd tabletop-small --data "$data" --out "$labels" --roles source novel
# stage 8: the partition from random weights (session 29's recipe, seed 2), the depth loss raised, then the colour path three times
stage scratch 5000 session48/scratch-guided-seed2.yaml - labels
stage depth 1000 session29/depth1.yaml "$runs/scratch/checkpoints/step_0005000.pt" labels
stage colour 2500 session29/colour.yaml "$runs/depth/checkpoints/step_0001000.pt"
stage colour-p64 1000 session30/colour-p64.yaml "$runs/colour/checkpoints/step_0002500.pt"
stage colour-measured 500 session32/colour-measured.yaml "$runs/colour-p64/checkpoints/step_0001000.pt"
export_stage "$runs/colour-measured/checkpoints/step_0000500.pt" session32/ship.yaml "$runs/stage8.pt"
# stage 9: half of the rays on the objects, then the colour path
stage objrays 3000 session37/objrays-ft.yaml "$runs/stage8.pt" labels
stage objrays-colour 250 session37/colour-objrays.yaml "$runs/objrays/checkpoints/step_0003000.pt"
export_stage "$runs/objrays-colour/checkpoints/step_0000250.pt" session43/ship.yaml "$runs/stage9.pt"
# stage 10 (shipped): a tenth of the rays on the borders of touching objects, then the colour path
stage edges 1500 session44/edges10-ft.yaml "$runs/stage9.pt" labels
stage edges-colour 250 session44/colour-edges10.yaml "$runs/edges/checkpoints/step_0001500.pt"
export_stage "$runs/edges-colour/checkpoints/step_0000250.pt" session59/ship.yaml "$runs/slotlifter-tabletop.pt"
$run slotlifter eval --checkpoint "$runs/slotlifter-tabletop.pt" --data "$data" --split test --points-per-ray 64 \
    --no-source-colour --out "$runs/eval-test" --resume
