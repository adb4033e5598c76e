#!/usr/bin/env bash
# Ablation at a reduced budget: SDF-only trainings of every variant (1 thread each, same
# minutes, same data), then export each with the default run's pose network.
#   MIN=6 scripts/ablation.sh two-stream one-stream   (variants to train, run in parallel)
set -u
cd "$(dirname "$0")/.."
. .venv/bin/activate
export OMP_NUM_THREADS=1
MIN=${MIN:-6}
run() {
  python -m models.train --data data/easy137 --out runs/ablation_$1 --preset slim --train sdf --variant $1 \
    --lr 3e-4 --batch 8 --points 1024 --max-minutes $MIN --val-every 200 --val-items 48 --threads 1 \
    > logs/ablation_$1.log 2>&1
  python -m export.onnx_export --checkpoint runs/ablation_$1/checkpoint.pt --pose-checkpoint runs/default/checkpoint.pt \
    --out runs/ablation_$1/onnx --model-version ablation-$1 > /dev/null 2>&1
}
for v in "$@"; do run $v & done
wait
