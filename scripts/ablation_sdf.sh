#!/usr/bin/env bash
# Ablation of the SDF network at a reduced, equal step budget (docs/MODEL_CARD.md, "Ablation and
# candidate models"): each variant trains from its initial weights (lite0: ImageNet; slim: from
# scratch) on the ground-truth camera for STEPS steps, one after the other on the same cores, then
# is exported with model 0.6.2's camera network and scored by the suite on the v0.4.1 suite's shapes.
#   STEPS=2000 scripts/ablation_sdf.sh lite0 lite0-objects slim lite0-224
# Variants: lite0 (every training shape: 13 categories + category-free), lite0-objects (the 13
# categories only), slim (quarter-width VGG-16 from scratch, every shape), lite0-224 (224-px input).
# Resumable: a stopped variant continues from runs/abl_sdf_VARIANT to STEPS; a finished evaluation is kept.
set -euo pipefail
cd "$(dirname "$0")/.."
. .venv/bin/activate
steps=${STEPS:-2000}
pose=models/checkpoints/lite0_camera_candidate.pt
objects=$(python -c "from models.shapes.registry import OBJECT_CATEGORIES; print(','.join(OBJECT_CATEGORIES))")
for variant in "$@"; do
  case $variant in
    lite0) extra=(--preset lite0) ;;
    lite0-objects) extra=(--preset lite0 --categories "$objects") ;;
    slim) extra=(--preset slim) ;;
    lite0-224) extra=(--preset lite0 --input-px 224) ;;
    *) echo "unknown variant: $variant" >&2; exit 2 ;;
  esac
  run=runs/abl_sdf_$variant
  python -m models.train --data data/v2 --out "$run" --train sdf "${extra[@]}" --augment --framing \
    --uniform-share 0.75 --lr 2e-4 --warmup-steps 200 --total-steps "$steps" --steps "$steps" \
    --val-every 500 --val-items 192 --val-views 4 --threads 2 --workers 1
  [ -f "$run/eval/DONE" ] && continue
  scripts/evaluate_candidate.sh "$run" "$run/eval" "$pose"
  touch "$run/eval/DONE"
done
