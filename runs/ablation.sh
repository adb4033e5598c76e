#!/usr/bin/env bash
# Ablation at a reduced budget: SDF-only trainings of every variant (1 thread each, 2 at a time),
# then evaluation with the ground-truth camera on the thin-structure categories' test shapes.
set -u
cd /work/main
. .venv/bin/activate
export OMP_NUM_THREADS=1
MIN=${MIN:-7}
run() { python -m models.train --data data/easy137 --out runs/ablation_$1 --preset slim --train sdf --variant $1 --lr 3e-4 --batch 8 --points 1024 --max-minutes $MIN --val-every 200 --val-items 48 --threads 1 > logs/ablation_$1.log 2>&1; }
run two-stream & run one-stream & wait
run global & run binary & wait
for v in two-stream one-stream global binary; do
  python -m export.onnx_export --checkpoint runs/ablation_$v/checkpoint.pt --pose-checkpoint runs/default/checkpoint.pt --out runs/ablation_$v/onnx --model-version ablation-$v > /dev/null 2>&1
done
echo done > logs/ablation.done
