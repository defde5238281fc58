#!/usr/bin/env bash
# One-time set-up of a fresh Debian/Ubuntu machine: system packages (when
# missing and we are root), then the Python venv in .venv with the host package.
# Idempotent: a second run only checks.
set -euo pipefail
cd "$(dirname "$0")/.."

# The kernel virtme-ng boots for the vcan tests: its package name differs by distribution.
kernel_pkg() {
    local f=${OS_RELEASE:-/etc/os-release} id="" id_like=""
    if [ -r "$f" ]; then
        id=$(. "$f" && echo "${ID:-}")
        id_like=$(. "$f" && echo "${ID_LIKE:-}")
    fi
    case " $id $id_like " in
        *" ubuntu "*) echo linux-image-generic ;;
        *" debian "*) echo "linux-image-$(dpkg --print-architecture)" ;;
        *) echo "setup: not Debian or Ubuntu (ID=$id ID_LIKE=$id_like): install a kernel image for" \
                "virtme-ng and the packages of tools/setup.sh by hand" >&2
           return 1 ;;
    esac
}

APT_PKGS=(build-essential pkg-config libcmocka-dev valgrind cppcheck python3-venv
          iproute2 kmod qemu-system-x86 "$(kernel_pkg)" busybox-static
          gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm
          libcairo2                   # cairosvg turns the display's SVG screenshot into PNG
          clang libclang-rt-14-dev    # libFuzzer with ASan and UBSan: tests/fuzz
          can-utils)                  # cangen floods the bus in tests/py/test_vcan_bus.py

missing=()
for p in "${APT_PKGS[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    if [ "$(id -u)" -eq 0 ]; then
        echo "setup: installing ${missing[*]}"
        export DEBIAN_FRONTEND=noninteractive
        apt-get update -qq
        apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
    else
        echo "setup: missing system packages: ${missing[*]} (run as root or install them)" >&2
        exit 1
    fi
fi

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    echo "setup: creating .venv"
    "$PY" -m venv .venv
fi
stamp=.venv/.wheeltherm-installed
if [ ! -f "$stamp" ] || [ host/pyproject.toml -nt "$stamp" ]; then
    .venv/bin/pip install -q --upgrade pip
    .venv/bin/pip install -q -e "host[test]" virtme-ng
    touch "$stamp"
fi
