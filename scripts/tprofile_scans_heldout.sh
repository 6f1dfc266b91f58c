# A second list of gen_tprofile scans for scripts/bench_holes.sh --scans (the same format as
# scripts/tprofile_scans.sh), written on 2026-12-25 after the flat-cell and rate changes of that date
# had been chosen on the first list, to check that they carry over: other seeds, line and point
# spacings, noise, disturbances and bead sizes, none of them in the first list.
# name | convex sag (mm, 0 for concave and flat) | gen_tprofile options
scans=(
  "h_two_0.2_n0.015_s11|0.7|--sensors 2 --line-spacing 0.2 --noise 0.015 --sag 0.7 --seed 11"
  "h_one_0.35_tilt-6_n0.035|0.8|--sensors 1 --line-spacing 0.35 --tilt-deg -6 --noise 0.035 --seed 12"
  "h_two_concave_yaw4_0.3|0|--sensors 2 --line-spacing 0.3 --bead concave --yaw-deg 4 --noise 0.02 --seed 13"
  "h_one_0.12_convex_leg8|1.1|--sensors 1 --line-spacing 0.12 --leg 8 --sag 1.1 --noise 0.02 --seed 14"
  "h_two_0.45_n0.04_warp1.5|0.8|--sensors 2 --line-spacing 0.45 --point-spacing 0.25 --noise 0.04 --warp-mm 1.5 --seed 15"
  "h_one_flat_0.25_tilt3|0|--sensors 1 --line-spacing 0.25 --bead flat --tilt-deg 3 --noise 0.025 --seed 16"
  "h_two_leg4_0.2_n0|0.5|--sensors 2 --line-spacing 0.2 --leg 4 --sag 0.5 --noise 0 --seed 17"
  "h_one_concave_leg7_0.3_ramp|0|--sensors 1 --line-spacing 0.3 --bead concave --leg 7 --ramp --noise 0.03 --seed 18"
  "h_two_0.35_drift|0.8|--sensors 2 --line-spacing 0.35 --drift-mm 1 --drift-period-mm 80 --noise 0.02 --seed 19"
  "h_one_0.2_yaw-8_warp2.5|0.9|--sensors 1 --line-spacing 0.2 --yaw-deg -8 --warp-mm 2.5 --sag 0.9 --noise 0.045 --seed 20"
)
