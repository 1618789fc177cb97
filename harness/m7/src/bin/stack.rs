//! The control task's worst-case stack depth, measured by stack painting on the emulated
//! Cortex-M7 (QEMU `mps2-an500`).
//!
//! The firmware's control task (`firmware/src/main.rs`, the PIT interrupt) hands the received
//! bytes to `Robot::receive` and runs `Robot::step`, on a `Pca9685Bus` over I2C, with a
//! transmit queue for the frames. This binary runs that same code, built as the firmware is
//! built (release, LTO, `-C target-cpu=cortex-m7`, as `build_m7 cortex-m7` in `harness/run.sh` builds it), through every path
//! the control task takes: the boot, walking in every gait with telemetry every step (the
//! largest frame), scheduled commands, garbage and cut frames, servo-bus failures (retries,
//! failed steps, the fault state, the outputs-off retry), `Arm`, calibration moves and a body
//! reset, with the IMU's reading handed in before every step as the firmware does (the
//! MPU-6050 driver's `poll` on the same simulated bus, then a scripted sample: levelling, a lost
//! IMU, a fall and the stand-up). Before it starts, the 64 KiB below the stack pointer are painted with a pattern;
//! afterwards the lowest overwritten word gives the deepest the stack went. It prints
//! `stack_bytes=N`, the depth from the entry of the control step (the stack pointer there)
//! to the deepest word written, and `stack_bytes_from_main` (the harness's frames included),
//! and exits over semihosting.
#![no_std]
#![no_main]

use core::ptr;
use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use embedded_hal::i2c::{ErrorKind, ErrorType, I2c, NoAcknowledgeSource, Operation};
use panic_semihosting as _;
use quadwalk_core::{BodyState, Command, Gait, Joint, LegId, Mode, RobotConfig};
use quadwalk_link::{Action, HostMessage, ImuError, ImuSample, MAX_FRAME, Request, encode};
use quadwalk_robot::{
    Instant, Mpu6050, NoOutputEnable, Pca9685Bus, Phase, Robot, Settings, Transmit,
};

/// Bytes painted below the stack pointer.
const PAINTED: u32 = 64 * 1024;
/// The paint.
const PAINT: u32 = 0xC0DE_5AFE;
/// The firmware's transmit queue (`firmware/src/serial.rs`).
const TX_CAPACITY: usize = 8 * 1024;

/// Transactions the [`Bus`] still fails.
static FAIL: AtomicU32 = AtomicU32::new(0);

/// An I2C bus that takes every write, or fails the next [`FAIL`] transactions.
struct Bus;

impl ErrorType for Bus {
    type Error = ErrorKind;
}

impl I2c for Bus {
    fn transaction(&mut self, _: u8, ops: &mut [Operation<'_>]) -> Result<(), ErrorKind> {
        // Touch the bytes, as a driver does.
        let sum = ops.iter().fold(0u32, |s, op| match op {
            Operation::Write(b) => b.iter().fold(s, |s, &x| s.wrapping_add(u32::from(x))),
            Operation::Read(b) => s.wrapping_add(b.len() as u32),
        });
        core::hint::black_box(sum);
        if FAIL.load(Ordering::Relaxed) > 0 {
            FAIL.fetch_sub(1, Ordering::Relaxed);
            return Err(ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address));
        }
        Ok(())
    }
}

/// The IMU's own bus (LPI2C3 on the robot): an MPU-6050 that answers every transfer, its
/// WHO_AM_I with the part's identity and every other read with a plausible word, so the
/// driver sets it up and reads bursts as on the robot.
struct ImuBus;

impl ErrorType for ImuBus {
    type Error = ErrorKind;
}

