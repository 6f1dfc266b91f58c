#!/usr/bin/env bash
# Loopback ingest benchmark: the scanner emulator (`seamstream sim --udp`) replays the simulator's
# default two-sensor scan (one pass simulated and encoded up front, 2,001 travel steps, looped for
# the duration with the travel and sequence carried on) at RATE travel steps a second for SECONDS;
# `seamstream run --source udp://` receives, reassembles, reduces and (with --seam) extracts the
# seam on the same machine: the sender, the receiving thread and the stage threads share its cores.
#
#   scripts/bench_udp.sh [OPTIONS] RATE [SECONDS=60] [POINTS=1280] [PORT=47200]
#   scripts/bench_udp.sh [OPTIONS] --search LO HI [SECONDS=60] [POINTS=1280] [PORT=47200]
#     --seam          the seam stage on too (run --seam)
#     --threads N     run --threads N (the reduction split by sensor over N lane threads)
#     --rcvbuf BYTES  the socket receive buffer asked for (run --rcvbuf; default run's, 32 MiB)
#     --ring N        profiles between the receiving and the stage thread (run --ring; default run's, 4096)
#     --seam-thread on|off|auto  run --seam-thread (default run's, auto: the seam on a thread of its own
#                     with 4 or more hardware threads)
#     --search LO HI  bisect [LO, HI] to the highest rate with zero loss over SECONDS
#     --step S        the search's resolution, steps a second (default 250)
#
# The receiver ends 8 s after the last datagram (its idle time counts from its start, and the
# emulator's encoding of one pass of 1,280-point profiles up front takes seconds on a loaded VM).
# Each run prints one JSON line: the rate asked and achieved by the sender, every loss counter
# (profiles lost or incomplete in reassembly, kernel drops for a full receive buffer, profiles
# dropped for a full ring before the stage (ring_full_seam: of those, while the seam's own thread was
# the reader behind), lines the split refused, datagrams the sender's kernel refused), profiles sent
# and received whole, each thread's CPU a profile (receiving, stage, seam; with --seam the seam runs
# on a thread of its own beside the stage thread, by default with 4 or more hardware threads), the receive buffer granted and the fullest queue the
# socket was seen holding (rcvbuf_peak, bytes as the kernel charges them against the buffer; the
# --rcvbuf to ask for is about half of it, the kernel doubles what it is asked), the load average
# at the start, and zero_loss: every counter 0, every profile sent received whole, and the sender
# at the rate asked (within 1%; a sender that falls behind did not offer the rate).
set -euo pipefail
cd "$(dirname "$0")/.."
seam=0 threads=1 rcvbuf="" ring="" seam_thread="" search_lo="" search_hi="" step=250
pos=()
while (($#)); do
  case $1 in
    --seam) seam=1 ;;
    --threads) threads=${2:?--threads N}; shift ;;
    --rcvbuf) rcvbuf=${2:?--rcvbuf BYTES}; shift ;;
    --ring) ring=${2:?--ring N}; shift ;;
    --seam-thread) seam_thread=${2:?--seam-thread on|off|auto}; shift ;;
    --search) search_lo=${2:?--search LO HI}; search_hi=${3:?--search LO HI}; shift 2 ;;
    --step) step=${2:?--step S}; shift ;;
    -h|--help) sed -n '2,30p' "$0"; exit 0 ;;
    -*) echo "bench_udp.sh: unknown option $1" >&2; exit 2 ;;
    *) pos+=("$1") ;;
  esac
  shift
done
if [[ -z $search_lo ]]; then rate=${pos[0]:?rate}; pos=("${pos[@]:1}"); fi
seconds=${pos[0]:-60}; points=${pos[1]:-1280}; port=${pos[2]:-47200}
bin=build/bin/seamstream
source scripts/listen.sh

