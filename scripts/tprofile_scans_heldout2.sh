# A third list of gen_tprofile scans for scripts/bench_holes.sh --scans (the same format as
# scripts/tprofile_scans.sh), written on 2026-12-25 at 65b0922, before the classification change of that
# date (issue #38 section 1, the weld-zone steep budget) was designed, and never used to choose or tune
# it: only to check that a rule chosen on the first two lists carries over. Other seeds, line and point
# spacings, noise, tilt/yaw, warp, drift, chamfer, leg and bead sizes, none of them in the first two lists.
# name | convex sag (mm, 0 for concave and flat) | gen_tprofile options
scans=(
  "h2_one_0.3_n0.05_tilt7|0.8|--sensors 1 --line-spacing 0.3 --noise 0.05 --tilt-deg 7 --seed 21"
  "h2_two_0.4_convex1.2_yaw-3|1.2|--sensors 2 --line-spacing 0.4 --point-spacing 0.25 --sag 1.2 --yaw-deg -3 --noise 0.03 --seed 22"
  "h2_one_0.18_concave_warp1|0|--sensors 1 --line-spacing 0.18 --bead concave --sag 0.6 --warp-mm 1 --noise 0.04 --seed 23"
  "h2_two_0.5_flat_tilt4_n0.045|0|--sensors 2 --line-spacing 0.5 --point-spacing 0.3 --bead flat --tilt-deg 4 --noise 0.045 --seed 24"
  "h2_one_0.1_leg5_n0.01|0.6|--sensors 1 --line-spacing 0.1 --leg 5 --sag 0.6 --noise 0.01 --seed 25"
  "h2_two_0.3_legweb8_chamfer2|0.9|--sensors 2 --line-spacing 0.3 --leg 6 --leg-web 8 --sag 0.9 --chamfer 2 --noise 0.025 --seed 26"
  "h2_one_0.45_yaw5_warp-2|0.8|--sensors 1 --line-spacing 0.45 --yaw-deg 5 --warp-mm -2 --noise 0.035 --seed 27"
  "h2_two_0.22_concave_tilt-4_drift|0|--sensors 2 --line-spacing 0.22 --bead concave --sag 1.0 --tilt-deg -4 --drift-mm 0.6 --drift-period-mm 120 --noise 0.03 --seed 28"
)
