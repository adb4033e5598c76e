#!/usr/bin/env bash
# A training run's best SDF network, exported with a camera network, scored by the suite on
# exactly the shapes of a baseline's suite run (docs/EVALUATION.md):
#   scripts/evaluate_candidate.sh RUN OUT [POSE_CHECKPOINT] [BASELINE_SUITE] [PARTS...]
#     RUN              training run folder (its best.pt; checkpoint.pt when there is no best.pt)
#     OUT              where the exported model (OUT/model) and the suite report (OUT/suite) go
#     POSE_CHECKPOINT  camera network (default: the shipped one, models/checkpoints/default.pt)
#     BASELINE_SUITE   the suite folder whose shape ids are reused (default: docs/eval/v0.4.1_suite)
#     PARTS            suite parts (default: synthetic real car); the paper's exact EMD is skipped
# The synthetic shapes of the baseline must be in data/v2 (the suite names any that are not).
set -euo pipefail
run=${1:?RUN folder}
out=${2:?OUT folder}
pose=${3:-models/checkpoints/default.pt}
baseline=${4:-docs/eval/v0.4.1_suite}
shift $(($# < 4 ? $# : 4))
parts=("$@")
[ ${#parts[@]} -gt 0 ] || parts=(synthetic real car)
ckpt=$run/best.pt
[ -f "$ckpt" ] || ckpt=$run/checkpoint.pt
step=$(python -c "import torch,sys; print(torch.load(sys.argv[1], weights_only=True)['step'])" "$ckpt")
python -m export.onnx_export --checkpoint "$ckpt" --pose-checkpoint "$pose" --out "$out/model" \
  --model-version "candidate-$(basename "$run")-$step"
for part in "${parts[@]}"; do
  case $part in
    synthetic)
      python -m models.evaluate_suite --model "$out/model" --data data/v2 --out "$out/suite" --parts synthetic \
        --splits test heldout --shape-ids "$baseline/results.json" --no-emd ;;
    real | car)
      python -m models.evaluate_suite --model "$out/model" --out "$out/suite" --parts "$part" --no-emd ;;
    *)
      python -m models.evaluate_suite --model "$out/model" --data data/v2 --out "$out/suite" --parts "$part" --no-emd ;;
  esac
done
