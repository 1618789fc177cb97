//! The board layer: clocks, pins, timers, USB and the panic handler. The application gets
//! everything it drives as one [`Board`].
//!
//! | Teensy pin | function | wiring |
//! | --- | --- | --- |
//! | 19 | LPI2C1 SCL | PCA9685 SCL |
//! | 18 | LPI2C1 SDA | PCA9685 SDA |
//! | 16 | LPI2C3 SCL | IMU (MPU-6050) SCL |
//! | 17 | LPI2C3 SDA | IMU (MPU-6050) SDA |
//! | 2 | GPIO4.04 output | PCA9685 OE (active low: high = all outputs off) |
//! | 13 | GPIO2.03 output | on-board LED: heartbeat |
//! | USB | USB1, CDC-ACM serial | host: `quadwalk-link` frames (requests in; answers, events, telemetry out) |
//!
//! Clocks are teensy4-bsp's policy: 600 MHz core, PERCLK 1 MHz (PIT), LPI2C 8 MHz.

use crate::config;
use core::cell::Cell;
use critical_section::Mutex;
use quadwalk_robot::Instant;
use teensy4_bsp::{
    board,
    hal::{self, gpio::Output, pit::Channel},
    usbd::{BusAdapter, EndpointMemory, EndpointState, Speed},
};
use usb_device::{
    LangID,
    bus::UsbBusAllocator,
    device::{StringDescriptors, UsbDevice, UsbDeviceBuilder, UsbVidPid},
};
use usbd_serial::SerialPort;

/// An I2C bus (LPI2C1 for the PCA9685, LPI2C3 for the IMU).
pub type I2c = board::Lpi2c;

/// USB vendor and product ID (those of teensy4-bsp's USB examples).
const VID_PID: UsbVidPid = UsbVidPid(0x5824, 0x27dd);

/// Memory the USB driver needs for the whole program; give [`init`] one, from RTIC's
/// `init` locals.
pub struct UsbStorage {
    endpoints: EndpointMemory<1024>,
    state: EndpointState,
    bus: Option<UsbBusAllocator<BusAdapter>>,
}

impl UsbStorage {
    /// Empty storage.
    pub const fn new() -> Self {
        UsbStorage {
            endpoints: EndpointMemory::new(),
            state: EndpointState::max_endpoints(),
            bus: None,
        }
    }
}

/// The USB serial device.
pub struct Usb {
    /// The device stack.
    pub device: UsbDevice<'static, BusAdapter>,
    /// The CDC-ACM serial class.
    pub serial: SerialPort<'static, BusAdapter>,
    /// Configured by the host (the first configuration needs [`BusAdapter::configure`]).
    pub configured: bool,
}

/// The control step's timer (PIT channel 2) and the microsecond clock (PIT channels 0 and 1
/// chained into the 64-bit lifetime timer), both on PERCLK (1 MHz).
pub struct ControlTimer {
    pit: hal::pit::Pit,
}

/// What a PIT channel counts down from: `set_load_timer_value(u32::MAX)` loads `u32::MAX − 1`.
const LIFETIME_LOAD: u64 = u32::MAX as u64 - 1;

impl ControlTimer {
    fn start(mut pit: hal::pit::Pit, rate_hz: u32) -> Self {
        for channel in [Channel::Chan0, Channel::Chan1] {
            pit.set_load_timer_value(channel, u32::MAX);
        }
        // Chaining channel 1 to channel 0 cannot fail (only Chan0 has no predecessor).
        let _ = pit.enable_chaining(Channel::Chan1);
        pit.enable(Channel::Chan1);
        pit.enable(Channel::Chan0);
        let ticks = board::PERCLK_FREQUENCY / rate_hz.max(1);
        pit.set_load_timer_value(Channel::Chan2, ticks);
        pit.set_interrupt_enable(Channel::Chan2, true);
        pit.enable(Channel::Chan2);
        ControlTimer { pit }
    }

    /// Clears the control channel's flag; false when the PIT interrupt was not ours.
    pub fn take_tick(&mut self) -> bool {
        let elapsed = self.pit.is_elapsed(Channel::Chan2);
        while self.pit.is_elapsed(Channel::Chan2) {
            self.pit.clear_elapsed(Channel::Chan2);
        }
        elapsed
    }

