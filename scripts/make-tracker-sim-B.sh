#!/bin/sh
# Regenerates data/tracker-sim-B (docs in data/tracker-sim-B/README.md) with the project's simulator:
# anisotropic tracker noise (the default), missing points, gross outliers and a tracker drift.
# PDCAL: the CLI to use (pdcal or pdcal_cpp).
set -eu
PDCAL=${PDCAL:-pdcal}
out=$(dirname "$0")/../data/tracker-sim-B
"$PDCAL" simulate --n-identify 30 --n-verify 20 --seed 21 --noise point --repeats 3 \
  --noise-model anisotropic --missing-fraction 0.03 --outliers 3 --outlier-mm 1.0 \
  --seconds-per-config 110 --seconds-per-repeat 10 --drift-check-every 5 --drift-mm-per-h 0.012,-0.016,0 \
  -o "$out/measurements.csv" --truth "$out/truth.json"
