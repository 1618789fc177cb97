#!/bin/sh
# Builds the firmware (release, thumbv7em-none-eabihf), converts it to Intel hex and prints
# its flash and RAM use. For the test command (cargo xtask) and CI: no board needed.
#
#   firmware/build-hex.sh [cargo build args…]      e.g. --features i2c-400khz
#
# Output: quadwalk-firmware.hex in firmware/target, or in $CARGO_TARGET_DIR when that is set.
# Needs the thumbv7em-none-eabihf target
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
out="${CARGO_TARGET_DIR:-target}"
elf="$out/thumbv7em-none-eabihf/release/quadwalk-firmware"
hex="$out/quadwalk-firmware.hex"
arm-none-eabi-objcopy -O ihex "$elf" "$hex"

# Where the image goes (teensy4-bsp's memory map): the boot header and everything loaded at
# reset live in flash; .text runs from ITCM, .rodata from OCRAM, the rest from DTCM.
arm-none-eabi-size -A "$elf" | awk -v hex="$hex" '
    { size[$1] = $2 }
    END {
        flash = size[".boot"] + size[".vector_table"] + size[".text"] + size[".rodata"] + size[".data"]
        dtcm = size[".stack"] + size[".vector_table"] + size[".data"] + size[".bss"]
        ocram = size[".rodata"] + size[".uninit"] + size[".heap"]
        printf "firmware: %s\n", hex
        printf "  flash image  %7d B  (of 1984 KiB)\n", flash
        printf "  ITCM  .text  %7d B  (of 192 KiB)\n", size[".text"]
        printf "  DTCM         %7d B  (of 320 KiB: stack %d, bss %d, data %d, vectors %d)\n", dtcm, size[".stack"], size[".bss"], size[".data"], size[".vector_table"]
        printf "  OCRAM        %7d B  (of 512 KiB: rodata %d, heap %d unused, uninit %d)\n", ocram, size[".rodata"], size[".heap"], size[".uninit"]
    }'
