#!/usr/bin/env bash
# Cross-builds the agent-only configuration (-DRGBD_AGENT_ONLY=ON) for arm64
# (aarch64) on this Debian 12 amd64 host, and prints where the binaries are.
#
#   deploy/cross/build_arm64.sh [--sysroot-root DIR] [--build DIR] [--jobs N]
#
# 1. Host packages, only the missing ones: the cross compiler
#    g++-aarch64-linux-gnu (the compiler part of crossbuild-essential-arm64),
#    qemu-user (to run the result here), and the native generators the build
#    runs (fastddsgen, protoc). Every install is simulated first and refused
#    if apt would remove anything.
# 2. The arm64 sysroot, only when missing or when the package list changed:
#    the agent's dependencies as Debian 12 arm64 packages, resolved and
#    downloaded by apt with a private state of its own (DIR/apt) and unpacked
#    with dpkg-deb -x into DIR/sysroot. The host's dpkg database is never
#    touched: no `dpkg --add-architecture`, no :arm64 package installed. (A
#    multiarch install next to the native -dev packages is not possible here:
#    libopencv-dev and libyaml-cpp-dev are not Multi-Arch: same, so apt would
#    remove the amd64 ones the native build needs.)
# 3. CMake with deploy/cross/aarch64-linux-gnu.cmake into the build folder,
#    warnings as errors, as deploy/build.sh does natively.
#
# Defaults: --sysroot-root /opt/rgbd-arm64 ($RGBD_ARM64_ROOT), --build
# build-arm64 in the checkout ($RGBD_ARM64_BUILD_DIR), --jobs nproc
# ($RGBD_JOBS). A build folder configured without this toolchain (a native
# one) is refused. To take Debian's newest arm64 packages, delete
# /opt/rgbd-arm64/sysroot.stamp: the next run makes the sysroot again.
# Exit 0 with the binaries built; 1 on any failure (with what failed); 2 on
# a bad argument.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
arm_root=${RGBD_ARM64_ROOT:-/opt/rgbd-arm64}
build_dir=${RGBD_ARM64_BUILD_DIR:-$root/build-arm64}
jobs=${RGBD_JOBS:-$(nproc)}

usage() { sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed '$d; s/^# \{0,1\}//'; }
while [[ $# -gt 0 ]]; do
  case $1 in
    --sysroot-root) arm_root=${2:?--sysroot-root needs a folder}; shift 2 ;;
    --build) build_dir=${2:?--build needs a folder}; shift 2 ;;
    --jobs) jobs=${2:?--jobs needs a number}; shift 2 ;;
    -h | --help) usage; exit 0 ;;
    *) echo "build_arm64: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[[ $jobs =~ ^[1-9][0-9]*$ ]] || { echo "build_arm64: --jobs must be a positive number, not '$jobs'" >&2; exit 2; }
mkdir -p "$arm_root" "$build_dir"
arm_root=$(cd "$arm_root" && pwd)
build_dir=$(cd "$build_dir" && pwd)
sysroot=$arm_root/sysroot
toolchain=$root/deploy/cross/aarch64-linux-gnu.cmake
if [[ -f $build_dir/CMakeCache.txt ]] && ! grep -q "^CMAKE_TOOLCHAIN_FILE:.*=$toolchain\$" "$build_dir/CMakeCache.txt"; then
  echo "build_arm64: $build_dir holds a build configured without $toolchain (a native build?);" \
    "give the cross build its own folder (--build)" >&2
  exit 2
fi
started=$(date +%s)
step_started=$started
step_done() {
  local now
  now=$(date +%s)
  echo "build_arm64: $1 took $((now - step_started)) s"
  step_started=$now
}

# The agent's build dependencies for arm64 (what the agent-only
# configuration finds: top CMakeLists.txt, common/, idl/, sensor_agent/).
# libopencv-dev as a whole: its CMake package checks that every module's
# library exists.
arm64_packages=(
  libc6-dev libstdc++-12-dev
  libopencv-dev libeigen3-dev libyaml-cpp-dev libspdlog-dev libcli11-dev
  libfastrtps-dev libfastcdr-dev libprotobuf-dev libopenni2-dev
  libzstd-dev libturbojpeg0-dev
)
host_packages=(
  g++-aarch64-linux-gnu qemu-user
  cmake pkg-config ccache fastddsgen default-jre-headless protobuf-compiler
)

