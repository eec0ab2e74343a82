#!/usr/bin/env bash
# Checks the systemd units in deploy/systemd/ without installing them (this
# machine does not run systemd as PID 1, so nothing here starts a unit):
#  1. `systemd-analyze verify` on each unit: syntax, unknown keys, specifiers,
#     dependencies between the units. verify also wants every ExecStart
#     binary to exist, so /opt/rgbd/bin is pointed at this build's bin/.
#     Any output at all
#     fails the check, since verify reports unknown keys as warnings.
#  2. `systemd-analyze security --offline=yes`: the hardening stays at an
#     exposure of 3.0 or less (0 = locked down, 10 = none).
#  3. The command lines run: ExecStart is expanded as systemd would (the
#     units' Environment= defaults, then the example env files) by the shell,
#     which is close enough for the simple values the units use;
#     - sensor_agent with it plus --print-config must accept and validate
#       every option (it does not open the camera then);
#     - slam_server with it starts its DDS participant from the real profile
#       inside a private network namespace (nothing leaves the host), and must
#       exit on SIGTERM, the unit's stop signal (0 with a trajectory; the exit
#       1 an idle server gives is accepted and printed as a note);
#     - the server's ExecStartPre, unescaped, must keep the previous
#       trajectory under a time-stamped name.
# Not checked: the sandbox at run time, user creation, the map server's flags.
# Usage: systemd_units_test.sh SOURCE_DIR BIN_DIR. Exit 77 = skipped.
set -uo pipefail
src=${1:?source dir}
bin=${2:?bin dir}
units="$src/deploy/systemd"

if ! command -v systemd-analyze >/dev/null; then
  echo "SKIP: systemd-analyze is not installed"
  exit 77
fi
for exe in sensor_agent slam_server map_server; do
  [[ -x "$bin/$exe" ]] || { echo "FAIL: $bin/$exe is not built"; exit 1; }
done