# one_run RATE: one send-and-receive at RATE; prints its JSON line; returns 0 when zero_loss.
one_run() {
  local rate=$1 out err sim_err rx load
  out=$(mktemp) err=$(mktemp) sim_err=$(mktemp)
  # One pass of the default scan is 2001 steps; loop it for the duration.
  local loops=$(( (rate * seconds + 2000) / 2001 ))
  local args=(run --source "udp://127.0.0.1:$port" --idle-ms 8000 --stats --quiet --target-keep 0.15 --threads "$threads")
  ((seam)) && args+=(--seam)
  [[ -n $rcvbuf ]] && args+=(--rcvbuf "$rcvbuf")
  [[ -n $ring ]] && args+=(--ring "$ring")
  [[ -n $seam_thread ]] && args+=(--seam-thread "$seam_thread")
  load=$(cut -d' ' -f1-3 /proc/loadavg)
  start_listener "$err" $bin "${args[@]}" >"$out"
  rx=$listener
  $bin sim --udp "127.0.0.1:$port" --rate "$rate" --points-per-profile "$points" --loops "$loops" 2>"$sim_err"
  wait $rx || { echo "bench_udp.sh: the receiver failed: $(cat "$err")" >&2; rm -f "$out" "$err" "$sim_err"; return 2; }
  local ok=0
  python3 - "$out" "$rate" "$points" "$threads" "$seam" "$load" "$sim_err" "$err" <<'PY' || ok=$?
import json, re, sys
d = json.load(open(sys.argv[1])); dr = d["driver"]; u = d["udp"]
rate, pts, threads, seam, load = float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), sys.argv[5] == "1", sys.argv[6]
sim = open(sys.argv[7]).read()
achieved = float(re.search(r"([0-9.]+) travel steps a second achieved", sim).group(1))
m = re.search(r"sent (\d+) profiles in (\d+) datagrams .* \((\d+) refused by the kernel\)", sim)
sent, refused = int(m.group(1)), int(m.group(3))
split = d.get("threads", {})
losses = {"lost": dr["lost"], "incomplete": dr["profiles_incomplete"], "evicted": dr["evicted"], "late": dr["late"], "kernel_drops": u["kernel_drops"],
          "ring_full": u["ring_full"], "too_long_for_ring": u["too_long_for_ring"], "lines_refused": split.get("lines_refused", 0),
          "sender_refused": refused}
if dr["profiles_complete"] == 0: print("bench_udp.sh: the receiver got nothing (it ended before the sender began?)", file=sys.stderr)
zero = all(v == 0 for v in losses.values()) and dr["profiles_complete"] == sent and achieved >= 0.99 * rate
r = {"rate_steps_per_s": rate, "achieved_steps_per_s": achieved, "seconds_sent": round(sent / 2 / achieved, 1) if achieved else 0,
     "points_per_profile": pts, "mpts_per_s_offered": 2 * rate * pts / 1e6, "threads": threads, "seam": seam,
     "profiles_sent": sent, "profiles_complete": dr["profiles_complete"], **losses,
     "rcvbuf_granted": u["rcvbuf_granted"], "rcvbuf_peak": u.get("rcvbuf_peak", 0),
     "ring_full_seam": u.get("ring_full_seam", 0), "seam_thread": u.get("seam_thread"),
     "receive_cpu_ms_per_mpt": u["receive_cpu_ns_per_mpt"] / 1e6, "stage_mpts_per_s": d["mpts_per_s"],
     "cpu_us_per_profile": {k: round(u.get(k + "_cpu_ns_per_profile", 0) / 1e3, 2) for k in ("receive", "stage", "seam")},
     "seam_us_per_profile": d["seam"]["extract_us_per_profile"] if seam else None,
     "seam_vertices": d["seam"]["vertices"] if seam else None, "balanced": d["balanced"], "loadavg_at_start": load,
     "zero_loss": zero}
print(json.dumps(r), flush=True)
sys.exit(0 if zero else 1)
PY
  grep -h "warning" "$err" >&2 || true
  rm -f "$out" "$err" "$sim_err"
  return $ok
}

if [[ -z $search_lo ]]; then
  one_run "$rate"
  exit $?
fi
# The search: LO must pass, then bisect (HI first: it may pass outright).
best="" fail=""
if one_run "$search_hi"; then best=$search_hi
elif one_run "$search_lo"; then
  lo=$search_lo hi=$search_hi
  while (( hi - lo > step )); do
    mid=$(( (lo + hi) / 2 / step * step ))
    (( mid <= lo )) && mid=$(( lo + step ))
    if one_run "$mid"; then lo=$mid; else hi=$mid; fi
  done
  best=$lo fail=$hi
fi
echo "{\"search\": [$search_lo, $search_hi], \"seconds\": $seconds, \"threads\": $threads, \"seam\": $((seam)), \"highest_zero_loss_rate\": ${best:-null}, \"lowest_failing_rate\": ${fail:-null}}"
