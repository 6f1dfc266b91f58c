# Sourced by the benchmark scripts. start_listener ERR CMD...: runs CMD in the background, its
# stderr to ERR, and returns once it says it is listening (at most 10 s); $listener is its pid.
# A listener's --idle-ms counts from its start, so it ends even when nothing ever arrives.
start_listener() {
  local err=$1
  shift
  "$@" 2>"$err" &
  listener=$!
  for _ in $(seq 500); do
    grep -q 'receiving on' "$err" 2>/dev/null && return 0
    sleep 0.02
  done
  echo "listener did not start: $(cat "$err")" >&2
  return 1
}
