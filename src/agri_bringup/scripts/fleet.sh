#!/usr/bin/env bash
# fleet.sh: start the spraying fleet as separate node processes (`./agri fleet ARGS`).
#
#   fleet.sh [--log-dir DIR] [fleet options]     (fleet options: fleet.sh --help)
#
# The process list comes from `python -m agri_bringup.fleet_cli` (the one source
# of truth, also used by the demo, the bench and the tests). Each process runs as
# `ros2 run PKG EXE --ros-args ...`, or, without the ros2 CLI, the installed
# executable install/PKG/lib/PKG/EXE (the very file ros2 run starts). One log per
# process in the log dir (default log/fleet/<UTC time>), and NAME.pid beside it.
#
# The run ends when mission_node exits (every drone landed: exit 0), on Ctrl-C or
# SIGTERM, or when a fleet-wide node dies (a dead per-drone controller or bridge
# loses its drone only: it holds, the others fly on, and the exit status is 1). Then every other process gets SIGINT (then
# SIGTERM, then SIGKILL), the recorder last so it closes its bag. CPU seconds per
# process are written to cpu.tsv. Exit status: 0 when the mission completed and no
# node died; 2 when the options or the field file are bad (nothing started);
# 1 otherwise.
set -uo pipefail
# A reader of our output that goes away (the demo on Ctrl-C) must not kill us
# before every node is stopped: writes then fail instead of raising SIGPIPE.
trap '' PIPE

ROOT="${AGRI_ROOT:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)}"
LOG_DIR=""
ARGS=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --log-dir) LOG_DIR="$2"; shift 2 ;;
    -h|--help) sed -n '2,18p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; python3 -m agri_bringup.fleet_cli --help; exit 0 ;;
    *) ARGS+=("$1"); shift ;;
  esac
done
LOG_DIR="${LOG_DIR:-$ROOT/log/fleet/$(date -u +%Y%m%dT%H%M%SZ)}"
mkdir -p "$LOG_DIR"

PY="${AGRI_PYTHON_BIN:-python3}"
if ! LIST="$("$PY" -m agri_bringup.fleet_cli "${ARGS[@]}")"; then
  exit 2
fi

# Every node gets SIGTERM from the kernel when this script dies, even by SIGKILL
# (PR_SET_PDEATHSIG through util-linux setpriv, where it exists): no orphaned node
# (a stalled lockstep sim) keeps spinning after a killed test or bench.
DEATH=()
command -v setpriv >/dev/null 2>&1 && DEATH=(setpriv --pdeathsig TERM --)

launch_argv() {  # pkg exe args... -> the argv of `ros2 run`
  local pkg="$1" exe="$2"; shift 2
  if command -v ros2 >/dev/null 2>&1 && [[ -z "${AGRI_NO_ROS2_CLI:-}" ]]; then
    CMD=(ros2 run "$pkg" "$exe" "$@")
  else
    CMD=("$ROOT/install/$pkg/lib/$pkg/$exe" "$@")
  fi
}

declare -a NAMES=() PIDS=()
MISSION_PID=""
RECORDER_PID=""
while IFS= read -r line; do
  [[ -z "$line" ]] && continue
  eval "row=($line)"
  name="${row[0]}"
  launch_argv "${row[1]}" "${row[2]}" --ros-args "${row[@]:3}"
  if [[ "$name" == mission ]]; then
    # mission_node's progress lines also go to our stdout (the demo shows them).
    setsid "${DEATH[@]}" "${CMD[@]}" > >(tee -p "$LOG_DIR/$name.log") 2>&1 < /dev/null &
  else
    setsid "${DEATH[@]}" "${CMD[@]}" >"$LOG_DIR/$name.log" 2>&1 < /dev/null &
  fi
  pid=$!
  echo "$pid" >"$LOG_DIR/$name.pid"
  NAMES+=("$name"); PIDS+=("$pid")
  [[ "$name" == mission ]] && MISSION_PID=$pid
  [[ "$name" == recorder ]] && RECORDER_PID=$pid
  echo "fleet: started $name (pid $pid): ${CMD[*]:0:3} ..." >&2
