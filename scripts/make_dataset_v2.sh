#!/usr/bin/env bash
# The v2 training set: 13 categories x 300 shapes (seeds 0-299; seeds >= 200 draw the extended
# sub-types of chair, table, lamp and bench, docs/DATA.md) + 2600 freeform shapes, 24 views each
# at 137 px (easy regime), made in ten resumable rounds so that a stopped run leaves a balanced
# set: round k adds category seeds 20k..20k+19 and 200+10k..200+10k+9, and freeform seeds
# 260k..260k+259.  Each generate call ends by rewriting the index (splits.json with the heldout
# families).
#   scripts/make_dataset_v2.sh [OUT=data/v2] [JOBS=2] [ROUNDS=10]
# ROUNDS=8 gives 13 x 240 + 2080 = 5,200 shapes.
set -euo pipefail
out=${1:-data/v2}
jobs=${2:-2}
rounds=${3:-10}
common=(--out "$out" --views 24 --size 137 --regime easy --no-aux --jobs "$jobs")
categories=(airplane bench cabinet car chair display lamp loudspeaker rifle sofa table telephone watercraft)
for k in $(seq 0 $((rounds - 1))); do
  python -m models.data generate "${common[@]}" --categories "${categories[@]}" --seed $((20 * k)) --per-category 20
  python -m models.data generate "${common[@]}" --categories "${categories[@]}" --seed $((200 + 10 * k)) --per-category 10
  python -m models.data generate "${common[@]}" --categories freeform --seed $((260 * k)) --per-category 260
done
