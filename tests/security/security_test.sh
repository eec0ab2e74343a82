#!/usr/bin/env bash
# security_test.sh: DDS Security of the pipeline with real processes.
#
#   tests/security/security_test.sh SOURCE_DIR BIN_DIR
#
# Makes fresh material with deploy/security/make_security.sh (and a second,
# rogue set: its own CA, the same subject names), then runs the executables
# of BIN_DIR on DDS domain 228 (one host: the one-host transports, nothing
# leaves the machine):
#   1. the same 60 synthetic frames unsecured, then secured
#      (agent -> slam_server -> map_server, each with its own certificate):
#      60 frames received, nothing rejected or missing, keyframes reach the
#      map server, and the trajectory equals the unsecured one;
#   2. frames: an agent with a rogue-CA certificate (with the rogue CA's
#      documents, or with ours), an unsecured agent, a
#      secure agent towards an unsecured server, and an agent holding the
#      planner's certificate: the server receives 0 frames every time;
#   3. map queries: the planner's certificate gets an answer; the rogue
#      certificate, an unsecured participant and the viewer's certificate
#      (subscribe-only) do not, and the map server counted exactly one
#      request (the planner's).
# Exit 0 when every check holds, 1 otherwise, 77 (skip) without openssl.
# SECURITY_TEST_KEEP=1 keeps the work folder (logs, certificates).
set -uo pipefail

