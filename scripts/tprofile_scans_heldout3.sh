# A fourth list of gen_tprofile scans for scripts/bench_holes.sh --scans (the same format as
# scripts/tprofile_scans.sh), written on 2026-12-25 at e6802ab, before any change to the lone-cell rule of
# 93a8d37 was designed, and never used to choose or tune one: only to check that a rule chosen on the
# other lists carries over. Seeds 31-36; two noisy tilted scans (noise 0.04-0.05 mm, tilt 5-8 degrees),
# one with one sensor and one with two, the others across the same ranges as the other lists.
# name | convex sag (mm, 0 for concave and flat) | gen_tprofile options
scans=(
  "h3_one_0.25_n0.045_tilt6|0.8|--sensors 1 --line-spacing 0.25 --noise 0.045 --tilt-deg 6 --seed 31"
  "h3_two_0.35_n0.05_tilt-8|0.9|--sensors 2 --line-spacing 0.35 --noise 0.05 --tilt-deg -8 --sag 0.9 --seed 32"
  "h3_one_0.4_concave_n0.04_tilt5|0|--sensors 1 --line-spacing 0.4 --bead concave --sag 0.7 --noise 0.04 --tilt-deg 5 --point-spacing 0.25 --seed 33"
  "h3_two_0.15_flat_yaw-6|0|--sensors 2 --line-spacing 0.15 --bead flat --yaw-deg -6 --noise 0.02 --seed 34"
  "h3_one_0.2_leg7_warp-1.5_drift|1.0|--sensors 1 --line-spacing 0.2 --leg 7 --sag 1.0 --warp-mm -1.5 --drift-mm 0.8 --drift-period-mm 90 --noise 0.03 --seed 35"
  "h3_two_0.5_chamfer1.5_n0.01|0.7|--sensors 2 --line-spacing 0.5 --point-spacing 0.3 --chamfer 1.5 --sag 0.7 --noise 0.01 --seed 36"
)
