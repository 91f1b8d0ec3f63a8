#!/usr/bin/env bash
# Set up sawbench in ./.venv on a fresh machine.
#   bash scripts/setup.sh          the package and every optional extra (no torch)
#   bash scripts/setup.sh --test   also the test tools, torch (CPU), the training extra and, when run as root on
#                                  Debian, the system packages the tests use (Chromium,
#                                  the AVR toolchain and simavr, OSMesa)
set -euo pipefail
cd "$(dirname "$0")/.."
want_test=0
for arg in "$@"; do
  case "$arg" in
    --test) want_test=1 ;;
    *) echo "usage: bash scripts/setup.sh [--test]" >&2; exit 2 ;;
  esac
done

if [ "$want_test" = 1 ] && command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
  need=""
  for pkg in chromium gcc-avr avr-libc arduino-core-avr simavr libsimavr-dev libsimavrparts1 libelf-dev \
             libosmesa6 g++ make; do
    dpkg -s "$pkg" >/dev/null 2>&1 || need="$need $pkg"
  done
  if [ -n "$need" ]; then
    echo "installing Debian packages:$need"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    # shellcheck disable=SC2086
    apt-get install -y -qq --no-install-recommends $need >/dev/null
  fi
fi

python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
if [ "$want_test" = 1 ]; then
  # The CPU build of torch (an optional extra: the roadrunner actor.pt and TorchScript policies).
  .venv/bin/python -m pip install -q "torch==2.13.0"
  .venv/bin/python -m pip install -q -e ".[all,test,train]"
else
  .venv/bin/python -m pip install -q -e ".[all]"
fi
echo "sawbench is installed in .venv ($(.venv/bin/sawbench --version))"
