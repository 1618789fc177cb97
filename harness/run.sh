#!/usr/bin/env bash
# Proves the promise of docs/design.md §1 on an emulated Cortex-M7: the scripted 60 s scenario (crates/quadwalk-scenario)
# must give the same stream hash on the host and on QEMU's mps2-an500 (Cortex-M7), bit for bit,
# open loop and in its IMU run (the scripted attitude handed to Body::tick_measured: levelling,
# the IMU lost, a fall and the stand-up).
# Then prints the instructions each Body::tick executed on the M7 (per run) and each step of the
# attitude filter (Attitude::fuse on the IMU run's readings), and measures the robot
# application's control step's stack depth by stack painting (harness/m7/src/bin/stack.rs; fails
# above half the firmware's 16 KiB stack).
#
#   harness/run.sh                  # both M7 builds, host comparison, instruction counts,
#                                   # the control step's worst-case stack (cortex-m7)
#   QW_M7_CPUS=generic harness/run.sh
#
# Builds (release): the QEMU plugin harness/qemu-insn, the host example host_hash and, for each
# entry of QW_M7_CPUS, the firmware-like binary harness/m7:
#   generic    plain thumbv7em-none-eabihf (FPv4-SP: single-precision FPU, no VMINNM/VMAXNM)
#   cortex-m7  the same with -C target-cpu=cortex-m7 (FPv5-D16, as on the Teensy 4's i.MX RT1062:
#              f32::min/max become VMINNM/VMAXNM, scheduling for the M7's dual-issue pipeline)
# Fails (exit 1) unless every M7 summary equals the host's; on a mismatch it reruns both sides
# with per-tick traces and prints the first tick that differs. Exit 2: a tool is missing.
#
# Needs: cargo with the thumbv7em-none-eabihf target, qemu-system-arm (Debian 12: package
# qemu-system-arm, QEMU 7.2, built with plugin support), nm (GNU binutils reads the ARM ELF).
# Environment: QEMU (qemu-system-arm), NM (nm), QW_QEMU_TIMEOUT_S (120 per QEMU run),
# QW_M7_CPUS ("generic cortex-m7"), QW_TRACE_ON_MISMATCH (1).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
QEMU="${QEMU:-qemu-system-arm}"
NM="${NM:-nm}"
timeout_s="${QW_QEMU_TIMEOUT_S:-120}"
cpus="${QW_M7_CPUS:-generic cortex-m7}"
trace_on_mismatch="${QW_TRACE_ON_MISMATCH:-1}"
work="$root/target/harness-m7"
mkdir -p "$work"
start_s=$SECONDS

die() { echo "harness: $*" >&2; exit "${2:-1}"; }

command -v cargo >/dev/null || die "cargo not found" 2
command -v "$QEMU" >/dev/null ||
    die "$QEMU not found (Debian/Ubuntu: apt-get install -y qemu-system-arm)" 2
"$QEMU" -machine help | grep -q '^mps2-an500 ' || die "$QEMU has no mps2-an500 machine" 2
command -v "$NM" >/dev/null || die "$NM not found (apt-get install -y binutils)" 2
rustup target list --installed 2>/dev/null | grep -qx thumbv7em-none-eabihf ||
    echo "harness: note: rustup does not list thumbv7em-none-eabihf (rustup target add thumbv7em-none-eabihf)" >&2

echo "== building the QEMU plugin and the host example (release)"
cargo build -q --release --manifest-path "$here/qemu-insn/Cargo.toml" \
    --target-dir "$root/target/harness-qemu-insn"
plugin="$root/target/harness-qemu-insn/release/libqemu_insn.so"
[ -f "$plugin" ] || die "plugin not built: $plugin"
(cd "$root" && CARGO_TARGET_DIR="$root/target/harness" \
    cargo build -q --release -p quadwalk-scenario --example host_hash)
host_bin="$root/target/harness/release/examples/host_hash"

# Summary lines only: key=value, no comments.
summary() { grep -E '^[a-z_0-9]+=' "$1" | grep -v '^tick=' || true; }

# build_m7 VARIANT [FEATURES] -> prints the ELF path
build_m7() {
    local variant="$1" features="${2:-}" flags="-C link-arg=-Tlink.x" dir
    [ "$variant" = cortex-m7 ] && flags="$flags -C target-cpu=cortex-m7"
    [ "$variant" = generic ] || [ "$variant" = cortex-m7 ] || die "unknown M7 variant $variant" 2
    dir="$work/$variant${features:+-$features}"
    (cd "$here/m7" && RUSTFLAGS="$flags" cargo build -q --release --target-dir "$dir" \
        ${features:+--features "$features"}) >&2
    echo "$dir/thumbv7em-none-eabihf/release/quadwalk-m7"
}

