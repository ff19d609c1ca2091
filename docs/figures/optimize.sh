#!/bin/sh
# Regenerates docs/figures/optimize_*_axis.png and the numbers of docs/optimize.md:
# the integrated design against the sequential one on both bundled axes.
set -e
cd "$(dirname "$0")/../.."
SCREWS=16x5,16x10,16x16,20x5,20x20,25x5,25x10,25x25,32x5,32x10,32x20,32x32,40x5,40x10
OUT=${OUT:-/tmp/feeddrive-optimize}
feeddrive optimize examples/xy_table_lower_axis.toml --vary screw.model=$SCREWS \
    --vary motor.model=SGM7J-08A,SGMSH-10A,SGMSH-15A,SGMSH-20A,SGM7A-15A,SGM7G-09A \
    --vary controller.kp=30:600:log --vary controller.kv=20:1000:log \
    --objective bandwidth_rad_s:max --objective abbe_offset_m \
    --evaluations 20000 --sequential --overwrite --out "$OUT/lower" --json > "$OUT-lower.json"
feeddrive optimize examples/xy_table_upper_axis.toml --vary screw.model=$SCREWS \
    --vary motor.model=SGMAH-02A,SGMAH-04A,SGMAH-08A,SGM7J-02A,SGM7J-04A,SGM7J-06A \
    --vary controller.kp=30:600:log --vary controller.kv=5:1000:log \
    --objective bandwidth_rad_s:max --objective abbe_offset_m \
    --evaluations 20000 --sequential --overwrite --out "$OUT/upper" --json > "$OUT-upper.json"
cp "$OUT/lower/front.png" docs/figures/optimize_lower_axis.png
cp "$OUT/upper/front.png" docs/figures/optimize_upper_axis.png
cat "$OUT-lower.json" "$OUT-upper.json"
