#!/usr/bin/env bash
# People crossing, coming head-on and walking alongside (datasets/worlds/people_*.yaml, issue 15),
# LiDAR-only vs fused, the paper's static DWA vs the predictive one, 10 seeds:
# results/people-experiments.{md,csv} and results/figures/. Options: see scripts/experiments.sh.
exec "$(dirname "$0")/experiments.sh" --prefix people_ --name people-experiments "$@"