# run_qemu ELF STDOUT [PLUGIN_ARGS]
run_qemu() {
    local elf="$1" out="$2" plugin_args=() rc=0
    [ -n "${3:-}" ] && plugin_args=(-plugin "$3")
    timeout -k 5 "$timeout_s" "$QEMU" -machine mps2-an500 -cpu cortex-m7 -nographic \
        -monitor none -serial none -semihosting-config enable=on,target=native \
        "${plugin_args[@]}" -kernel "$elf" >"$out" 2>"$out.err" || rc=$?
    if [ "$rc" -ne 0 ]; then
        cat "$out" "$out.err" >&2
        [ "$rc" -eq 124 ] && die "QEMU timed out after ${timeout_s}s ($elf)"
        die "QEMU exited with $rc ($elf)"
    fi
}

symbol() { # ELF NAME -> address (hex, Thumb bit as in the symbol table)
    local addrs
    addrs="$("$NM" "$1" | awk -v n="$2" '$3 ~ n {print $1}')"
    [ "$(echo "$addrs" | grep -c .)" -eq 1 ] || die "symbol $2 found $(echo "$addrs" | grep -c .) times in $1"
    echo "$addrs"
}

locate_divergence() { # VARIANT
    echo "== tracing both sides to find the first differing tick ($1)"
    local elf
    elf="$(build_m7 "$1" trace)"
    run_qemu "$elf" "$work/$1.trace.txt"
    "$host_bin" --trace >"$work/host.trace.txt"
    local first
    first="$(diff <(grep '^tick=' "$work/host.trace.txt") <(grep '^tick=' "$work/$1.trace.txt") |
        grep -m2 -E '^[<>]' || true)"
    if [ -n "$first" ]; then
        echo "$first" | sed 's/^</host:/; s/^>/m7:  /'
    else
        echo "(the open-loop per-tick traces agree: the difference is in the IMU run or the summary's counters)"
    fi
}

"$host_bin" >"$work/host.txt"
summary "$work/host.txt" >"$work/host.summary"
host_hash="$(sed -n 's/^stream_hash=//p' "$work/host.summary")"
[ -n "$host_hash" ] || die "host_hash printed no stream_hash"
host_imu_hash="$(sed -n 's/^imu_stream_hash=//p' "$work/host.summary")"
[ -n "$host_imu_hash" ] || die "host_hash printed no imu_stream_hash"

