#!/usr/bin/env bash
# Self-test of the robot controller simulators against robot_sim_test_responder,
# a stand-in sensor that answers constant corrections.
# Usage: self_test.sh RSI_SIM EGM_SIM RESPONDER
set -u
RSI=$1 EGM=$2 RESP=$3
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
ok() { echo "ok: $*"; }
# jget FILE KEY: the scalar value of "KEY" in a JSON summary.
jget() { grep -o "\"$2\": [^,}]*" "$1" | head -1 | sed 's/^[^:]*: //'; }
# jvec FILE KEY INDEX: one component of a [x, y, z] array.
jvec() { grep -o "\"$2\": \[[^]]*\]" "$1" | head -1 | sed 's/.*\[//; s/\]//' | cut -d, -f$(($3 + 1)) | tr -d ' '; }
near() { awk -v a="$1" -v b="$2" -v t="${3:-1e-6}" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(d <= t) }'; }

# The simulator and the stand-in sensor at real-time priority where the machine allows it (as the closed-loop
# tests run the simulator): a loaded host (ctest beside compiler jobs) otherwise makes 4 ms answers late.
rt=()
chrt -f 10 true 2>/dev/null && rt=(chrt -f 10)
# run NAME PROTO "RESPONDER ARGS" SIM ARGS...: the simulator's JSON in $T/NAME.json, its status in $T/NAME.rc,
# the responder's JSON line in $T/NAME.resp.
run() {
  local name=$1 proto=$2 rargs=$3
  shift 3
  local sim=$RSI
  [ "$proto" = egm ] && sim=$EGM
  # shellcheck disable=SC2086
  "${rt[@]}" "$RESP" --proto "$proto" $rargs --idle-exit-ms 500 > "$T/$name.resp" &
  local rpid=$!
  local port=""
  for _ in $(seq 50); do
    port=$(head -1 "$T/$name.resp" 2>/dev/null)
    [ -n "$port" ] && break
    sleep 0.05
  done
  "${rt[@]}" "$sim" --sensor "127.0.0.1:$port" --log "$T/$name.csv" "$@" > "$T/$name.json"
  echo $? > "$T/$name.rc"
  wait "$rpid"
}

# 1. RSI relative: a constant RKorr.Y of 0.1 mm moves the TCP 0.1 mm a cycle, K+1 cycles after each answer.
# RSI at its real 4 ms cycle: at --time-scale 4 (a 1 ms window) a loaded machine (ctest -j2 beside
# compiler jobs) made answers late and failed the answer count.
run rel rsi "--y 0.1" --mode relative --cycles 200 --time-scale 1 --lag 2
[ "$(cat "$T/rel.rc")" = 0 ] || fail "relative: status $(cat "$T/rel.rc")"
answers=$(jget "$T/rel.json" answers)
[ "$answers" -ge 180 ] && ok "relative: $answers of 200 answered in time" || fail "relative: only $answers answers"
[ "$(jget "$T/rel.json" dropped)" = 0 ] || fail "relative: dropped answers"
awk -F, -v k=2 'NR > 1 { n = $1; ans[n] = $12; want = 0; for (j = 0; j <= n - 1 - k; ++j) want += 0.1 * ans[j];
  d = $7 - want; if (d < 0) d = -d; if (d > 1e-6) { print "cycle " n ": tcp_y " $7 " want " want; bad = 1; exit } }
  END { exit bad }' "$T/rel.csv" && ok "relative: tcp_y = 0.1 mm x answers up to K+1 cycles before" || fail "relative: lag arithmetic"
[ "$(jget "$T/rel.resp" ipoc_not_increasing)" = 0 ] || fail "relative: IPOC did not increase every cycle"
[ "$(jget "$T/rel.resp" valid)" = 200 ] || fail "relative: responder saw $(jget "$T/rel.resp" valid) valid datagrams"
awk -F, 'NR == 2 { first = $2 } NR > 2 && $2 - prev != 4 { bad = 1 } { prev = $2 } END { exit bad }' "$T/rel.csv" \
  && ok "relative: IPOC grows by 4 ms" || fail "relative: IPOC step"

# 2. RSI absolute: a constant RKorr.Y of 1 mm holds the TCP 1 mm off the path.
run abs rsi "--y 1.0" --mode absolute --cycles 100 --time-scale 1 --lag 1
near "$(jvec "$T/abs.json" final_tcp 1)" 1.0 && ok "absolute: TCP stays at y = 1" || fail "absolute: final y $(jvec "$T/abs.json" final_tcp 1)"