    /// Microseconds since the timer started.
    pub fn now(&self) -> Instant {
        let value = self.pit.lifetime_value();
        let (high, low) = (value >> 32, value & 0xFFFF_FFFF);
        let periods = LIFETIME_LOAD.saturating_sub(high);
        let ticks = periods
            .saturating_mul(LIFETIME_LOAD + 1)
            .saturating_add(LIFETIME_LOAD.saturating_sub(low));
        // PERCLK is 1 MHz: one tick per microsecond.
        Instant::from_micros(ticks)
    }
}

/// Everything the application drives.
pub struct Board {
    /// LPI2C1 on pins 19 (SCL) / 18 (SDA), at [`config::I2C_SPEED`]: the PCA9685.
    pub i2c: I2c,
    /// LPI2C3 on pins 16 (SCL) / 17 (SDA), at [`config::IMU_I2C_SPEED`]: the IMU.
    pub imu_i2c: I2c,
    /// The PCA9685's OE line on pin 2, driven high (outputs off) already.
    pub oe: Output,
    /// The LED on pin 13, on.
    pub led: board::Led,
    /// The control interrupt (PIT) at [`config::SETTINGS`]' rate, running.
    pub timer: ControlTimer,
    /// USB serial.
    pub usb: Usb,
}

/// A second handle on the OE pin for the panic handler (GPIO writes are atomic set/clear).
static PANIC_OE: Mutex<Cell<Option<Output>>> = Mutex::new(Cell::new(None));

/// Sets up clocks, pins, the I2C buses, the timers and USB.
pub fn init(device: teensy4_bsp::Peripherals, usb_storage: &'static mut UsbStorage) -> Board {
    #[cfg(not(feature = "teensy41"))]
    let resources = board::t40(device);
    #[cfg(feature = "teensy41")]
    let resources = board::t41(device);
    let board::Resources {
        pins,
        pit,
        mut gpio2,
        mut gpio4,
        lpi2c1,
        lpi2c3,
        usb,
        ..
    } = resources;

    // Servo outputs off before anything else: OE high.
    let oe = match gpio4.output(pins.p2) {
        Ok(oe) => oe,
        Err(_) => panic!("pin 2 is GPIO4.04"),
    };
    oe.set();
    let panic_oe = Output::without_pin(&mut gpio4, 4);
    critical_section::with(|cs| PANIC_OE.borrow(cs).set(Some(panic_oe)));

    let led = board::led(&mut gpio2, pins.p13);
    led.set();

    let i2c: I2c = board::lpi2c(lpi2c1, pins.p19, pins.p18, config::I2C_SPEED);
    let imu_i2c: I2c = board::lpi2c(lpi2c3, pins.p16, pins.p17, config::IMU_I2C_SPEED);

    let UsbStorage {
        endpoints,
        state,
        bus,
    } = usb_storage;
    let adapter = BusAdapter::with_speed(usb, endpoints, state, Speed::LowFull);
    adapter.set_interrupts(true);
    let bus: &'static UsbBusAllocator<BusAdapter> = bus.insert(UsbBusAllocator::new(adapter));
    let serial = SerialPort::new(bus);
    let strings = StringDescriptors::new(LangID::EN_US)
        .manufacturer("quadwalk")
        .product("quadwalk robot")
        .serial_number("1");
    // One language is within usb-device's limit, so `strings` cannot fail; be explicit anyway.
    let device = match UsbDeviceBuilder::new(bus, VID_PID).strings(&[strings]) {
        Ok(builder) => builder,
        Err(_) => UsbDeviceBuilder::new(bus, VID_PID),
    }
    .device_class(usbd_serial::USB_CLASS_CDC)
    .build();

    let timer = ControlTimer::start(pit, config::SETTINGS.control_rate_hz);

    Board {
        i2c,
        imu_i2c,
        oe,
        led,
        timer,
        usb: Usb {
            device,
            serial,
            configured: false,
        },
    }
}

/// On a panic: servo outputs off through the OE pin (no I2C: the bus may be mid-transfer),
/// then the LED blinks S.O.S. forever.
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    critical_section::with(|cs| {
        if let Some(oe) = PANIC_OE.borrow(cs).take() {
            oe.set();
        }
    });
    teensy4_panic::sos()
}
