//! quadwalk firmware for the Teensy 4.0 / 4.1: `quadwalk-robot` on real hardware.
//!
//! - **Pins**: 19 SCL / 18 SDA → PCA9685 (address 0x40) on LPI2C1 at 1 MHz (400 kHz with the
//!   `i2c-400khz` feature); 16 SCL / 17 SDA → IMU (MPU-6050, address 0x68) on its own LPI2C3 at
//!   400 kHz; 2 → PCA9685 OE (high = servo outputs off); 13 → LED heartbeat.
//! - **Rates**: the control step runs on PIT channel 2 at `config::SETTINGS.control_rate_hz`
//!   (100 Hz): feed the received bytes to the robot, one IMU sample (or why there is none)
//!   handed to it, one `Body::tick`, one I2C burst of the 12 pulses. The IMU is set up in
//!   `init` and, while absent, tried again once a second (`Mpu6050::poll`). USB full-speed
//!   CDC-ACM serial carries `quadwalk-link` frames: requests in; answers, events and telemetry
//!   (every control step) out.
//! - **Watchdog**: the RTWDOG resets the chip when a control step stalls for 50 ms
//!   ([`watchdog`]); every I2C transfer is bounded ([`i2c`]); the reset reason goes to the
//!   host (`Event::Boot`, telemetry), and after a watchdog reset the robot waits disarmed.
//! - **Expected behaviour**: the LED lights at power-up, blinks at 2 Hz while the robot boots
//!   (attach → home for 1 s → timed move to the walking position), at 1 Hz once it accepts
//!   commands (`Event::Ready` on the link), at 5 Hz in the safe state after a fault or
//!   `Action::Disarm`. A panic turns the servo outputs off through OE; the hardware watchdog
//!   then resets the chip (within 50 ms, before a whole S.O.S. blink), which boots disarmed.
//!
//! See README.md for wiring, the link and flashing.
#![no_std]
#![no_main]

mod board;
mod config;
mod i2c;
mod serial;
mod watchdog;

#[rtic::app(device = teensy4_bsp, peripherals = true)]
mod app {
    use crate::board::{self, ControlTimer, Usb, UsbStorage};
    use crate::config;
    use crate::i2c::{BoundedI2c, Port};
    use crate::serial::{FrameWriter, RxQueue, TxQueue};
    use crate::watchdog::{self, Watchdog};
    use quadwalk_robot::{Mpu6050, Pca9685Bus, Phase, Robot};
    use teensy4_bsp::{self as bsp, hal::gpio::Output};
    use usb_device::device::UsbDeviceState;

    /// The robot on the PCA9685 bus.
    type AppRobot = Robot<Pca9685Bus<BoundedI2c, Output>>;
    /// The IMU on its own bus.
    type AppImu = Mpu6050<BoundedI2c>;

    #[shared]
    struct Shared {
        /// Bytes from the host.
        rx: RxQueue,
        /// Frames for the host.
        tx: TxQueue,
    }

    #[local]
    struct Local {
        robot: AppRobot,
        imu: AppImu,
        timer: ControlTimer,
        watchdog: Watchdog,
        led: bsp::board::Led,
        usb: Usb,
    }

    #[init(local = [usb_storage: UsbStorage = UsbStorage::new()])]
    fn init(cx: init::Context) -> (Shared, Local) {
        // Why the chip reset, before anything can reset it again.
        let reset = watchdog::take_reset_reason();
        let board = board::init(cx.device, cx.local.usb_storage);
        let bus = Pca9685Bus::new(BoundedI2c::new(board.i2c, Port::Lpi2c1), board.oe);
        let mut imu = Mpu6050::new(
            BoundedI2c::new(board.imu_i2c, Port::Lpi2c3),
            config::IMU_ADDRESS,
        )
        .with_mounting(config::IMU_MOUNTING);
        // Absent or failing, the driver keeps the error: each control step's poll reports it
        // to the robot (open loop) and tries again once a second.
        let _ = imu.init();
        let robot = match Robot::new(bus, config::ROBOT, config::SETTINGS) {
            // After a watchdog reset it waits, disarmed, for the host's Arm.
            Ok(robot) => robot.with_reset_reason(reset),
            // The configuration is a constant checked by the host tests: unreachable in
            // practice, and the panic handler keeps the outputs off.
            Err(_) => panic!("invalid robot configuration"),
        };
        (
            Shared {
                rx: RxQueue::new(),
                tx: TxQueue::new(),
            },
            Local {
                robot,
                imu,
                timer: board.timer,
                // Last: the first control step (10 ms from now) feeds it.
                watchdog: Watchdog::start(),
                led: board.led,
                usb: board.usb,
            },
        )
    }

