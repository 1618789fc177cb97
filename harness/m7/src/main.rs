//! The quadwalk scenario on an emulated Cortex-M7 (QEMU `mps2-an500`).
//!
//! Runs [`quadwalk_scenario::run_with`] on `Body::new(RobotConfig::SEED)` at the default rate,
//! open loop and then with the scripted IMU, and prints both [`quadwalk_scenario::Summary`]s
//! (the same lines as the host's
//! `cargo run -p quadwalk-scenario --example host_hash`) over semihosting and exits with
//! success; any failure (config rejected, panic, fault) exits with failure.
//!
//! Instruction counting: every tick runs between two marker functions, [`qw_mark_begin`] and
//! [`qw_mark_end`], whose addresses `harness/run.sh` reads from the ELF and hands to the QEMU
//! plugin in `harness/qemu-insn`; the plugin records the instructions executed from each begin
//! to the next end. Before the scenario, [`CALIBRATION_RUNS`] empty begin/end pairs measure the
//! markers' own cost, which run.sh subtracts. After the scenario, the attitude filter
//! (`Attitude::fuse`) runs on the IMU run's readings, each step measured the same way: a
//! robot's tick with an IMU is one of each.
//!
//! With the `trace` feature it also prints one [`quadwalk_scenario::TraceLine`] per tick, as
//! the host's `host_hash --trace` does, to locate the first tick where the two differ.
#![no_std]
#![no_main]
#![deny(unsafe_code)]

use cortex_m::peripheral::SCB;
use cortex_m::peripheral::scb::FpuAccessMode;
use cortex_m_rt::{ExceptionFrame, entry, exception};
use cortex_m_semihosting::{debug, hprintln};
use panic_semihosting as _;
use quadwalk_core::{Attitude, Body, Command, Measurement, RobotConfig, TickOutput};

/// Empty marker pairs run before the scenario, to measure the markers' own instructions.
const CALIBRATION_RUNS: u32 = 16;

/// Start of a measured region. Not inlined: the plugin recognises its address. Its body is an
/// opaque barrier (inline assembly that may touch any memory), so the compiler moves none of
/// the tick's memory accesses across the call; it differs from [`qw_mark_end`]'s so the two are
/// never merged into one function.
#[inline(never)]
fn qw_mark_begin() {
    cortex_m::asm::dmb();
}

/// End of a measured region (see [`qw_mark_begin`]).
#[inline(never)]
fn qw_mark_end() {
    cortex_m::asm::dsb();
}

/// One measured tick: exactly `Body::tick_measured` between the markers.
#[inline(never)]
fn measured_tick(
    body: &mut Body,
    dt: f32,
    command: &Command,
    measurement: Option<&Measurement>,
) -> TickOutput {
    qw_mark_begin();
    let out = body.tick_measured(dt, command, measurement);
    qw_mark_end();
    out
}

/// One measured attitude-filter step: exactly `Attitude::fuse` between the markers.
#[inline(never)]
fn measured_fuse(
    attitude: &mut Attitude,
    gyro_rad_s: [f32; 3],
    accel_m_s2: [f32; 3],
    dt: f32,
) -> Option<Measurement> {
    qw_mark_begin();
    let out = attitude.fuse(gyro_rad_s, accel_m_s2, dt);
    qw_mark_end();
    out
}

/// The attitude filter on the IMU run's readings ([`quadwalk_scenario::imu_reading`]), each
/// step measured: how many.
fn run_fuse(rate: u32) -> u32 {
    let mut attitude = Attitude::new(RobotConfig::SEED.balance.attitude);
    let mut runs = 0;
    for k in 0..quadwalk_scenario::ticks(rate) {
        if let Some((gyro, accel)) = quadwalk_scenario::imu_reading(k, rate) {
            core::hint::black_box(measured_fuse(&mut attitude, gyro, accel, 1.0 / rate as f32));
            runs += 1;
        }
    }
    runs
}

/// One empty measured region.
#[inline(never)]
fn measured_nothing() {
    qw_mark_begin();
    qw_mark_end();
}

#[entry]
fn main() -> ! {
    let fpu = match SCB::fpu_access_mode() {
        FpuAccessMode::Enabled => "enabled",
        FpuAccessMode::Privileged => "privileged",
        FpuAccessMode::Disabled => "disabled",
    };
    hprintln!("# quadwalk-m7: FPU {}", fpu);
    hprintln!("# calibration_runs={}", CALIBRATION_RUNS);
    for _ in 0..CALIBRATION_RUNS {
        measured_nothing();
    }
    let status = match (
        Body::new(RobotConfig::SEED),
        Body::new(RobotConfig::PLANNED),
    ) {
        (Ok(body), Ok(planned)) => {
            let rate = quadwalk_scenario::DEFAULT_RATE_HZ;
            let trace = |k: u64, out: &TickOutput| {
                if cfg!(feature = "trace") {
                    hprintln!("{}", quadwalk_scenario::TraceLine(k, out));
                }
            };
            // The seed's timing open loop (traced) and with the IMU, then the planner's (the
            // default robot's) both ways: the four summaries, in the host's order.
            let untraced = |b: &Body, imu: bool| {
                quadwalk_scenario::run_with(&mut b.clone(), rate, imu, measured_tick, |_, _| {})
            };
            let runs =
                quadwalk_scenario::run_with(&mut body.clone(), rate, false, measured_tick, trace)
                    .and_then(|s| {
                        let i = untraced(&body, true)?;
                        let p = untraced(&planned, false)?;
                        let pi = untraced(&planned, true)?;
                        Ok((s, i, p, pi))
                    });
            match runs {
                Ok((summary, imu, planned, planned_imu)) => {
                    hprintln!("{}", summary);
                    hprintln!("{}", imu);
                    hprintln!("{}", planned);
                    hprintln!("{}", planned_imu);
                    hprintln!("# fuse_runs={}", run_fuse(rate));
                    debug::EXIT_SUCCESS
                }
                Err(e) => {
                    hprintln!("# scenario failed: {}", e);
                    debug::EXIT_FAILURE
                }
            }
        }
        (Err(e), _) | (_, Err(e)) => {
            hprintln!("# config rejected: {:?}", e);
            debug::EXIT_FAILURE
        }
    };
    debug::exit(status);
    loop {
        cortex_m::asm::bkpt();
    }
}

#[exception]
#[allow(unsafe_code)] // cortex-m-rt requires HardFault handlers to be `unsafe fn`.
unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
    hprintln!("# hard fault: {:?}", frame);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::bkpt();
    }
}

#[exception]
#[allow(unsafe_code)] // cortex-m-rt requires the default handler to be `unsafe fn`.
unsafe fn DefaultHandler(irqn: i16) {
    hprintln!("# unexpected exception {}", irqn);
    debug::exit(debug::EXIT_FAILURE);
}
