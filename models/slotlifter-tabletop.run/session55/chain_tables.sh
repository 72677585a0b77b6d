#!/usr/bin/env bash
# Session 55: the whole retraining chain with the encoder reading the rig's depth (runs/depthchain, made by
# `bash tools/retrain_tabletop.sh --also models/slotlifter-tabletop.run/session53/depth-input.yaml data/tabletop-64
# runs/depthchain`) against the same chain without it (sessions 48-49's retraining, the same seeds and recipes), stage
# by stage, as each run's own validation logged it (val-3 for the first two stages, val-6 after; 32 samples a ray, 64 from colour-p64 on).
#     bash models/slotlifter-tabletop.run/session55/chain_tables.sh > models/slotlifter-tabletop.run/session55/chain-vs-retrain-val-rows.md
set -euo pipefail
R=models/slotlifter-tabletop.run
echo "Made by: \`bash $R/session55/chain_tables.sh\`"
for pair in scratch:session48/retrain-scratch-seed2 depth:session48/retrain-depth colour:session49/retrain-colour \
        colour-p64:session49/retrain-colour-p64 colour-measured:session49/retrain-colour-measured \
        objrays:session49/retrain-objrays objrays-colour:session49/retrain-objrays-colour \
        edges:session49/retrain-edges edges-colour:session49/retrain-edges-colour; do
    stage="${pair%%:*}"; without="$R/${pair#*:}-metrics.jsonl"; with="$R/session55/depthchain-$stage-metrics.jsonl"
    [[ -f "$with" ]] || continue
    echo; echo "## $stage"
    metrics="fg_ari nv_fg_ari ari psnr"
    if [[ "$stage" == *colour* ]]; then metrics="psnr ssim"; fi  # the partition is frozen there
    for metric in $metrics; do
        echo
        python tools/plot_val_curves.py --metric "$metric" --table "without depth=$without" "depth input=$with"
    done
done
