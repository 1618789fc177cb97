#!/bin/sh
# Cargo runner for the firmware (see .cargo/config.toml): ELF → Intel hex → teensy_loader_cli.
#
#   flash.sh ELF [--mcu=TEENSY40|TEENSY41] [--wait=SECONDS] [--dry-run | --hex-only]
#
# The hex goes to quadwalk-firmware.hex at the top of the target directory (firmware/target, or
# $CARGO_TARGET_DIR), next to the thumbv7em-none-eabihf/ folder that holds ELF: the same file
# build-hex.sh writes. The MCU defaults to $TEENSY_MCU, else TEENSY40. The loader waits for
# the board ("-w": press the Teensy's program button); its whole run, the wait and the
# programming (a second or two), is limited to --wait seconds ($TEENSY_WAIT_S, else 60), after
# which it gives up with a message. Without `timeout` (coreutils) there is no limit, and it says
# so. --dry-run (or QUADWALK_FLASH_DRY_RUN=1) makes the hex
# and prints the loader command without running it; --hex-only makes the hex and stops.
set -eu
if [ $# -lt 1 ]; then
    echo "flash.sh: usage: flash.sh ELF [--mcu=TEENSY40|TEENSY41] [--wait=SECONDS] [--dry-run | --hex-only]" >&2
    exit 2
fi
elf="$1"
shift
mcu="${TEENSY_MCU:-TEENSY40}"
wait_s="${TEENSY_WAIT_S:-60}"
dry="${QUADWALK_FLASH_DRY_RUN:-0}"
load=1
for arg in "$@"; do
    case "$arg" in
        --mcu=*) mcu="${arg#--mcu=}" ;;
        --wait=*) wait_s="${arg#--wait=}" ;;
        --dry-run) dry=1 ;;
        --hex-only) load=0 ;;
        *) echo "flash.sh: unknown argument $arg (see the top of flash.sh)" >&2; exit 2 ;;
    esac
done
case "$mcu" in
    TEENSY40 | TEENSY41) ;;
    *) echo "flash.sh: --mcu must be TEENSY40 or TEENSY41, not $mcu" >&2; exit 2 ;;
esac
case "$wait_s" in
    '' | *[!0-9]* | 0) echo "flash.sh: --wait must be a whole number of seconds above 0, not '$wait_s'" >&2; exit 2 ;;
esac
if [ ! -f "$elf" ]; then
    echo "flash.sh: no such ELF: $elf" >&2
    exit 2
fi

# ELF = <target dir>/thumbv7em-none-eabihf/<profile>/quadwalk-firmware
hex="$(dirname "$(dirname "$(dirname "$elf")")")/quadwalk-firmware.hex"
if command -v arm-none-eabi-objcopy >/dev/null 2>&1; then
    objcopy=arm-none-eabi-objcopy
elif command -v rust-objcopy >/dev/null 2>&1; then
    objcopy=rust-objcopy
else
    echo "flash.sh: no objcopy: apt-get install binutils-arm-none-eabi (or cargo install cargo-binutils)" >&2
    exit 1
fi
"$objcopy" -O ihex "$elf" "$hex"

# Where the image goes (teensy4-bsp's memory map): the boot header and everything loaded at
# reset live in flash; .text runs from ITCM, .rodata from OCRAM, the rest from DTCM.
if command -v arm-none-eabi-size >/dev/null 2>&1; then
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
else
    echo "firmware: $hex"
fi
if [ "$load" = 0 ]; then
    exit 0
fi

set -- teensy_loader_cli --mcu="$mcu" -w -v "$hex"
if [ "$dry" = 1 ]; then
    echo "$*"
    exit 0
fi
if ! command -v teensy_loader_cli >/dev/null 2>&1; then
    echo "flash.sh: no teensy_loader_cli: sudo apt-get install teensy-loader-cli, or open $hex in PJRC's Teensy Loader app" >&2
    exit 1
fi
if ! command -v timeout >/dev/null 2>&1; then
    echo "flash.sh: $hex → $mcu: waiting for the Teensy (no timeout command: no time limit): plug it in and press its program button"
    exec "$@"
fi
echo "flash.sh: $hex → $mcu: waiting up to $wait_s s for the Teensy: plug it in and press its program button"
status=0
# --foreground: Ctrl-C still reaches the loader.
timeout --foreground "$wait_s" "$@" || status=$?
if [ "$status" = 124 ]; then
    echo "flash.sh: no Teensy in bootloader mode after $wait_s s: is it plugged in with a data cable, was its program button pressed, and (Linux) is PJRC's udev rule 00-teensy.rules installed? (--wait=SECONDS waits longer)" >&2
    exit 1
fi
exit "$status"
