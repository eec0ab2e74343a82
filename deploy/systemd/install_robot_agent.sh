#!/usr/bin/env bash
# Installs the sensor agent on the robot's computer from the bundle that
# deploy/cross/build_arm64.sh writes (build-arm64/rgbd-agent-arm64.tar.gz),
# or from a native agent-only build's bundle of the same layout. Run on the
# board, as root, inside the unpacked bundle:
#
#   tar xzf rgbd-agent-arm64.tar.gz && cd rgbd-agent-arm64 && sudo ./install_robot_agent.sh
#   sudo ./install_robot_agent.sh --root /tmp/fake   # files only, into a folder (no apt, no systemd)
#
# 1. The runtime packages the agent links (runtime-packages.txt, Debian 12
#    names; apt installs only the missing ones, simulated first and refused
#    if apt would remove anything).
# 2. The files, as deploy/systemd/README.md lays them out: /opt/rgbd/bin/,
#    /etc/rgbd/ (sensor_agent.yaml, the DDS profiles, agent.env from the
#    example unless one exists: an existing agent.env or sensor_agent.yaml
#    is kept), the unit, the sysusers and sysctl files.
# 3. systemd-sysusers, sysctl --system, daemon-reload. It does not enable
#    the unit: edit /etc/rgbd/agent.env first (domain, profile, source), then
#    `systemctl enable --now rgbd-sensor-agent.service`.
# Exit 0 installed; 1 on a failure (with what failed); 2 on a bad argument.
set -euo pipefail
bundle=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
dest=""
while [[ $# -gt 0 ]]; do
  case $1 in
    --root) dest=${2:?--root needs a folder}; shift 2 ;;
    -h | --help) sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "install_robot_agent: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
for f in opt/rgbd/bin/sensor_agent etc/rgbd/sensor_agent.yaml etc/rgbd/agent.env.example \
  etc/systemd/system/rgbd-sensor-agent.service runtime-packages.txt; do
  [[ -e $bundle/$f ]] || { echo "install_robot_agent: $bundle/$f missing: not an agent bundle" >&2; exit 1; }
done

if [[ -z $dest ]]; then
  [[ $(id -u) -eq 0 ]] || { echo "install_robot_agent: run as root (or with --root DIR)" >&2; exit 1; }
  want=$(sed -n 's/^\(Debian-Architecture\|arch\): *//p' "$bundle/runtime-packages.txt")
  have=$(dpkg --print-architecture)
  if [[ -n $want && $want != "$have" ]]; then
    echo "install_robot_agent: this bundle is for $want, this machine is $have" >&2
    exit 1
  fi
  mapfile -t packages < <(grep -v -e '^#' -e ':' -e '^$' "$bundle/runtime-packages.txt")
  missing=()
  for p in "${packages[@]}"; do
    status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
    [[ $status == "install ok installed" ]] || missing+=("$p")
  done
  if [[ ${#missing[@]} -gt 0 ]]; then
    echo "install_robot_agent: installing ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    if apt-get install -s --no-install-recommends "${missing[@]}" | grep '^Remv'; then
      echo "install_robot_agent: apt would remove the packages above; refused" >&2
      exit 1
    fi
    apt-get install -y -qq --no-install-recommends --no-remove "${missing[@]}"
  else
    echo "install_robot_agent: runtime packages present (${packages[*]})"
  fi
fi

root=${dest:-}
install -d "$root/opt/rgbd/bin" "$root/etc/rgbd/dds" "$root/etc/systemd/system" \
  "$root/etc/sysusers.d" "$root/etc/sysctl.d" "$root/opt/rgbd/share/doc/systemd"
install -m755 "$bundle"/opt/rgbd/bin/* "$root/opt/rgbd/bin/"
install -m644 "$bundle"/etc/rgbd/dds/*.xml "$root/etc/rgbd/dds/"
[[ -e $root/etc/rgbd/sensor_agent.yaml ]] || install -m644 "$bundle/etc/rgbd/sensor_agent.yaml" "$root/etc/rgbd/"
[[ -e $root/etc/rgbd/agent.env ]] || install -m640 "$bundle/etc/rgbd/agent.env.example" "$root/etc/rgbd/agent.env"
install -m644 "$bundle/etc/systemd/system/rgbd-sensor-agent.service" "$root/etc/systemd/system/"
install -m644 "$bundle/etc/sysusers.d/rgbd.conf" "$root/etc/sysusers.d/"
install -m644 "$bundle/etc/sysctl.d/90-rgbd-dds.conf" "$root/etc/sysctl.d/"
install -m644 "$bundle/opt/rgbd/share/doc/systemd/README.md" "$root/opt/rgbd/share/doc/systemd/"

if [[ -z $dest ]]; then
  systemd-sysusers
  sysctl --system >/dev/null
  systemctl daemon-reload
fi
echo "install_robot_agent: installed into ${dest:-/}; next: edit ${dest}/etc/rgbd/agent.env," \
  "then systemctl enable --now rgbd-sensor-agent.service"
