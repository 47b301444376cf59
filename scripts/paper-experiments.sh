#!/usr/bin/env bash
# The paper's experiments in closed loop: every datasets/worlds/paper_*.yaml, LiDAR-only vs fused,
# the paper's static DWA vs the predictive one (people tracked and predicted), 10 seeds:
# results/paper-experiments.{md,csv} and results/figures/. Options: see scripts/experiments.sh.
exec "$(dirname "$0")/experiments.sh" --prefix paper_ --name paper-experiments "$@"