status=0
for variant in $cpus; do
    echo "== M7 ($variant): build and run on QEMU mps2-an500"
    elf="$(build_m7 "$variant")"
    begin="$(symbol "$elf" qw_mark_begin)"
    end="$(symbol "$elf" qw_mark_end)"
    counts="$work/$variant.counts"
    run_qemu "$elf" "$work/$variant.txt" "$plugin,begin=0x$begin,end=0x$end,out=$counts"
    summary "$work/$variant.txt" >"$work/$variant.summary"
    m7_hash="$(sed -n 's/^stream_hash=//p' "$work/$variant.summary")"
    ticks="$(sed -n 's/^ticks=//p' "$work/$variant.summary")"
    rate="$(sed -n 's/^rate_hz=//p' "$work/$variant.summary")"
    if cmp -s "$work/host.summary" "$work/$variant.summary"; then
        echo "PASS  host stream_hash=$host_hash  M7($variant) stream_hash=$m7_hash  ticks=$ticks"
        echo "      IMU run: host imu_stream_hash=$host_imu_hash  M7($variant) imu_stream_hash=$(sed -n 's/^imu_stream_hash=//p' "$work/$variant.summary")"
        echo "      the planner's runs: host planned_stream_hash=$(sed -n 's/^planned_stream_hash=//p' "$work/host.summary") planned_imu_stream_hash=$(sed -n 's/^planned_imu_stream_hash=//p' "$work/host.summary"), equal on the M7"
    else
        echo "FAIL  host stream_hash=$host_hash  M7($variant) stream_hash=${m7_hash:-none}"
        diff "$work/host.summary" "$work/$variant.summary" | sed 's/^/    /' || true
        status=1
        [ "$trace_on_mismatch" = 1 ] && locate_divergence "$variant"
        continue
    fi
    calib="$(sed -n 's/^# calibration_runs=//p' "$work/$variant.txt")"
    [ -n "$calib" ] || die "the M7 output names no calibration_runs"
    imu_ticks="$(sed -n 's/^imu_ticks=//p' "$work/$variant.summary")"
    [ -n "$imu_ticks" ] || die "the M7 output has no IMU run (imu_ticks)"
    planned_ticks="$(sed -n 's/^planned_ticks=//p' "$work/$variant.summary")"
    planned_imu_ticks="$(sed -n 's/^planned_imu_ticks=//p' "$work/$variant.summary")"
    [ -n "$planned_ticks" ] && [ -n "$planned_imu_ticks" ] ||
        die "the M7 output has no planner's runs (planned_ticks, planned_imu_ticks)"
    fuse_runs="$(sed -n 's/^# fuse_runs=//p' "$work/$variant.txt")"
    [ -n "$fuse_runs" ] || die "the M7 output names no fuse_runs"
    lines="$(wc -l <"$counts")"
    [ "$lines" -eq $((calib + ticks + imu_ticks + planned_ticks + planned_imu_ticks + fuse_runs)) ] ||
        die "instruction counts: $lines regions, expected $calib calibration + $ticks + $imu_ticks + $planned_ticks + $planned_imu_ticks ticks + $fuse_runs filter steps"
    overhead="$(head -n "$calib" "$counts" | sort -u)"
    [ "$(echo "$overhead" | wc -l)" -eq 1 ] || die "calibration regions differ: $overhead"
    slice() { # FIRST COUNT -> "index instructions" lines of regions FIRST+1 … FIRST+COUNT
        awk -v o="$overhead" -v a="$1" -v b="$2" 'NR > a && NR <= a + b {print NR - a - 1, $1 - o}' "$counts"
    }
    slice "$calib" "$ticks" >"$work/$variant.per_tick"
    slice $((calib + ticks)) "$imu_ticks" >"$work/$variant.imu.per_tick"
    slice $((calib + ticks + imu_ticks)) "$planned_ticks" >"$work/$variant.planned.per_tick"
    slice $((calib + ticks + imu_ticks + planned_ticks)) "$planned_imu_ticks" >"$work/$variant.planned-imu.per_tick"
    slice $((calib + ticks + imu_ticks + planned_ticks + planned_imu_ticks)) "$fuse_runs" >"$work/$variant.fuse.per_step"
    for run in open-loop imu planned planned-imu fuse; do
        per_tick="$work/$variant.per_tick"
        what="Body::tick, $run run"
        unit=tick
        [ "$run" = imu ] && per_tick="$work/$variant.imu.per_tick"
        [ "$run" = planned ] && per_tick="$work/$variant.planned.per_tick" &&
            what="Body::tick, the planner's open-loop run"
        [ "$run" = planned-imu ] && per_tick="$work/$variant.planned-imu.per_tick" &&
            what="Body::tick, the planner's IMU run"
        if [ "$run" = fuse ]; then
            per_tick="$work/$variant.fuse.per_step"
            what="Attitude::fuse, on the IMU run's readings"
            unit=step
        fi
        sort -n -k2,2 "$per_tick" | awk -v cpu="$variant" -v o="$overhead" -v rate="$rate" -v what="$what" -v unit="$unit" '
            { v[NR] = $2; t[NR] = $1; sum += $2 }
            END {
                n = NR; med = (n % 2) ? v[(n + 1) / 2] : (v[n / 2] + v[n / 2 + 1]) / 2
                printf "      instructions per %s (%s, %d %ss, marker overhead %d subtracted):\n", what, cpu, n, unit, o
                at = (unit == "tick") ? sprintf(", t=%.2f s", t[n] / rate) : ""
                printf "      median %d  mean %.0f  max %d (%s %d%s)  min %d (%s %d)\n",
                    med, sum / n, v[n], unit, t[n], at, v[1], unit, t[1]
                if (unit == "tick")
                    printf "      at 600 MHz and 1 instruction/cycle (rough): max %.0f us of the %.0f ms tick\n", v[n] / 600, 1000 / rate
            }'
    done
    worst() { sort -n -k2,2 "$1" | tail -n 1 | cut -d' ' -f2; }
    echo "      a tick with IMU input, worst case (the worst Body::tick of the IMU run + the worst Attitude::fuse): $(($(worst "$work/$variant.imu.per_tick") + $(worst "$work/$variant.fuse.per_step")))"
    echo "      ... under the planner (the default robot's timing): $(($(worst "$work/$variant.planned-imu.per_tick") + $(worst "$work/$variant.fuse.per_step")))"
done
# The control task's stack: the `stack` binary of harness/m7 (built above with the firmware's
# flags) paints the stack, runs the robot application's control step through every path and
# reports the deepest it went (src/bin/stack.rs). The firmware's stack is 16 KiB; the control
# task may preempt the USB task and adds two exception frames, so its own depth must stay under
# half of it.
stack_budget=$((16 * 1024 / 2))
echo "== control task stack on the M7 (cortex-m7, stack painting)"
# Built here whatever QW_M7_CPUS says (cargo does nothing when it is up to date), so the stack
# measured is never an earlier run's.
stack_elf="$(build_m7 cortex-m7 | sed 's#/quadwalk-m7$#/stack#')"
run_qemu "$stack_elf" "$work/stack.txt"
stack_bytes="$(sed -n 's/^stack_bytes=//p' "$work/stack.txt")"
[ -n "$stack_bytes" ] || die "the stack binary printed no stack_bytes"
echo "      worst-case control step: $stack_bytes bytes of the firmware's 16384-byte stack ($((stack_bytes * 100 / 16384)) %); budget $stack_budget"
if [ "$stack_bytes" -gt "$stack_budget" ]; then
    echo "FAIL  the control step's stack ($stack_bytes bytes) is over half the firmware's stack"
    status=1
fi
echo "== done in $((SECONDS - start_s)) s (outputs in $work)"
exit "$status"
