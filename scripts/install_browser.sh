#!/usr/bin/env bash
# Debian's headless Chromium and its matching chromedriver, for the replay page's browser test
# (tests/test_view.py, through tandemlift.view.browser). Idempotent and quiet: nothing happens
# when both are there. Installing needs root and apt (as in CI); elsewhere it says what to install.
set -euo pipefail
if [ -x /usr/bin/chromium ] && [ -x /usr/bin/chromedriver ]; then
    exit 0
fi
if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null; then
    echo "install_browser: /usr/bin/chromium or /usr/bin/chromedriver is missing; install" \
        "Debian's chromium and chromium-driver (tests/test_view.py skips, or fails under CI)" >&2
    exit 0
fi
echo "install_browser: installing chromium and chromium-driver (apt-get)"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq >/dev/null
apt-get install -y -qq --no-install-recommends chromium chromium-driver >/dev/null
