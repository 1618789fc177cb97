#!/bin/sh
# Cargo runner for the firmware (see .cargo/config.toml): ELF → Intel hex → teensy_loader_cli.
#
#   flash.sh ELF [--mcu=TEENSY40|TEENSY41] [--dry-run]
#
# The MCU defaults to $TEENSY_MCU, else TEENSY40. --dry-run (or QUADWALK_FLASH_DRY_RUN=1) makes
# the hex and prints the loader command without running it. Press the Teensy's program button
# if the loader waits ("-w") for a board that is already running other code.
set -eu
elf="$1"
shift
mcu="${TEENSY_MCU:-TEENSY40}"
dry="${QUADWALK_FLASH_DRY_RUN:-0}"
for arg in "$@"; do
    case "$arg" in
        --mcu=*) mcu="${arg#--mcu=}" ;;
        --dry-run) dry=1 ;;
        *) echo "flash.sh: unknown argument $arg" >&2; exit 2 ;;
    esac
done
hex="$elf.hex"
if command -v arm-none-eabi-objcopy >/dev/null 2>&1; then
    objcopy=arm-none-eabi-objcopy
elif command -v rust-objcopy >/dev/null 2>&1; then
    objcopy=rust-objcopy
else
    echo "flash.sh: no objcopy: apt-get install binutils-arm-none-eabi (or cargo install cargo-binutils)" >&2
    exit 1
fi
"$objcopy" -O ihex "$elf" "$hex"
if command -v arm-none-eabi-size >/dev/null 2>&1; then
    arm-none-eabi-size "$elf"
fi
echo "flash.sh: $hex → $mcu"
if [ "$dry" = 1 ]; then
    echo "teensy_loader_cli --mcu=$mcu -w -v $hex"
    exit 0
fi
if ! command -v teensy_loader_cli >/dev/null 2>&1; then
    echo "flash.sh: no teensy_loader_cli: apt-get install teensy-loader-cli, or open $hex in the Teensy Loader app" >&2
    exit 1
fi
exec teensy_loader_cli --mcu="$mcu" -w -v "$hex"
