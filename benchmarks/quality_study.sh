#!/usr/bin/env bash
# The trajectory quality study of the README (issue 4): simulated data, SVG-Net and its
# references trained on the CPU, every predictor evaluated by the same code.
#
#   benchmarks/quality_study.sh WORK            # everything (about 6 hours on 2 cores)
#   STEPS="data svgnet eval" benchmarks/quality_study.sh WORK   # some steps only
#
# Data: 20,000 training scenes from 6 towns (the SUMO grid town, 10,000 scenes, and five
# random-network towns, 2,000 each); validation from the grid town with another seed; two
# towns never trained on (a spider-web network and a sixth random network). Each training
# run has a wall-clock budget (--max-minutes), one thread per run (OMP_NUM_THREADS=1), so two
# runs can share a 2-core machine. Prints one Markdown table per evaluation split.
set -euo pipefail
W=${1:?usage: quality_study.sh WORK}
STEPS=${STEPS:-"data svgnet k6 goal2 k1-bezier two-threads mirror warp references ablate eval continue"}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
BIN=$(cd "$(dirname "$0")/.." && pwd)/.venv/bin
SVGKIT=$BIN/svgkit
SVGNET=$BIN/svgnet
S=$W/scenes
R=$W/runs
has() { [[ " $STEPS " == *" $1 "* ]]; }
# evaluate_runs TTA RUN...: constant velocity and each run's best.pt on the three evaluation
# splits, with svgnet eval --tta TTA (auto: runs trained with --mirror are mirror-averaged).
evaluate_runs() {
    local tta=$1; shift
    local ckpts=()
    for run in "$@"; do ckpts+=(--checkpoint "$R/$run/best.pt"); done
    for split in val spider val-rand; do
        echo "## $split (--tta $tta)"
        $SVGNET eval "$S/$split" --baseline cv --tta "$tta" "${ckpts[@]}"
    done
}

sim() {  # name scenes network seed target
    [ -d "$S/$5" ] && return
    $SVGKIT simulate sumo "$W/sim/$1" --scenes "$2" --network "$3" --seed "$4" --workers 2
    $SVGKIT convert argoverse "$W/sim/$1/data" "$S/$5" --maps "$W/sim/$1/map_files" --workers 2
}

if has data; then
    sim grid7 10000 grid 7 train/grid
    for seed in 11 12 13 14 15; do sim "rand$seed" 2000 random "$seed" "train/rand/s$seed"; done
    sim grid8 1000 grid 8 val
    sim spider9 1000 spider 9 spider
    sim rand21 1000 random 21 val-rand
    for d in train val spider val-rand; do $SVGNET cache "$S/$d" --workers 2; done
fi

# --mirror 0: every step measured before mirroring became SVG-Net's default; the mirror step
# gives its own (a later --mirror wins).
TRAIN=(--val "$S/val" --lr 1e-3 --batch-size 32 --mirror 0)
# The runs measured before the averaged weights, the budget's cosine and the Bézier default.
OLD=(--ema 0 --schedule step --future points)
has svgnet && $SVGNET train "$S/train" "${TRAIN[@]}" --out "$R/svgnet" --preset cpu --epochs 16 --max-minutes 55 "${OLD[@]}"
# Issue 13: K = 6 with the mean-mode loss and Bézier futures, 40 minutes on both cores (no thread cap).
has k6-bezier && env -u OMP_NUM_THREADS $SVGNET train "$S/train" "${TRAIN[@]}" --out "$R/k6-bezier-40" --preset cpu --modes 6 --ema 0 --schedule step \
    --future bezier --future-segments 2 --max-minutes 40
# Issue 13 goal 2 with the cosine schedule over the budget and the averaged weights (the defaults
# since): K = 1 and K = 6 (Bézier) side by side, one thread each, 40 minutes; logs in WORK.
if has goal2; then
    $SVGNET train "$S/train" "${TRAIN[@]}" --out "$R/k1-40" --preset cpu --max-minutes 40 --future points >"$W/k1-40.log" 2>&1 &
    $SVGNET train "$S/train" "${TRAIN[@]}" --out "$R/k6-40" --preset cpu --modes 6 --future bezier \
        --future-segments 2 --max-minutes 40 >"$W/k6-40.log" 2>&1 &
    wait
    for split in val spider val-rand; do
        echo "## $split"
        $SVGNET eval "$S/$split" --baseline cv --checkpoint "$R/k1-40/best.pt" --checkpoint "$R/k6-40/best.pt"
    done
fi
# The same K = 1 run with Bézier futures (smooth by construction), one thread, 40 minutes.
has k1-bezier && $SVGNET train "$S/train" "${TRAIN[@]}" --out "$R/k1-bezier-40" --preset cpu --future bezier \
    --future-segments 2 --max-minutes 40
# Issue 13's own recipe: each run alone on the machine with both threads, 40 minutes, K = 1 and
# K = 6, with the default 64 map paths and with the nearest 32 (what svgnet train advises a CPU).
if has two-threads; then
    for run in "k1-2t" "k1-p32 --max-paths 32" "k6-2t --modes 6" "k6-p32 --modes 6 --max-paths 32"; do
        set -- $run
        name=$1; shift
        env -u OMP_NUM_THREADS $SVGNET train "$S/train" "${TRAIN[@]}" --out "$R/$name" --preset cpu --max-minutes 40 "$@" \
            >"$W/$name.log" 2>&1
    done
    for split in val spider val-rand; do
        echo "## $split"
        env -u OMP_NUM_THREADS $SVGNET eval "$S/$split" --baseline cv --checkpoint "$R/k1-2t/best.pt" \
            --checkpoint "$R/k1-p32/best.pt" --checkpoint "$R/k6-2t/best.pt" --checkpoint "$R/k6-p32/best.pt"
    done
