#!/bin/sh
# Builds the firmware (release, thumbv7em-none-eabihf), converts it to Intel hex and prints
# its flash and RAM use. For the test command (cargo xtask) and CI: no board needed.
#
#   firmware/build-hex.sh [cargo build args…]      e.g. --features i2c-400khz
#
# Output: quadwalk-firmware.hex in firmware/target, or in $CARGO_TARGET_DIR when that is set:
# the file `cargo flash` loads (flash.sh makes it). Needs the thumbv7em-none-eabihf target
# (rust-toolchain.toml lists it) and arm-none-eabi-objcopy / -size (Debian:
# binutils-arm-none-eabi, installed here when missing and running as root).
set -eu
cd "$(dirname "$0")"

if ! command -v arm-none-eabi-objcopy >/dev/null 2>&1; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        echo "build-hex.sh: installing binutils-arm-none-eabi" >&2
        apt-get update -qq >/dev/null
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq binutils-arm-none-eabi >/dev/null
    else
        echo "build-hex.sh: needs arm-none-eabi-objcopy: apt-get install binutils-arm-none-eabi" >&2
        exit 1
    fi
fi

cargo build --release "$@"
./flash.sh "${CARGO_TARGET_DIR:-target}/thumbv7em-none-eabihf/release/quadwalk-firmware" --hex-only
