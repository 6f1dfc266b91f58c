# The gen_tprofile scans of issue #38's wider range (line spacing 0.1-0.5 mm, noise 0-0.05 mm, one and
# two sensors, tilt, yaw, warp, concave, convex and flat beads; never tuned on), sourced by
# scripts/bench_holes.sh (quality against VoxelGrid) and scripts/bench_user.sh (throughput as a user
# measures it), so both judge the same scans.
# name | convex sag (mm, 0 for concave and flat) | gen_tprofile options
scans=(
  "two_0.25_n0.02|0.8|--sensors 2 --noise 0.02"
  "one_tilt5_yaw3|0.8|--sensors 1 --tilt-deg 5 --yaw-deg 3 --noise 0.03"
  "one_concave_warp2|0|--sensors 1 --bead concave --warp-mm 2 --noise 0.02"
  "two_dense_0.1|0.8|--sensors 2 --line-spacing 0.1 --noise 0.01"
  "two_0.5_n0.05_tilt-8|0.9|--sensors 2 --line-spacing 0.5 --noise 0.05 --point-spacing 0.3 --sag 0.9 --tilt-deg -8"
  "two_flat_0.3|0|--sensors 2 --line-spacing 0.3 --point-spacing 0.3 --bead flat --noise 0.02 --seed 5"
  "one_concave10_yaw-6_0.4|0|--sensors 1 --line-spacing 0.4 --point-spacing 0.3 --bead concave --leg 10 --sag 1.29 --tilt-deg -3 --yaw-deg -6 --noise 0.02"
  "one_0.5_concave_n0.05|0|--sensors 1 --line-spacing 0.5 --bead concave --noise 0.05"
  "two_convex_warp3_n0|0.8|--sensors 2 --warp-mm 3 --noise 0 --yaw-deg 2"
  "one_0.15_convex_n0.04|1.0|--sensors 1 --line-spacing 0.15 --sag 1.0 --noise 0.04 --seed 9"
)
