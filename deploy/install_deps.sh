#!/usr/bin/env bash
# Installs the Debian 12 packages the project builds and tests with, and the
# viewer's npm packages (three.js for the page, the Foxglove schemas and test
# client; from the npm registry, pinned by the package-lock.json files).
# Idempotent: when everything is already installed it returns in about a second.
set -euo pipefail

packages=(
  build-essential cmake pkg-config ccache clang-format
  libeigen3-dev libopencv-dev libceres-dev liboctomap-dev octovis octomap-tools
  libopenni2-dev openni2-utils
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools default-jre-headless
  libprotobuf-dev protobuf-compiler
  libgtest-dev libgmock-dev libbenchmark-dev
  libzstd-dev libturbojpeg0-dev libyaml-cpp-dev libcli11-dev libspdlog-dev
  libboost-dev nlohmann-json3-dev
  chromium chromium-driver
  clang libclang-rt-14-dev
  iproute2 procps
)
# npm (and Node.js) are usually on the machine already; Debian's npm otherwise.
command -v npm >/dev/null 2>&1 || packages+=(npm)

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$p")
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install_deps: all ${#packages[@]} packages present"
else
  echo "install_deps: installing ${#missing[@]} missing packages: ${missing[*]}"
  sudo_cmd=()
  [[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
  echo "install_deps: packages done"
fi

# The viewer's npm packages: three.js for the page (clients/viewer/web), the
# Foxglove schemas (the build generates .proto files from them) and the
# Foxglove test client's packages (clients/viewer/foxglove). `npm ci` when
# node_modules is absent or older than the lock file (npm writes
# node_modules/.package-lock.json on install).
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
for dir in "$root/clients/viewer/web" "$root/clients/viewer/foxglove"; do
  name=${dir#"$root/"}
  if [[ ! -f "$dir/node_modules/.package-lock.json" ||
        "$dir/package-lock.json" -nt "$dir/node_modules/.package-lock.json" ]]; then
    echo "install_deps: npm ci in $name"
    npm ci --prefix "$dir" --no-audit --no-fund --loglevel=error
  else
    echo "install_deps: npm packages of $name present"
  fi
done
