#!/usr/bin/env bash
# Install Debian's chromium (/usr/bin/chromium) for the headless report test.
# Quiet and idempotent: does nothing when /usr/bin/chromium is already there.
# Works as root; as another user it uses sudo (non-interactive) when available.
# Exit status: 0 when /usr/bin/chromium is present at the end, 1 otherwise.
set -euo pipefail

CHROMIUM=/usr/bin/chromium
[ -x "$CHROMIUM" ] && exit 0

if [ "$(id -u)" -eq 0 ]; then
  SUDO=()
elif command -v sudo >/dev/null 2>&1 && sudo -n true >/dev/null 2>&1; then
  SUDO=(sudo -n)
else
  echo "install_chromium.sh: $CHROMIUM is missing and neither root nor passwordless sudo is available" >&2
  exit 1
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "install_chromium.sh: $CHROMIUM is missing and apt-get is not available" >&2
  exit 1
fi

export DEBIAN_FRONTEND=noninteractive
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! { "${SUDO[@]}" apt-get update -qq && \
       "${SUDO[@]}" apt-get install -y -qq --no-install-recommends chromium; } >"$log" 2>&1; then
  echo "install_chromium.sh: apt-get install chromium failed:" >&2
  tail -n 20 "$log" >&2
  exit 1
fi
if [ ! -x "$CHROMIUM" ]; then
  echo "install_chromium.sh: chromium installed but $CHROMIUM is missing" >&2
  exit 1
fi