prog=security_test
if [[ $# -ne 2 ]]; then
  echo "usage: $0 SOURCE_DIR BIN_DIR" >&2
  exit 2
fi
src="$(cd "$1" && pwd)" || exit 2
bin="$(cd "$2" && pwd)" || exit 2
if ! command -v openssl >/dev/null 2>&1; then
  echo "$prog: SKIP: openssl not found" >&2
  exit 77
fi
for exe in sensor_agent slam_server map_server map_query slam_eval; do
  if [[ ! -x "$bin/$exe" ]]; then
    echo "$prog: FAIL: $bin/$exe not built" >&2
    exit 1
  fi
done

domain=228
frames=60
match_timeout=${SECURITY_TEST_MATCH_TIMEOUT:-8}   # negative cases: seconds an agent waits
ate_tolerance_mm=1.0
plain_xml="$src/deploy/dds/one_host.xml"
work="$(mktemp -d "${TMPDIR:-/tmp}/rgbd_security_test.XXXXXX")"
sec="$work/sec"
rogue="$work/rogue"
secure_xml="$sec/secure_one_host.xml"
rogue_xml="$rogue/secure_one_host.xml"

pids=()
cleanup() {
  local pid
  for pid in "${pids[@]}"; do
    kill -TERM "$pid" 2>/dev/null || true
  done
  for pid in "${pids[@]}"; do
    wait "$pid" 2>/dev/null || true
  done
  fastdds shm clean >/dev/null 2>&1 || true
  if [[ "${SECURITY_TEST_KEEP:-0}" == 1 ]]; then
    echo "$prog: kept $work"
  else
    rm -rf "$work"
  fi
}
trap cleanup EXIT
trap 'exit 130' INT TERM

failures=0
results=()
# check NAME EXPECTED GOT OK(0/1)
check() {
  local status=PASS
  if [[ "$4" != 0 ]]; then
    status=FAIL
    failures=$((failures + 1))
  fi
  results+=("$(printf '%-4s  %-72s expected %-22s got %s' "$status" "$1" "$2" "$3")")
  echo "$prog: $status: $1: expected $2, got $3"
}
is() { [[ "$1" == "$2" ]]; echo $?; }
log_tail() { echo "---- $1 (last lines)"; tail -n "${2:-15}" "$1" | sed 's/^/    /'; }

# waits up to SECONDS for PID; 0 with its status in $waited_rc, 1 on timeout
wait_for() {
  local pid=$1 seconds=$2 i
  for ((i = 0; i < seconds * 10; ++i)); do
    if ! kill -0 "$pid" 2>/dev/null; then
      wait "$pid"
      waited_rc=$?
      return 0
    fi
    sleep 0.1
  done
  return 1
}
forget() {  # drop PID from the cleanup list
  local keep=() p
  for p in "${pids[@]}"; do [[ "$p" == "$1" ]] || keep+=("$p"); done
  pids=("${keep[@]}")
}
# stop PID with SIGINT (as Ctrl-C), then SIGKILL after 20 s
stop() {
  kill -INT "$1" 2>/dev/null || true
  if ! wait_for "$1" 20; then
    kill -KILL "$1" 2>/dev/null || true
    wait "$1" 2>/dev/null
    waited_rc=137
  fi
  forget "$1"
}

frames_received() {  # slam_server log -> N of "DDS: N frames received", or "none"
  local n
  n="$(sed -n 's/^DDS: \([0-9]*\) frames received.*/\1/p' "$1" | tail -1)"
  echo "${n:-none}"
}
slam_line() { grep '^DDS: ' "$1" | tail -1; }
agent_sent() {  # agent log -> frames_sent of the agent_result line, or "none"
  local n
  n="$(sed -n 's/^agent_result frames_sent=\([0-9]*\) .*/\1/p' "$1" | tail -1)"
  echo "${n:-none}"
}
ate_rmse_mm() {  # groundtruth estimate -> ATE RMSE in mm, or "none"
  local json="$work/ate_$RANDOM.json"
  if "$bin/slam_eval" --groundtruth "$1" --estimate "$2" --json "$json" >/dev/null 2>&1; then
    awk -F'"rmse_m": ' 'NF > 1 { split($2, a, ","); printf "%.4f\n", a[1] * 1000; exit }' "$json"
  else
    echo none
  fi
}
poses_in() { if [[ -f "$1" ]]; then awk '!/^#/ && NF { ++n } END { print n + 0 }' "$1"; else echo 0; fi; }

# start_slam NAME XML PROFILE: a slam_server in the background -> $slam_pid
start_slam() {
  "$bin/slam_server" --dds --domain "$domain" --dds-xml "$2" --dds-profile "$3" \
    --trajectory "$work/$1_trajectory.txt" > "$work/$1_slam.log" 2>&1 &
  slam_pid=$!
  pids+=("$slam_pid")
}
# run_agent NAME XML PROFILE MATCH_TIMEOUT: the agent in the foreground -> $agent_rc
run_agent() {
  timeout -s INT 120 "$bin/sensor_agent" --source synthetic:desk --pace reliable \
    --max-frames "$frames" --domain "$domain" --dds-xml "$2" --dds-profile "$3" \
    --match-timeout "$4" > "$work/$1_agent.log" 2>&1
  agent_rc=$?
}
# A case where the frames must not flow: a server, an agent, 0 frames.
no_frames_case() {  # NAME LABEL SLAM_XML SLAM_PROFILE AGENT_XML AGENT_PROFILE
  local name=$1 label=$2 got
  echo "$prog: $label"
  start_slam "$name" "$3" "$4"
  sleep 0.5
  run_agent "$name" "$5" "$6" "$match_timeout"
  stop "$slam_pid"
  got="$(frames_received "$work/${name}_slam.log")"
  check "$label: slam_server frames received" 0 "$got" "$(is "$got" 0)"
  check "$label: agent exit code" "non-zero" "$agent_rc" "$( ((agent_rc != 0)); echo $?)"
  got="$(agent_sent "$work/${name}_agent.log")"
  # An agent that could not create its writer prints no result line at all.
  check "$label: agent frames_sent" "0 (or none)" "$got" "$( [[ "$got" == 0 || "$got" == none ]]; echo $?)"
  if [[ "$(frames_received "$work/${name}_slam.log")" != 0 ]]; then
    log_tail "$work/${name}_slam.log"
    log_tail "$work/${name}_agent.log"
  fi
}

echo "$prog: work folder $work, DDS domain $domain, $(openssl version)"
fastdds shm clean >/dev/null 2>&1 || true

# --- 0. Material ------------------------------------------------------------------
make="$src/deploy/security/make_security.sh"
# Only the test's domain: the range must cover it (or nothing is granted).
if ! bash "$make" "$sec" --domain-range "$domain-$domain" --quiet > "$work/make.log" 2>&1 ||
    ! bash "$make" "$rogue" --quiet >> "$work/make.log" 2>&1; then
  log_tail "$work/make.log" 40
  echo "$prog: FAIL: make_security.sh failed" >&2
  exit 1
fi
before="$(cd "$sec" && sha256sum ca/*.pem identities/*/*.pem ./*.p7s ./*.xml)"
bash "$make" "$sec" --domain-range "$domain-$domain" --quiet >> "$work/make.log" 2>&1
make_rc=$?
after="$(cd "$sec" && sha256sum ca/*.pem identities/*/*.pem ./*.p7s ./*.xml)"
check "make_security.sh run twice: exit code, files unchanged" "0, unchanged" \
  "$make_rc, $([[ "$before" == "$after" ]] && echo unchanged || echo changed)" \
  "$( [[ $make_rc == 0 && "$before" == "$after" ]]; echo $?)"
ok=0
for doc in governance permissions; do
  openssl smime -verify -in "$sec/$doc.p7s" -text -CAfile "$sec/ca/ca.cert.pem" -out /dev/null \
    >/dev/null 2>&1 || ok=1
  openssl smime -verify -in "$sec/$doc.p7s" -text -CAfile "$rogue/ca/ca.cert.pem" -out /dev/null \
    >/dev/null 2>&1 && ok=1
done
check "signed documents verify with the CA, not with the rogue CA" yes \
  "$( ((ok == 0)) && echo yes || echo no)" "$ok"

# --- 1. The same run unsecured and secured -------------------------------------
groundtruth=""
if [[ -x "$bin/synth_rgbd" ]] &&
    "$bin/synth_rgbd" --scene desk --frames "$frames" --seed 1 --out "$work/gt" --quiet \
      > "$work/synth.log" 2>&1; then
  groundtruth="$work/gt/groundtruth.txt"
fi

echo "$prog: 1a. unsecured run (one_host.xml)"
start_slam plain "$plain_xml" rgbd_one_host
run_agent plain "$plain_xml" rgbd_one_host 30
if ! wait_for "$slam_pid" 60; then stop "$slam_pid"; fi
forget "$slam_pid"
got="$(frames_received "$work/plain_slam.log")"
check "unsecured run: slam_server frames received" "$frames" "$got" "$(is "$got" "$frames")"
[[ "$got" == "$frames" ]] || { log_tail "$work/plain_slam.log"; log_tail "$work/plain_agent.log"; }

echo "$prog: 1b. secured run: agent -> slam_server -> map_server, one certificate each"
"$bin/map_server" --domain "$domain" --dds-xml "$secure_xml" --dds-profile rgbd_secure_map_server \
  > "$work/secure_map.log" 2>&1 &
map_pid=$!
pids+=("$map_pid")
start_slam secure "$secure_xml" rgbd_secure_slam_server
run_agent secure "$secure_xml" rgbd_secure_agent 30
slam_rc=timeout
if wait_for "$slam_pid" 60; then slam_rc=$waited_rc; else stop "$slam_pid"; fi
forget "$slam_pid"
check "secured run: agent exit code, frames_sent" "0, $frames" \
  "$agent_rc, $(agent_sent "$work/secure_agent.log")" \
  "$( [[ $agent_rc == 0 && "$(agent_sent "$work/secure_agent.log")" == "$frames" ]]; echo $?)"
line="$(slam_line "$work/secure_slam.log")"
got="$(frames_received "$work/secure_slam.log")"
check "secured run: slam_server exit code, frames received" "0, $frames" "$slam_rc, $got" \
  "$( [[ $slam_rc == 0 && "$got" == "$frames" ]]; echo $?)"
check "secured run: nothing rejected or missing" "0 rejected, 0 missing" \
  "$(echo "$line" | grep -o '[0-9]* rejected' | head -1), $(echo "$line" | grep -o '[0-9]* missing')" \
  "$(echo "$line" | grep -q ' 0 rejected, 0 missing'; echo $?)"
plain_poses="$(poses_in "$work/plain_trajectory.txt")"
secure_poses="$(poses_in "$work/secure_trajectory.txt")"
check "trajectories: poses unsecured / secured" "$frames / $frames" "$plain_poses / $secure_poses" \
  "$( [[ "$plain_poses" == "$frames" && "$secure_poses" == "$frames" ]]; echo $?)"
diff_mm="$(ate_rmse_mm "$work/plain_trajectory.txt" "$work/secure_trajectory.txt")"
check "secured vs unsecured trajectory: ATE RMSE (mm)" "< $ate_tolerance_mm" "$diff_mm" \
  "$(awk -v d="$diff_mm" -v t="$ate_tolerance_mm" 'BEGIN { exit !(d != "none" && d + 0 < t) }'; echo $?)"
if [[ -n "$groundtruth" ]]; then
  plain_gt="$(ate_rmse_mm "$groundtruth" "$work/plain_trajectory.txt")"
  secure_gt="$(ate_rmse_mm "$groundtruth" "$work/secure_trajectory.txt")"
  check "ATE RMSE vs ground truth (mm): unsecured / secured, within $ate_tolerance_mm" "equal" \
    "$plain_gt / $secure_gt" \
    "$(awk -v a="$plain_gt" -v b="$secure_gt" -v t="$ate_tolerance_mm" \
        'BEGIN { d = a - b; if (d < 0) d = -d; exit !(a != "none" && b != "none" && d < t) }'; echo $?)"
fi
[[ "$got" == "$frames" ]] || { log_tail "$work/secure_slam.log" 30; log_tail "$work/secure_agent.log" 30; }

# --- 3. Map queries (the map server of the secured run is still up) -----------------
echo "$prog: 3. map queries"
query() {  # NAME XML PROFILE -> $query_rc, output in $work/query_NAME.log
  timeout -s INT 60 "$bin/map_query" --domain "$domain" --dds-xml "$2" --dds-profile "$3" \
    --wait "$match_timeout" --timeout-ms 3000 stats > "$work/query_$1.log" 2>&1
  query_rc=$?
}
query planner "$secure_xml" rgbd_secure_planner
keyframes="$(sed -n 's/^keyframes \([0-9]*\),.*/\1/p' "$work/query_planner.log" | head -1)"
check "planner certificate: map_query stats exit code, map keyframes" "0, > 0" \
  "$query_rc, ${keyframes:-none}" "$( [[ $query_rc == 0 && "${keyframes:-0}" -gt 0 ]]; echo $?)"
[[ $query_rc == 0 ]] || log_tail "$work/query_planner.log"
query rogue "$rogue_xml" rgbd_secure_planner
check "rogue-CA planner certificate: map_query exit code" "non-zero" "$query_rc" \
  "$( ((query_rc != 0)); echo $?)"
query plain "$plain_xml" rgbd_one_host
check "unsecured participant: map_query exit code" "non-zero" "$query_rc" \
  "$( ((query_rc != 0)); echo $?)"
query viewer "$secure_xml" rgbd_secure_viewer
check "viewer certificate (subscribe-only): map_query exit code" "non-zero" "$query_rc" \
  "$( ((query_rc != 0)); echo $?)"
kill -TERM "$map_pid" 2>/dev/null
map_rc=timeout
if wait_for "$map_pid" 60; then map_rc=$waited_rc; else stop "$map_pid"; fi
forget "$map_pid"
map_line="$(grep '^DDS: ' "$work/secure_map.log" | tail -1)"
map_keyframes="$(echo "$map_line" | sed -n 's/^DDS: \([0-9]*\) keyframes received.*/\1/p')"
requests="$(echo "$map_line" | sed -n 's/.* \([0-9]*\) requests (.*/\1/p')"
check "map_server: exit code, keyframes received (secured)" "0, > 0" \
  "$map_rc, ${map_keyframes:-none}" "$( [[ $map_rc == 0 && "${map_keyframes:-0}" -gt 0 ]]; echo $?)"
# The planner's map_query says what it sent: its readiness probes (one-point
# requests until the server answers) and the query itself.
planner_sent="$(sed -n 's/^map_query: sent \([0-9]*\) request(s) and \([0-9]*\) readiness probe(s)$/\1 \2/p' \
  "$work/query_planner.log" | awk '{print $1 + $2}')"
check "map_server: requests received (only the planner's: its query and probes)" \
  "${planner_sent:-none}" "${requests:-none}" \
  "$( [[ "${planner_sent:-0}" -ge 2 && "${requests:-none}" == "$planner_sent" ]]; echo $?)"

# --- 2. Frames must not flow to or from a participant without a valid identity -------
no_frames_case rogue "rogue-CA agent -> secured slam_server" \
  "$secure_xml" rgbd_secure_slam_server "$rogue_xml" rgbd_secure_agent
# The rogue agent's own certificate and key, presented with our CA and signed
# documents: refused when its own participant is created.
sed -e "s|file://$sec/identities/agent/|file://$rogue/identities/agent/|g" "$secure_xml" \
  > "$work/forged_one_host.xml"
no_frames_case forged "rogue-CA certificate with our CA and permissions" \
  "$secure_xml" rgbd_secure_slam_server "$work/forged_one_host.xml" rgbd_secure_agent
if grep -q 'cannot create DDS participant' "$work/forged_agent.log"; then
  check "rogue-CA certificate with our CA: refused locally" "cannot create DDS participant" \
    "cannot create DDS participant" 0
else
  check "rogue-CA certificate with our CA: refused locally" "cannot create DDS participant" \
    "$(tail -1 "$work/forged_agent.log")" 1
fi
no_frames_case unsecured_reader "secured agent -> unsecured slam_server" \
  "$plain_xml" rgbd_one_host "$secure_xml" rgbd_secure_agent
no_frames_case unsecured_writer "unsecured agent -> secured slam_server" \
  "$secure_xml" rgbd_secure_slam_server "$plain_xml" rgbd_one_host
no_frames_case planner_agent "agent with the planner certificate -> secured slam_server" \
  "$secure_xml" rgbd_secure_slam_server "$secure_xml" rgbd_secure_planner
if grep -q 'cannot create DataWriter on rgbd/frames' "$work/planner_agent_agent.log"; then
  check "agent with the planner certificate: refused locally" "cannot create DataWriter" \
    "cannot create DataWriter" 0
else
  check "agent with the planner certificate: refused locally" "cannot create DataWriter" \
    "$(tail -1 "$work/planner_agent_agent.log")" 1
fi

# --- Summary ------------------------------------------------------------------------------
echo
echo "$prog: summary"
printf '  %s\n' "${results[@]}"
echo "  secured run:   $(slam_line "$work/secure_slam.log")"
echo "                 $(grep '^agent_result' "$work/secure_agent.log" | tail -1)"
echo "  unsecured run: $(slam_line "$work/plain_slam.log")"
echo "                 $(grep '^agent_result' "$work/plain_agent.log" | tail -1)"
echo "  map_server:    $map_line"
if ((failures > 0)); then
  echo "$prog: FAILED: $failures of ${#results[@]} checks"
  exit 1
fi
echo "$prog: OK: all ${#results[@]} checks passed"
exit 0
