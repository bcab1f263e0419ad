#!/bin/sh
# Regenerates data/tracker-sim-B (docs in data/tracker-sim-B/README.md) with the project's simulator.
# PDCAL: the CLI to use (pdcal or pdcal_cpp). EXTRA: the simulate flags of the anisotropic noise,
# missing points and outliers (issue 11a), appended once that part is merged.
set -eu
PDCAL=${PDCAL:-pdcal}
EXTRA=${EXTRA:-}
out=$(dirname "$0")/../data/tracker-sim-B
# shellcheck disable=SC2086
"$PDCAL" simulate --n-identify 30 --n-verify 20 --seed 21 --noise point --repeats 3 \
  --seconds-per-config 110 --seconds-per-repeat 10 --drift-check-every 5 --drift-mm-per-h 0.012,-0.016,0 \
  $EXTRA -o "$out/measurements.csv" --truth "$out/truth.json"
