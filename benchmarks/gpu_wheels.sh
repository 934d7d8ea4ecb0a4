#!/usr/bin/env bash
# The wheels benchmarks/gpu_check.sh installs on the GPU machine (Python 3.12 there, no
# package index): rbcsph's run-time dependencies that its image lacks. CoolProp (6.5 MB) is
# left out to keep the travelling tree under the device's 64 MiB (Taichi's wheel alone is
# 54 MiB): the helium cases then report the missing module.
set -euo pipefail
cd "$(dirname "$0")/.."
grep -qx "/.whl/" .git/info/exclude 2>/dev/null || echo "/.whl/" >> .git/info/exclude
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
  --platform manylinux_2_27_x86_64 --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 -d .whl \
  taichi==1.7.4 pydantic pydantic-core annotated-types typing-inspection tomli-w meshio dill colorama
du -sh .whl