tmp=$(mktemp -d /tmp/rgbd_systemd_units.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
failures=0
fail() {
  echo "FAIL: $*"
  failures=$((failures + 1))
}

mkdir -p "$tmp/bin" "$tmp/units" "$tmp/state"
ln -s "$bin/sensor_agent" "$tmp/bin/sensor_agent"
ln -s "$bin/slam_server" "$tmp/bin/slam_server"
ln -s "$bin/map_server" "$tmp/bin/map_server"
for u in "$units"/*.service "$units"/*.target; do
  sed "s#/opt/rgbd/bin/#$tmp/bin/#g" "$u" >"$tmp/units/$(basename "$u")"
done

echo "== systemd-analyze verify"
for u in "$tmp"/units/*; do
  name=$(basename "$u")
  out=$(cd "$tmp/units" && systemd-analyze verify --man=no "./$name" 2>&1)
  rc=$?
  if [[ $rc -ne 0 || -n "$out" ]]; then
    fail "verify $name (rc $rc): $out"
  else
    echo "ok: $name"
  fi
done

echo "== systemd-analyze security --offline"
for u in "$units"/*.service; do
  name=$(basename "$u")
  level=$(systemd-analyze security --offline=yes "$u" 2>&1 | sed -n 's/.*Overall exposure level for [^:]*: \([0-9.]*\).*/\1/p')
  if [[ -z "$level" ]]; then
    fail "security $name: no exposure level reported"
  elif awk -v l="$level" 'BEGIN { exit !(l > 3.0) }'; then
    fail "security $name: exposure $level > 3.0"
  else
    echo "ok: $name exposure $level"
  fi
done

# The install paths mapped onto the checkout.
map_paths() {
  sed -e "s#/opt/rgbd/bin/#$bin/#g" -e "s#/etc/rgbd/dds/#$src/deploy/dds/#g" \
    -e "s#/etc/rgbd/sensor_agent.yaml#$src/deploy/config/sensor_agent.yaml#g" \
    -e "s#/etc/rgbd/slam_server.yaml#$src/deploy/config/slam_server.yaml#g"
}
# A unit's key (ExecStart, ...) unescaped as systemd does: specifiers first
# ("%%" is a literal "%", so it is set aside before %S is replaced), then "$$".
unit_line() {
  sed -n "s/^$2=//p" "$1" | map_paths | sed -e 's/%%/\x01/g' -e "s#%S#$tmp/state#g" -e 's/\x01/%/g' \
    -e 's/\$\$/$/g'
}
# Environment= defaults first, then the env file, as systemd applies them.
load_env() {
  set -a
  eval "$(sed -n 's/^Environment=//p' "$1")"
  eval "$(map_paths <"$2")"
  set +a
}

echo "== sensor_agent accepts the unit's command line"
out=$(
  load_env "$units/rgbd-sensor-agent.service" "$units/agent.env.example"
  eval "set -- $(unit_line "$units/rgbd-sensor-agent.service" ExecStart)"
  "$@" --print-config 2>&1
)
rc=$?
if [[ $rc -ne 0 ]]; then
  fail "sensor_agent rejected the unit's options (rc $rc): $out"
elif ! grep -q "qos: live" <<<"$out" || ! grep -q "profile: rgbd_lan" <<<"$out" ||
  ! grep -q "source: openni2" <<<"$out"; then
  fail "sensor_agent's effective configuration is not the unit's: $out"
else
  echo "ok: sensor_agent --print-config"
fi

echo "== slam_server runs the unit's command line and stops on SIGTERM"
if ! unshare --net true 2>/dev/null; then
  echo "not run: needs 'unshare --net' (root) to keep DDS off the network"
else
  mkdir -p "$tmp/state/rgbd/slam"
  (
    load_env "$units/rgbd-slam-server.service" "$units/servers.env.example"
    eval "set -- $(unit_line "$units/rgbd-slam-server.service" ExecStart)"
    cd "$tmp/state/rgbd/slam" || exit 1
    # A network namespace of its own with only lo: the LAN profile's
    # multicast discovery cannot reach any other host.
    exec unshare --net sh -c 'ip link set lo up && exec "$@"' sh "$@"
  ) >"$tmp/server.log" 2>&1 &
  server=$!
  # Up when the node is waiting for frames, i.e. the profile loaded.
  for _ in $(seq 100); do
    grep -q "waiting for frames" "$tmp/server.log" && break
    kill -0 $server 2>/dev/null || break
    sleep 0.1
  done
  if ! grep -q "waiting for frames" "$tmp/server.log"; then
    fail "slam_server did not come up: $(cat "$tmp/server.log")"
    kill $server 2>/dev/null
    wait $server 2>/dev/null
  else
    # unshare and sh exec'd: the server has the subshell's pid.
    kill -TERM $server
    wait $server
    rc=$?
    if [[ $rc -ne 0 ]]; then
      fail "slam_server exited $rc on SIGTERM: $(cat "$tmp/server.log")"
    elif ! grep -q "stopped before any frame" "$tmp/server.log"; then
      fail "slam_server did not say why it wrote no trajectory: $(cat "$tmp/server.log")"
    else
      echo "ok: slam_server started with profile rgbd_lan, stopped cleanly (idle: exit 0, no trajectory)"
    fi
  fi
fi

echo "== slam_server's ExecStartPre keeps the previous trajectory"
mkdir -p "$tmp/pre"
echo "# old" >"$tmp/pre/trajectory.txt"
touch -d "2024-03-05 06:07:08" "$tmp/pre/trajectory.txt"
(
  eval "set -- $(unit_line "$units/rgbd-slam-server.service" ExecStartPre)"
  cd "$tmp/pre" && "$@"
)
rc=$?
if [[ $rc -ne 0 || -e "$tmp/pre/trajectory.txt" || ! -f "$tmp/pre/trajectory-20240305T060708.txt" ]]; then
  fail "ExecStartPre (rc $rc) left: $(ls "$tmp/pre")"
else
  echo "ok: trajectory.txt -> trajectory-20240305T060708.txt"
fi
# With no previous trajectory it must succeed too (first start).
(
  eval "set -- $(unit_line "$units/rgbd-slam-server.service" ExecStartPre)"
  cd "$tmp/pre" && "$@"
) || fail "ExecStartPre fails without a previous trajectory"

if [[ $failures -gt 0 ]]; then
  echo "$failures check(s) failed"
  exit 1
fi
echo "all checks passed"