# 3. EGM path correction: pathCorr y = +1 (path y = tool z x travel x = -Y base for travel +X, tool down), z = +0.5 (along the tool, -Z base).
for ms in 24 48 120; do
  run egm$ms egm "--y 1.0 --z 0.5" --cycles 20 --cycle-ms $ms --time-scale 4 --lag 1
  if near "$(jvec "$T/egm$ms.json" final_tcp 1)" -1.0 && near "$(jvec "$T/egm$ms.json" final_tcp 2)" 399.5 \
     && [ "$(jget "$T/egm$ms.json" answers)" -ge 18 ]; then
    ok "egm $ms ms: lateral +1 moves the TCP to base Y -1, tool +0.5 to base Z 399.5"
  else
    fail "egm $ms ms: final_tcp $(grep final_tcp "$T/egm$ms.json"), answers $(jget "$T/egm$ms.json" answers)"
  fi
  awk -F, -v ms=$ms 'NR > 2 && $2 - prev != ms { bad = 1 } { prev = $2 } END { exit bad }' "$T/egm$ms.csv" \
    || fail "egm $ms ms: tm step"
done

# 4. Faults: garbage of every kind, a second robot address, a restart on another port, a silent stretch.
run garb rsi "" --cycles 200 --time-scale 1 --garbage-every 5 --second-source-every 20 --restart-at 100 --silent-at 150 --silent-for 10
g=$(grep -o '"garbage_sent": {[^}]*}' "$T/garb.json" | grep -o '[0-9]*' | awk '{ s += $1 } END { print s }')
kinds=$(grep -o '"garbage_sent": {[^}]*}' "$T/garb.json" | grep -o ': [1-9][0-9]*' | wc -l)
[ "$kinds" = 5 ] && ok "garbage: all 5 kinds sent ($g datagrams)" || fail "garbage: $kinds kinds sent"
[ "$(jget "$T/garb.resp" invalid)" = "$g" ] && ok "garbage: the responder saw $g malformed datagrams" \
  || fail "garbage: responder saw $(jget "$T/garb.resp" invalid) malformed of $g"
[ "$(jget "$T/garb.json" silent_cycles)" = 10 ] || fail "silent: $(jget "$T/garb.json" silent_cycles) silent cycles"
[ "$(jget "$T/garb.json" sent)" = 190 ] || fail "silent: sent $(jget "$T/garb.json" sent)"
[ "$(jget "$T/garb.json" restarts)" = 1 ] || fail "restart"
[ "$(jget "$T/garb.json" second_source_sent)" -ge 9 ] || fail "second source: $(jget "$T/garb.json" second_source_sent) sent"
ports=$(grep -o '"source_ports": \[[^]]*\]' "$T/garb.json" | grep -o '[0-9][0-9]*' | sort -u | wc -l)
[ "$ports" = 2 ] && ok "restart: two source ports" || fail "restart: $ports ports"

run egmgarb egm "" --cycles 40 --time-scale 4 --garbage-every 2
g=$(grep -o '"garbage_sent": {[^}]*}' "$T/egmgarb.json" | grep -o '[0-9]*' | awk '{ s += $1 } END { print s }')
[ "$(jget "$T/egmgarb.resp" invalid)" = "$g" ] && ok "egm garbage: $g malformed datagrams seen as such" \
  || fail "egm garbage: responder saw $(jget "$T/egmgarb.resp" invalid) malformed of $g"

# 5. A wrong Sen Type is dropped; the robot stops after --max-late consecutive late cycles with status 3.
# At its real 4 ms cycle like the other RSI cases: at --time-scale 4 (1 ms) a loaded machine made the
# 10th answer late, so one fewer was dropped (dropped = 9).
run type rsi "--type Other --y 0.1" --cycles 100 --time-scale 1 --max-late 10
[ "$(cat "$T/type.rc")" = 3 ] && [ "$(jget "$T/type.json" dropped)" = 10 ] && near "$(jvec "$T/type.json" final_tcp 1)" 0 \
  && ok "wrong Sen Type: dropped, stopped with status 3 after 10 late" || fail "wrong Sen Type: rc $(cat "$T/type.rc"), dropped $(jget "$T/type.json" dropped)"
[ "$(jget "$T/type.resp" max_delay)" = 9 ] && ok "Delay counted 0..9" || fail "Delay max $(jget "$T/type.resp" max_delay)"

# 6. Truth: a seam 1 mm to +Y. EGM path y = -1 puts the TCP on it; a zero answer leaves it 1 mm off.
printf 'travel_mm,y,z\n0,1,400\n500,1,400\n' > "$T/truth.csv"
run truth_on egm "--y -1" --cycles 30 --time-scale 4 --truth "$T/truth.csv"
run truth_off egm "" --cycles 30 --time-scale 4 --truth "$T/truth.csv"
on=$(grep -o '"rms_mm": [0-9.]*' "$T/truth_on.json" | sed 's/.*: //')
off=$(grep -o '"rms_mm": [0-9.]*' "$T/truth_off.json" | sed 's/.*: //')
near "$on" 0 1e-9 && near "$off" 1 1e-9 && ok "truth: rms $on on the seam, $off off it" || fail "truth: rms $on / $off"

# 7. Only loopback destinations.
"$RSI" --sensor 192.0.2.1:49152 --cycles 1 > /dev/null 2>&1
[ $? = 2 ] && ok "refuses a non-loopback sensor" || fail "accepted a non-loopback sensor"

if [ "$fails" -ne 0 ]; then
  echo "$fails check(s) failed"
  exit 1
fi
echo "all checks passed"
