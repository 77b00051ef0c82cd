#!/usr/bin/env bash
# Installs everything evo needs to build and test: Debian 12's packages, then the dashboard page's npm
# packages from client/dashboard/web/package-lock.json (after which its build works offline).
# Usage: sudo deploy/install-deps.sh   (idempotent; CI and the README call it)
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libspdlog-dev libfmt-dev      # logging
  librandom123-dev              # Philox counter-based RNG, shared by g++ and nvcc code
  libode-dev                    # rigid-body physics of the robots
  libcli11-dev                  # command lines
  nlohmann-json3-dev            # champion files
  libgrpc++-dev protobuf-compiler-grpc protobuf-compiler libprotobuf-dev  # the evo.v1 API
  python3 python3-grpcio python3-protobuf  # the Python client (client/python), with Debian's python3
  libssl-dev                    # SHA-256 of downloaded champions
  libxxhash-dev                 # XXH3, the checkpoints' checksum
  libgtest-dev libgmock-dev     # unit tests
  libbenchmark-dev              # tests/bench
  libcpp-httplib-dev            # the dashboard's web server
  nodejs                        # the dashboard's page is built with Vite (client/dashboard/web)
  chromium                      # the dashboard's browser test
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
# Debian's nodejs comes without npm, which is its own package
command -v npm >/dev/null || dpkg-query -W -f='${Status}' npm 2>/dev/null | grep -q 'install ok installed' ||
  missing+=(npm)
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
else
  "${sudo_cmd[@]}" apt-get update -q
  "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# the page's packages, exactly as the lock file says (none of their install scripts is needed)
web="$(dirname "$0")/../client/dashboard/web"
if [ -f "$web/node_modules/.package-lock.json" ] && [ "$web/node_modules/.package-lock.json" -nt "$web/package-lock.json" ]; then
  echo "install-deps: the dashboard's npm packages are installed"
else
  (cd "$web" && npm ci --ignore-scripts --no-audit --no-fund)
fi