    #[idle]
    fn idle(_: idle::Context) -> ! {
        loop {
            cortex_m::asm::wfi();
        }
    }

    /// The fixed-rate control step: commands received so far, the IMU's sample, one robot step,
    /// heartbeat.
    #[task(
        binds = PIT,
        priority = 2,
        local = [robot, imu, timer, watchdog, led],
        shared = [rx, tx]
    )]
    fn control(mut cx: control::Context) {
        let control::LocalResources {
            robot,
            imu,
            timer,
            watchdog,
            led,
            ..
        } = cx.local;
        if !timer.take_tick() {
            return;
        }
        let now = timer.now();
        // One sample (or why there is none: not found, a bus error, implausible) for this
        // step; while the IMU is absent the driver tries to set it up once a second. Read
        // before the queues are locked, so the USB task is not held up by the IMU's bus.
        robot.measure(imu.poll(now));
        // Both queues are shared with the USB task only, which runs at a lower priority: the
        // locks cost nothing here, and the received bytes are fed in place.
        (&mut cx.shared.rx, &mut cx.shared.tx).lock(|rx, tx| {
            let mut out = FrameWriter::new(tx);
            let (first, second) = rx.as_slices();
            robot.receive(now, first, &mut out);
            robot.receive(now, second, &mut out);
            rx.clear();
            robot.step(now, &mut out);
        });
        // The step completed: a stalled one never gets here, and the RTWDOG resets the chip.
        watchdog.feed();
        heartbeat(led, robot.phase(), robot.steps(), watchdog.kind());
        rtic::pend(bsp::Interrupt::USB_OTG1);
    }

    /// Blinks the LED with a half period by phase: 500 ms ready, 100 ms safe, 250 ms booting;
    /// 1 s ready when the RTWDOG could not be configured and the slower WDOG1 runs instead.
    fn heartbeat(led: &bsp::board::Led, phase: Phase, steps: u64, watchdog: watchdog::Kind) {
        let half_period_ms: u64 = match (phase, watchdog) {
            (Phase::Ready, watchdog::Kind::Rtwdog) => 500,
            (Phase::Ready, watchdog::Kind::Wdog1) => 1_000,
            (Phase::Fault(_) | Phase::Disarmed, _) => 100,
            _ => 250,
        };
        let ticks = (half_period_ms * u64::from(config::SETTINGS.control_rate_hz) / 1_000).max(1);
        if steps.is_multiple_of(ticks) {
            led.toggle();
        }
    }

    /// USB: poll the device, move received bytes to `rx` (only as many as fit: the host is
    /// held off, nothing is lost) and queued frames from `tx` to the host.
    #[task(binds = USB_OTG1, priority = 1, local = [usb], shared = [rx, tx])]
    fn usb(mut cx: usb::Context) {
        let usb = cx.local.usb;
        if usb.device.poll(&mut [&mut usb.serial]) {
            if usb.device.state() == UsbDeviceState::Configured {
                if !usb.configured {
                    usb.device.bus().configure();
                }
                usb.configured = true;
            } else {
                usb.configured = false;
            }
        }
        if !usb.configured {
            cx.shared.tx.lock(|tx| tx.clear());
            return;
        }
        loop {
            let free = cx.shared.rx.lock(|rx| rx.capacity() - rx.len());
            let mut buf = [0u8; 64];
            let Some(chunk) = buf.get_mut(..free.min(64)) else {
                break;
            };
            if chunk.is_empty() {
                break;
            }
            match usb.serial.read(chunk) {
                Ok(n) if n > 0 => cx.shared.rx.lock(|rx| {
                    for &b in chunk.iter().take(n) {
                        let _ = rx.push_back(b);
                    }
                }),
                _ => break,
            }
        }
        cx.shared.tx.lock(|tx| {
            loop {
                let (front, _) = tx.as_slices();
                if front.is_empty() {
                    break;
                }
                match usb.serial.write(front) {
                    Ok(n) if n > 0 => {
                        for _ in 0..n {
                            tx.pop_front();
                        }
                    }
                    _ => break,
                }
            }
        });
    }
}