impl I2c for ImuBus {
    fn transaction(&mut self, _: u8, ops: &mut [Operation<'_>]) -> Result<(), ErrorKind> {
        let mut register = 0u8;
        for op in ops {
            match op {
                Operation::Write(b) => register = b.first().copied().unwrap_or(0),
                Operation::Read(b) => {
                    for (i, byte) in b.iter_mut().enumerate() {
                        *byte = match register {
                            quadwalk_robot::imu::reg::WHO_AM_I => 0x68,
                            _ => (i as u8).wrapping_mul(29).wrapping_add(register),
                        };
                    }
                }
            }
        }
        Ok(())
    }
}

/// The firmware's transmit queue: whole frames while they fit, emptied every step.
struct Tx {
    buf: [u8; TX_CAPACITY],
    len: usize,
}

impl Transmit for Tx {
    fn send(&mut self, frame: &[u8]) -> bool {
        match self.buf.get_mut(self.len..self.len + frame.len()) {
            Some(slot) => {
                slot.copy_from_slice(frame);
                self.len += frame.len();
                true
            }
            None => false,
        }
    }
}

type AppRobot = Robot<Pca9685Bus<Bus, NoOutputEnable>>;

/// The stack pointer at the entry of [`control`] (the deepest of its calls; they all enter
/// at the same depth).
static CONTROL_SP: AtomicU32 = AtomicU32::new(u32::MAX);

/// One control step as the firmware's control task runs it: the IMU's poll (its result
/// replaced by the script's `reading`: [`ImuBus`]'s words are no motion), the received bytes,
/// the step.
#[inline(never)]
fn control(
    robot: &mut AppRobot,
    imu: &mut Mpu6050<ImuBus>,
    reading: Result<ImuSample, ImuError>,
    (rx, tx): (&[u8], &mut Tx),
    now: Instant,
) {
    CONTROL_SP.fetch_min(cortex_m::register::msp::read(), Ordering::Relaxed);
    core::hint::black_box(imu.poll(now)).ok();
    robot.measure(reading);
    tx.len = 0;
    robot.receive(now, rx, tx);
    robot.step(now, tx);
    core::hint::black_box(tx.len);
}

/// The IMU on a body rolled by `roll` rad, rolling at `rate` rad/s (`None`: no answer).
fn reading(imu: Option<(f32, f32)>) -> Result<ImuSample, ImuError> {
    let (roll, rate) = imu.ok_or(ImuError::NotFound)?;
    let g = 9.806_65;
    Ok(ImuSample {
        gyro_rad_s: [rate, -0.01, 0.0],
        accel_m_s2: [0.0, g * libm::sinf(roll), g * libm::cosf(roll)],
    })
}

/// The host's side: frames for the next step.
struct Host {
    rx: [u8; 4 * MAX_FRAME],
    len: usize,
    seq: u32,
}

impl Host {
    fn send(&mut self, request: Request) {
        self.seq += 1;
        let message = HostMessage {
            seq: self.seq,
            request,
        };
        let mut frame = [0u8; MAX_FRAME];
        if let Ok(f) = encode(&message, &mut frame)
            && let Some(slot) = self.rx.get_mut(self.len..self.len + f.len())
        {
            slot.copy_from_slice(f);
            self.len += f.len();
        }
    }
    fn garbage(&mut self, n: usize) {
        for i in 0..n {
            if let Some(b) = self.rx.get_mut(self.len) {
                *b = (i as u8).wrapping_mul(37).wrapping_add(1);
                self.len += 1;
            }
        }
    }
}

#[inline(never)]
/// Every path of the control task; the steps run, and whether the scripted fall was one and
/// the body stood up again after it.
fn workload(robot: &mut AppRobot, tx: &mut Tx, host: &mut Host) -> (u64, bool) {
    let mut t_us = 0u64;
    let mut imu = Mpu6050::new(ImuBus, quadwalk_robot::imu::ADDRESS_AD0_LOW);
    // The IMU's roll and roll rate for the steps that follow (`None`: it does not answer).
    let mut roll: Option<(f32, f32)> = Some((0.05, 0.0));
    let mut step =
        |robot: &mut AppRobot, host: &mut Host, n: u32, set: Option<Option<(f32, f32)>>| {
            if let Some(r) = set {
                roll = r;
            }
            for _ in 0..n {
                t_us += 10_000;
                let rx = host.rx.get(..host.len).unwrap_or(&[]);
                let now = Instant::from_micros(t_us);
                control(robot, &mut imu, reading(roll), (rx, tx), now);
                host.len = 0;
                host.send(Request::Ping { host_time_us: t_us });
            }
        };
    step(robot, host, 250, None);
    for gait in Gait::NAMED {
        host.send(Request::Command {
            command: Command {
                gait,
                ..Command::walk(0.9, 0.4)
            },
            at_step: None,
        });
        step(robot, host, 150, None);
    }
    let next = robot.steps() + 5;
    for k in 0..16 {
        host.send(Request::Command {
            command: Command::walk(0.1 * (k % 10) as f32, -0.3),
            at_step: Some(next + k),
        });
    }
    host.garbage(700);
    step(robot, host, 40, None);
    // The IMU stops answering (lost: open loop), then comes back.
    step(robot, host, 10, Some(None));
    step(robot, host, 10, Some(Some((0.05, 0.0))));
    // Bus failures: retries, failed steps, the fault state, outputs off pending.
    FAIL.store(2, Ordering::Relaxed);
    step(robot, host, 2, None);
    FAIL.store(40, Ordering::Relaxed);
    step(robot, host, 10, None);
    step(robot, host, 10, None);
    host.send(Request::Action(Action::Arm));
    step(robot, host, 250, None);
    // Walking, a fall (the crouch), upright and standing up again.
    host.send(Request::Command {
        command: Command::walk(0.9, 0.0),
        at_step: None,
    });
    step(robot, host, 50, None);
    step(robot, host, 40, Some(Some((1.0, 2.0))));
    let fell = robot.last_tick().state == BodyState::Fallen;
    host.send(Request::Command {
        command: Command::STAND,
        at_step: None,
    });
    // Righted (the gyroscope sees it), then still.
    step(robot, host, 45, Some(Some((0.0, -2.0))));
    step(robot, host, 250, Some(Some((0.0, 0.0))));
    let stood_up = robot.last_tick().state == BodyState::Standing;
    // Calibration, then Arm again.
    host.send(Request::Command {
        command: Command {
            mode: Mode::Stand,
            ..Command::STAND
        },
        at_step: None,
    });
    step(robot, host, 150, None);
    host.send(Request::ServoMove {
        leg: LegId::RightFront,
        joint: Joint::Femur,
        servo_deg: 120.0,
    });
    step(robot, host, 20, None);
    host.send(Request::Action(Action::Arm));
    step(robot, host, 250, None);
    host.send(Request::Action(Action::ResetBody));
    step(robot, host, 20, None);
    host.send(Request::Action(Action::Disarm));
    step(robot, host, 5, None);
    (robot.steps(), fell && stood_up)
}

#[entry]
fn main() -> ! {
    let robot = match Robot::new(
        Pca9685Bus::new(Bus, NoOutputEnable),
        RobotConfig::SEED,
        Settings::DEFAULT,
    ) {
        Ok(r) => cortex_m::singleton!(: AppRobot = r),
        Err(_) => None,
    };
    let tx = cortex_m::singleton!(: Tx = Tx { buf: [0; TX_CAPACITY], len: 0 });
    let host = cortex_m::singleton!(: Host = Host { rx: [0; 4 * MAX_FRAME], len: 0, seq: 0 });
    let (Some(robot), Some(tx), Some(host)) = (robot, tx, host) else {
        hprintln!("# setup failed");
        debug::exit(debug::EXIT_FAILURE);
        loop {
            cortex_m::asm::bkpt();
        }
    };
    let base = cortex_m::register::msp::read();
    let bottom = base - PAINTED;
    // Painting runs here, below main's frame, with no call in between (the loop's stores are
    // inlined; no interrupt is enabled).
    let mut addr = bottom;
    while addr < base - 16 {
        #[allow(unsafe_code)]
        // SAFETY: unused stack below the current stack pointer, inside the 4 MiB RAM.
        unsafe {
            ptr::write_volatile(addr as *mut u32, PAINT)
        };
        addr += 4;
    }
    let (steps, fall_path) = workload(robot, tx, host);
    let mut lowest = base;
    let mut addr = bottom;
    while addr < base {
        #[allow(unsafe_code)]
        // SAFETY: the painted region, read back.
        let word = unsafe { ptr::read_volatile(addr as *const u32) };
        if word != PAINT {
            lowest = addr;
            break;
        }
        addr += 4;
    }
    let entry = CONTROL_SP.load(Ordering::Relaxed);
    let ok = robot.phase() == Phase::Disarmed && fall_path && lowest > bottom && entry < base;
    hprintln!("fall_and_stand_up={}", fall_path);
    hprintln!("steps={}", steps);
    hprintln!("faults={}", robot.faults());
    // From the control function's entry down to the deepest word written (its callers'
    // frames, the workload's, are not the task's).
    hprintln!("stack_bytes={}", entry.saturating_sub(lowest));
    hprintln!("stack_bytes_from_main={}", base - lowest);
    hprintln!("painted_bytes={}", PAINTED);
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::bkpt();
    }
}
