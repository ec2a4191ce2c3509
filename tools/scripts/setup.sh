#!/usr/bin/env bash
# Set up a fresh machine for obsloc: Debian packages, the project venv (.venv), and the
# CMake build in build/. Idempotent: what is already there is skipped.
#   tools/scripts/setup.sh            install dependencies and build (Release)
#   OBSLOC_BUILD_DIR=dir      build elsewhere (default: build)
#   OBSLOC_BUILD_TYPE=type    CMake build type (default: Release)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$root"

apt_packages=(
  build-essential cmake ninja-build pkg-config
  libceres-dev libeigen3-dev        # NMPC solver and linear algebra
  libgoogle-perftools-dev           # tcmalloc_minimal, the allocator (Ceres allocates per Solve)
  libgtest-dev libgmock-dev         # unit tests
  libbenchmark-dev                  # obsloc_bench
  libcli11-dev libyaml-cpp-dev      # CLI parsing, config files
  nlohmann-json3-dev libfmt-dev     # JSON output, formatting
  libglib2.0-0                      # liblcm's runtime dependency
  python3-venv default-jdk-headless # project venv; javac/jar for the lcm-spy types jar
  iproute2 util-linux               # private network namespaces for the LCM UDP tests
  clang libclang-rt-14-dev          # libFuzzer (clang's -fsanitize=fuzzer runtime): tools/scripts/fuzz.sh
  cppcheck                          # static analysis of core/: tools/scripts/cppcheck.sh
  slurm-wlm munge                   # the Slurm sweep test's one-node cluster: tests/slurm/one_node_slurm.sh
)
missing=()
for p in "${apt_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${missing[*]}"
  sudo_cmd=""; [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  python3 -m venv .venv
fi
# First the C++ build's requirement (the lcm wheel: liblcm, lcm-gen, CMake config), then the
# analysis package, editable, with its dev extra (pytest, casadi): analysis/pyproject.toml.
# The stamp holds the files installed from; nothing is done while they are unchanged.
stamp=.venv/.obsloc-requirements
py_inputs=(analysis/requirements-build.txt analysis/pyproject.toml)
if ! cat "${py_inputs[@]}" | cmp -s - "$stamp" || [ ! -x .venv/bin/obsloc-plot ]; then
  echo "setup: installing Python packages into .venv"
  pip=(.venv/bin/pip install -q --disable-pip-version-check)
  "${pip[@]}" -r analysis/requirements-build.txt
  "${pip[@]}" -e "analysis[dev]"
  cat "${py_inputs[@]}" > "$stamp"
fi

build_dir="${OBSLOC_BUILD_DIR:-build}"
build_type="${OBSLOC_BUILD_TYPE:-Release}"
if [ ! -f "$build_dir/CMakeCache.txt" ]; then
  cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE="$build_type" ${OBSLOC_CMAKE_ARGS:-}
fi
cmake --build "$build_dir" --parallel "$(nproc)"

# The Python module obsloc (tools/python) is built into $build_dir/python: a .pth file puts that
# directory on .venv's path, so that `.venv/bin/python -c 'import obsloc'` works.
if [ -d "$build_dir/python" ]; then
  site="$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
  echo "$(cd "$build_dir/python" && pwd)" > "$site/obsloc-module.pth"
fi