fi
# Mirrored scenes (--mirror) and test-time mirror averaging (eval --tta): with and without,
# side by side, one thread each, 40 minutes, the nearest 32 map paths; K = 6 with seeds 0, 1 and
# 2, K = 1 with seeds 0 and 1 (run names without a suffix are seed 0's).
if has mirror; then
    for d in train val spider val-rand; do $SVGNET cache "$S/$d" --workers 2 --max-paths 32; done  # once, not by both runs
    runs=()
    for run in "6 0" "1 0" "6 1" "1 1" "6 2"; do
        set -- $run
        k=$1 seed=$2 suffix=$([ "$2" = 0 ] || echo "-seed$2")
        for m in 0 0.5; do
            runs+=("k$k-mirror$m$suffix")
            $SVGNET train "$S/train" "${TRAIN[@]}" --out "$R/k$k-mirror$m$suffix" --preset cpu --modes $k \
                --max-paths 32 --mirror $m --seed $seed --max-minutes 40 >"$W/k$k-mirror$m$suffix.log" 2>&1 &
        done
        wait
    done
    evaluate_runs auto "${runs[@]}"   # the --mirror 0.5 runs mirror-averaged
    evaluate_runs off "${runs[@]}"    # and as they are
fi
# Warped scenes (--warp 0.2) against the plain K = 6 runs of the mirror step (seeds 0 and 1,
# the latter run here too): one thread each, side by side, 40 minutes, the nearest 32 map paths.
if has warp; then
    for d in train val spider val-rand; do $SVGNET cache "$S/$d" --workers 2 --max-paths 32; done
    # The plain runs, where the mirror step left none: side by side as they were measured.
    for seed in 0 1; do
        base=$R/k6-mirror0$([ $seed = 0 ] || echo "-seed$seed")
        [ -f "$base/best.pt" ] || $SVGNET train "$S/train" "${TRAIN[@]}" --out "$base" --preset cpu --modes 6 \
            --max-paths 32 --seed $seed --max-minutes 40 >"$W/$(basename "$base").log" 2>&1 &
    done
    wait
    for seed in 0 1; do
        $SVGNET train "$S/train" "${TRAIN[@]}" --out "$R/k6-warp0.2-seed$seed" --preset cpu --modes 6 --max-paths 32 \
            --warp 0.2 --seed $seed --max-minutes 40 >"$W/k6-warp0.2-seed$seed.log" 2>&1 &
    done
    wait
    evaluate_runs auto k6-mirror0 k6-mirror0-seed1 k6-warp0.2-seed0 k6-warp0.2-seed1
fi
has k6 && $SVGNET train "$S/train" "${TRAIN[@]}" --out "$R/svgnet-k6" --preset cpu --modes 6 --epochs 8 --max-minutes 20 "${OLD[@]}"
if has references; then
    $SVGNET train "$S/train" "${TRAIN[@]}" --out "$R/lstm" --model lstm --epochs 50 --max-minutes 10
    $SVGNET train "$S/train" "${TRAIN[@]}" --out "$R/mlp" --model mlp --epochs 50 --max-minutes 10
fi
# The ablation table: two ablations side by side (one thread each), then the paper's row with
# points futures beside the first one's last row.
if has ablate; then
    ABL=(--val "$S/val" --preset cpu --lr 1e-3 --epochs 4 --max-minutes 5 --mirror 0)
    $SVGNET ablate "$S/train" "${ABL[@]}" --out "$R/ablate/a" \
        --rows history,history+scene,history+scene+agents,raster-resnet18 >"$W/ablate-a.log" 2>&1 &
    { $SVGNET ablate "$S/train" "${ABL[@]}" --out "$R/ablate/b" --rows mlp-path-encoder,transformer-history,shared-layers
      $SVGNET ablate "$S/train" "${ABL[@]}" --out "$R/ablate/c" --rows history+scene+agents --future points
    } >"$W/ablate-b.log" 2>&1 &
    wait
    cat "$R/ablate/a/ablation.md" "$R/ablate/b/ablation.md" "$R/ablate/c/ablation.md"
fi

if has eval; then
    for split in val spider val-rand; do
        echo "## $split"
        $SVGNET eval "$S/$split" --baseline cv --baseline nn --train "$S/train" \
            --checkpoint "$R/lstm/best.pt" --checkpoint "$R/mlp/best.pt" \
            --checkpoint "$R/svgnet/best.pt" --checkpoint "$R/svgnet-k6/best.pt"
    done
fi

# Beyond the hour: the same SVG-Net run continued for 30 more minutes, then evaluated again.
if has continue; then
    cp -r "$R/svgnet" "$R/svgnet-55min"
    $SVGNET train "$S/train" "${TRAIN[@]}" --out "$R/svgnet" --preset cpu --epochs 16 --max-minutes 30 --resume "${OLD[@]}"
    for split in val spider val-rand; do $SVGNET eval "$S/$split" --checkpoint "$R/svgnet/best.pt"; done
fi