done <<<"$LIST"
echo "fleet: ${#PIDS[@]} processes, logs in $LOG_DIR" >&2

alive() { kill -0 "$1" 2>/dev/null; }

cpu_s() {  # utime + stime of a live pid, in seconds
  local stat; stat="$(cat "/proc/$1/stat" 2>/dev/null)" || { echo nan; return; }
  local rest="${stat##*) }"; read -r -a f <<<"$rest"
  awk -v u="${f[11]}" -v s="${f[12]}" -v hz="$(getconf CLK_TCK)" 'BEGIN{printf "%.3f", (u+s)/hz}'
}

stop_pid() {  # SIGINT, SIGTERM, SIGKILL to a process group, with grace periods
  local pid="$1" sig wait_s
  for sig_wait in INT:8 TERM:3 KILL:2; do
    sig="${sig_wait%%:*}"; wait_s="${sig_wait##*:}"
    alive "$pid" || return 0
    kill -s "$sig" -- "-$pid" 2>/dev/null || kill -s "$sig" "$pid" 2>/dev/null
    for ((t = 0; t < wait_s * 20; t++)); do alive "$pid" || return 0; sleep 0.05; done
  done
}

STOPPING=0
DIED=0
shutdown_all() {
  [[ $STOPPING -eq 1 ]] && return
  STOPPING=1
  : >"$LOG_DIR/cpu.tsv"
  for i in "${!PIDS[@]}"; do
    alive "${PIDS[$i]}" && printf '%s\t%s\n' "${NAMES[$i]}" "$(cpu_s "${PIDS[$i]}")" >>"$LOG_DIR/cpu.tsv"
  done
  for i in "${!PIDS[@]}"; do
    [[ "${PIDS[$i]}" == "$RECORDER_PID" ]] && continue
    stop_pid "${PIDS[$i]}" &
  done
  wait_others
  [[ -n "$RECORDER_PID" ]] && stop_pid "$RECORDER_PID"
}
wait_others() {
  for i in "${!PIDS[@]}"; do
    [[ "${PIDS[$i]}" == "$RECORDER_PID" ]] && continue
    while alive "${PIDS[$i]}"; do sleep 0.05; done
  done
}
on_signal() { [[ $STOPPING -eq 1 ]] && return; echo "fleet: interrupted, stopping every process" >&2; DIED=1; shutdown_all; exit 130; }
trap on_signal INT TERM HUP

# A per-drone process (controller_<i>, bridge_<i>) that dies loses one drone: the
# sim drops it from the lockstep and it holds, mission_node reports it, the others
# fly on. Any other node that dies ends the run.
declare -A REPORTED=()
RC=1
while :; do
  for i in "${!PIDS[@]}"; do
    pid="${PIDS[$i]}"
    [[ -n "${REPORTED[$pid]:-}" ]] && continue
    alive "$pid" && continue
    wait "$pid"; code=$?
    REPORTED[$pid]=1
    if [[ "$pid" == "$MISSION_PID" ]]; then
      if [[ $code -eq 0 ]]; then
        echo "fleet: mission complete" >&2; RC=0
      else
        echo "fleet: mission_node exited with $code (see $LOG_DIR/mission.log)" >&2
      fi
      break 2
    fi
    echo "fleet: ${NAMES[$i]} died with exit code $code (see $LOG_DIR/${NAMES[$i]}.log)" >&2
    DIED=1
    case "${NAMES[$i]}" in
      controller_*|bridge_*) echo "fleet: continuing without ${NAMES[$i]}; its drone holds" >&2 ;;
      *) break 2 ;;
    esac
  done
  sleep 0.2
done
shutdown_all
for i in "${!PIDS[@]}"; do
  [[ -n "${REPORTED[${PIDS[$i]}]:-}" ]] && continue
  wait "${PIDS[$i]}" 2>/dev/null; code=$?
  # 0, or the SIGINT/SIGTERM we sent (130/143/-2), is a clean stop
  case "$code" in 0|130|143|127) ;; *) echo "fleet: ${NAMES[$i]} ended with $code" >&2 ;; esac
done
[[ $DIED -eq 1 ]] && exit 1
exit $RC