# --- 1. host packages -------------------------------------------------------
missing=()
for p in "${host_packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$p")
done
if [[ ${#missing[@]} -eq 0 ]]; then
  echo "build_arm64: host packages present (${host_packages[*]})"
else
  [[ $(id -u) -eq 0 ]] || { echo "build_arm64: host packages missing (${missing[*]}); run as root" >&2; exit 1; }
  echo "build_arm64: installing host packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  simulation=$(apt-get install -s --no-install-recommends "${missing[@]}")
  if grep -q '^Remv' <<<"$simulation"; then
    echo "build_arm64: installing ${missing[*]} would remove host packages; refused:" >&2
    grep '^Remv' <<<"$simulation" >&2
    exit 1
  fi
  apt-get install -y -qq --no-install-recommends --no-remove "${missing[@]}" >/dev/null
fi
step_done "host packages"

# --- 2. the arm64 sysroot ---------------------------------------------------
apt_dir=$arm_root/apt
apt_conf=$apt_dir/apt.conf
wanted="bookworm arm64: ${arm64_packages[*]}"
stamp=$arm_root/sysroot.stamp
if [[ -f $stamp && "$(cat "$stamp")" == "$wanted" && -d $sysroot/usr/include/aarch64-linux-gnu ]]; then
  echo "build_arm64: sysroot $sysroot present"
else
  echo "build_arm64: making the arm64 sysroot in $sysroot"
  mkdir -p "$apt_dir"/etc/apt.conf.d "$apt_dir"/etc/preferences.d "$apt_dir"/etc/sources.list.d \
    "$apt_dir"/state/lists/partial "$apt_dir"/cache/archives/partial
  # An empty package status: apt resolves the whole dependency closure, as
  # for an empty arm64 system.
  : >"$apt_dir/state/status"
  keyring=/usr/share/keyrings/debian-archive-keyring.gpg
  cat >"$apt_dir/etc/sources.list" <<EOF
deb [arch=arm64 signed-by=$keyring] http://deb.debian.org/debian bookworm main
deb [arch=arm64 signed-by=$keyring] http://deb.debian.org/debian bookworm-updates main
deb [arch=arm64 signed-by=$keyring] http://deb.debian.org/debian-security bookworm-security main
EOF
  # Dir::Etc::Parts points away from /etc/apt/apt.conf.d: none of the host's
  # apt settings or hooks apply to this private apt.
  cat >"$apt_conf" <<EOF
APT::Architecture "arm64";
APT::Architectures { "arm64"; };
APT::Install-Recommends "false";
Acquire::Languages "none";
Dir::State "$apt_dir/state";
Dir::State::status "$apt_dir/state/status";
Dir::Cache "$apt_dir/cache";
Dir::Etc::SourceList "$apt_dir/etc/sources.list";
Dir::Etc::SourceParts "$apt_dir/etc/sources.list.d";
Dir::Etc::Parts "$apt_dir/etc/apt.conf.d";
Dir::Etc::Preferences "$apt_dir/etc/preferences";
Dir::Etc::PreferencesParts "$apt_dir/etc/preferences.d";
EOF
  APT_CONFIG=$apt_conf apt-get update -qq
  # Only the newest version of each package stays in the cache.
  APT_CONFIG=$apt_conf apt-get autoclean -qq
  APT_CONFIG=$apt_conf apt-get install -y -qq --download-only "${arm64_packages[@]}" >/dev/null
  step_done "arm64 package download"

  rm -rf "$sysroot" "$sysroot.files"
  mkdir -p "$sysroot"
  # Which package each file came from, for the board's runtime packages.
  for deb in "$apt_dir"/cache/archives/*.deb; do
    pkg=$(dpkg-deb -f "$deb" Package)
    dpkg-deb -X "$deb" "$sysroot" | sed "s|^\./|$pkg /|" >>"$sysroot.files"
  done
  # Absolute symlinks point into the host's /: make them relative, inside
  # the sysroot (libz.so -> /lib/aarch64-linux-gnu/libz.so.1.2.13 and the like).
  while IFS= read -r -d '' link; do
    target=$(readlink "$link")
    ln -sfn "$(realpath -m --relative-to="$(dirname "$link")" "$sysroot$target")" "$link"
  done < <(find "$sysroot" -type l -lname '/*' -print0)
  # Some packages' CMake files name their libraries and headers by absolute
  # paths ("/usr/lib/aarch64-linux-gnu/libjpeg.so.62.3.0"), which CMake does
  # not re-root: put the sysroot in front (CMAKE_SYSROOT, evaluated when the
  # file is read, so the sysroot stays movable).
  # shellcheck disable=SC2016 # ${CMAKE_SYSROOT} is CMake's, written literally
  find "$sysroot/usr/lib/aarch64-linux-gnu/cmake" "$sysroot/usr/lib/cmake" "$sysroot/usr/share" \
    -name '*.cmake' -type f -exec grep -lZE '[";]/usr/' {} + 2>/dev/null |
    xargs -0 -r sed -i -E 's#([";])/usr/#\1${CMAKE_SYSROOT}/usr/#g'
  # What the packages' maintainer scripts would do that linking needs: the
  # update-alternatives links of BLAS and LAPACK (OpenCV's core needs them).
  lib=$sysroot/usr/lib/aarch64-linux-gnu
  for so in blas/libblas.so.3 lapack/liblapack.so.3; do
    [[ -e $lib/$so ]] && ln -sfn "$so" "$lib/$(basename "$so")"
  done
  echo "$wanted" >"$stamp"
  echo "build_arm64: sysroot: $(find "$apt_dir/cache/archives" -name '*.deb' | wc -l) packages, $(du -sh "$sysroot" | cut -f1)"
fi
step_done "sysroot"

# --- 3. configure and build -------------------------------------------------
export CCACHE_BASEDIR="$root"
if ! cmake -S "$root" -B "$build_dir" -DCMAKE_TOOLCHAIN_FILE="$toolchain" \
  -DRGBD_ARM64_SYSROOT="$sysroot" -DRGBD_AGENT_ONLY=ON -DCMAKE_BUILD_TYPE=Release \
  -DRGBD_WARNINGS_AS_ERRORS=ON >"$build_dir/configure.log" 2>&1; then
  cat "$build_dir/configure.log"
  echo "build_arm64: CMake configure failed (log: $build_dir/configure.log)" >&2
  exit 1
fi
cmake --build "$build_dir" -j "$jobs"
step_done "cross build"

# --- where the binaries are, and what the board needs -----------------------
echo "build_arm64: binaries (aarch64) in $build_dir/bin:"
for exe in "$build_dir"/bin/*; do
  [[ -f $exe && -x $exe ]] || continue
  machine=$(readelf -h "$exe" | sed -n 's/^ *Machine: *//p')
  printf '  %-40s %8s KiB  %s\n' "$exe" "$(($(stat -c %s "$exe") / 1024))" "$machine"
done
# The Debian packages holding the agent's direct shared-library needs: what
# the board installs (deploy/cross/README.md).
agent=$build_dir/bin/sensor_agent
runtime=()
while read -r soname; do
  pkg=$(awk -v a="/lib/aarch64-linux-gnu/$soname" -v b="/usr/lib/aarch64-linux-gnu/$soname" \
    '$2 == a || $2 == b {print $1; exit}' "$sysroot.files")
  runtime+=("${pkg:-?$soname}")
done < <(readelf -d "$agent" | sed -n 's/.*Shared library: \[\(.*\)\]/\1/p')
mapfile -t runtime < <(printf '%s\n' "${runtime[@]}" | sort -u)
echo "build_arm64: the board's runtime packages (Debian 12 arm64): ${runtime[*]}"

# The bundle for the board: what deploy/systemd/install_robot_agent.sh
# installs, in the layout of deploy/systemd/README.md.
bundle=$build_dir/rgbd-agent-arm64
rm -rf "$bundle" "$bundle.tar.gz"
install -d "$bundle/opt/rgbd/bin" "$bundle/etc/rgbd/dds" "$bundle/etc/systemd/system" \
  "$bundle/etc/sysusers.d" "$bundle/etc/sysctl.d" "$bundle/opt/rgbd/share/doc/systemd"
# Stripped of the symbol table (Release has no debug information anyway).
install -m755 -s --strip-program=aarch64-linux-gnu-strip "$agent" "$build_dir/bin/oni_probe" \
  "$bundle/opt/rgbd/bin/"
install -m644 "$root/deploy/config/sensor_agent.yaml" "$root/deploy/systemd/agent.env.example" "$bundle/etc/rgbd/"
install -m644 "$root/deploy/dds/lan.xml" "$root/deploy/dds/wifi.xml" "$bundle/etc/rgbd/dds/"
install -m644 "$root/deploy/systemd/rgbd-sensor-agent.service" "$bundle/etc/systemd/system/"
install -m644 "$root/deploy/systemd/rgbd.sysusers.conf" "$bundle/etc/sysusers.d/rgbd.conf"
install -m644 "$root/deploy/systemd/90-rgbd-dds.conf" "$bundle/etc/sysctl.d/"
install -m644 "$root/deploy/systemd/README.md" "$bundle/opt/rgbd/share/doc/systemd/"
install -m755 "$root/deploy/systemd/install_robot_agent.sh" "$bundle/"
{
  echo "# Debian 12 packages the agent's shared libraries come from (deploy/cross/build_arm64.sh)"
  echo "arch: arm64"
  printf '%s\n' "${runtime[@]}"
} >"$bundle/runtime-packages.txt"
tar -C "$build_dir" -czf "$bundle.tar.gz" "$(basename "$bundle")"
echo "build_arm64: board bundle $bundle.tar.gz ($(($(stat -c %s "$bundle.tar.gz") / 1024)) KiB;" \
  "on the board: tar xzf, then sudo ./install_robot_agent.sh)"
echo "build_arm64: done in $(($(date +%s) - started)) s; agent: $agent"
