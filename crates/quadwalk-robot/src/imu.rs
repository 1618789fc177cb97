//! The MPU-6050 IMU (and the MPU-6500/9250 family, register-compatible for this use) on
//! embedded-hal 1.0 [`I2c`]: one [`ImuSample`] per control step, in SI units on the body's axes.
//!
//! # Registers
//! [`Mpu6050::init`] talks to the 7-bit address given at construction ([`ADDRESS_AD0_LOW`],
//! 0x68, or [`ADDRESS_AD0_HIGH`], 0x69):
//!
//! | step | bytes after the address | meaning |
//! | --- | --- | --- |
//! | identity | `75`, read 1 | WHO_AM_I: `68` MPU-6050/6000, `70` MPU-6500, `71` MPU-9250, `73` MPU-9255 ([`Part`]); anything else is [`ImuError::NotFound`] |
//! | wake | `6B 01` | PWR_MGMT_1: out of sleep, clock from the PLL on the X gyro (steadier than the internal oscillator) |
//! | rate | `19 00` | SMPLRT_DIV: sample rate = 1 kHz / (1 + 0): the registers hold a sample under 1 ms old |
//! | filter | `1A 03` | CONFIG: digital low-pass filter 3 (accelerometer 44 Hz, gyro 42 Hz; 4.9 ms delay), below the 50 Hz Nyquist rate of the 100 Hz control step |
//! | gyro | `1B 08` | GYRO_CONFIG: ±500 °/s (65.5 LSB per °/s) |
//! | accelerometer | `1C 08` | ACCEL_CONFIG: ±4 g (8192 LSB per g) |
//! | (6500 family) | `1D 03` | ACCEL_CONFIG2: the accelerometer's own low-pass filter, 45 Hz (the 6500 family does not take it from CONFIG) |
//! | check | `19`, read 4 | SMPLRT_DIV … ACCEL_CONFIG read back: a part that did not take the settings would be read at the wrong scale, so it is [`ImuError::NotFound`] |
//!
//! [`Mpu6050::read`] is one burst of 14 bytes from ACCEL_XOUT_H (0x3B): accelerometer x, y, z,
//! temperature, gyro x, y, z, each a big-endian `i16`. The temperature is not used.
//!
//! # Units and axes
//! Accelerometer words are turned into m/s² (`word / 8192 · g`, g = [`STANDARD_GRAVITY`]), gyro
//! words into rad/s (`word / 65.5 · π / 180`), then mapped from the chip's axes onto the
//! body's (REP-103: x forward, y left, z up) by a [`Mounting`]. The accelerometer measures
//! specific force: at rest and level it reads `[0, 0, +g]` on the body's axes.
//!
//! # Errors
//! - At [`init`](Mpu6050::init): no acknowledge (nothing at the address), a WHO_AM_I that is not
//!   a [`Part`], or settings that do not read back are [`ImuError::NotFound`]; any other bus
//!   failure is [`ImuError::Bus`] with its class ([`ClassifyError`]).
//! - At [`read`](Mpu6050::read): every bus failure, no acknowledge included, is
//!   [`ImuError::Bus`]. A burst that cannot be a real reading is [`ImuError::Implausible`]
//!   ([`plausible`]): all six motion words zero (a part asleep or just reset, or SDA held low:
//!   a real accelerometer always sees gravity or noise), all fourteen bytes `FF` (a released
//!   line read as ones), or all six motion words at full scale (`i16::MIN` or `i16::MAX`)
//!   at once.
//!
//! [`Mpu6050::poll`] is the firmware's policy on top: one call per control step, the part
//! set up again once a second while it is not (a late-plugged IMU, one that browned out).
//!
//! # Why not the `mpu6050-dmp` crate
//! `mpu6050-dmp` 0.6.1 (embedded-hal 1.0, `no_std`) resolves and could do the raw read
//! (`Mpu6050::new` + `motion6`), but it never checks WHO_AM_I (its `WrongDevice` error is never
//! returned, so an absent or foreign part cannot be told from a present one), its `new` wakes
//! the chip with a read-modify-write of PWR_MGMT_1 and hands the bus back only inside an
//! error, so setting the part up again means rebuilding the driver, and it has an `unwrap` on a
//! bus read in its calibration code. What the robot needs is the eight register transfers
//! above; writing them here keeps the driver panic-free and the tests exact.

use crate::bus::ClassifyError;
use crate::time::Instant;
use embedded_hal::i2c::I2c;
use quadwalk_link::{BusError, ImuError, ImuSample};

/// The address with the AD0 pin low (the breakout boards' default).
pub const ADDRESS_AD0_LOW: u8 = 0x68;
/// The address with the AD0 pin high.
pub const ADDRESS_AD0_HIGH: u8 = 0x69;

/// Standard gravity, m/s² (the unit the accelerometer's full scale is given in).
pub const STANDARD_GRAVITY: f32 = 9.806_65;
/// Accelerometer sensitivity at ±4 g, LSB per g.
pub const ACCEL_LSB_PER_G: f32 = 8192.0;
/// Gyro sensitivity at ±500 °/s, LSB per °/s.
pub const GYRO_LSB_PER_DEG_S: f32 = 65.5;

/// How long [`Mpu6050::poll`] waits between two tries to set the part up, microseconds.
pub const RETRY_US: u64 = 1_000_000;
/// How long reads must fail without a break before [`Mpu6050::poll`] sets the part up again,
/// microseconds (a part that lost power comes back asleep and unconfigured).
pub const REINIT_AFTER_US: u64 = 1_000_000;

/// Register addresses and the values written (register map rev. 4.2).
pub mod reg {
    /// Sample-rate divider.
    pub const SMPLRT_DIV: u8 = 0x19;
    /// Configuration: the digital low-pass filter.
    pub const CONFIG: u8 = 0x1A;
    /// Gyro full scale.
    pub const GYRO_CONFIG: u8 = 0x1B;
    /// Accelerometer full scale.
    pub const ACCEL_CONFIG: u8 = 0x1C;
    /// MPU-6500 family only: the accelerometer's low-pass filter.
    pub const ACCEL_CONFIG2: u8 = 0x1D;
    /// The first of the 14 data registers (accelerometer, temperature, gyro).
    pub const ACCEL_XOUT_H: u8 = 0x3B;
    /// Power management 1: sleep, clock source.
    pub const PWR_MGMT_1: u8 = 0x6B;
    /// The part's identity.
    pub const WHO_AM_I: u8 = 0x75;

    /// PWR_MGMT_1: awake (SLEEP = 0), clock from the PLL with the X gyro as reference.
    pub const PWR_MGMT_1_PLL_X: u8 = 0x01;
    /// SMPLRT_DIV: 1 kHz sample rate with the low-pass filter on.
    pub const SMPLRT_DIV_1KHZ: u8 = 0x00;
    /// CONFIG: DLPF_CFG 3, accelerometer 44 Hz, gyro 42 Hz.
    pub const CONFIG_DLPF_44HZ: u8 = 0x03;
    /// GYRO_CONFIG: FS_SEL 1, ±500 °/s.
    pub const GYRO_FS_500DPS: u8 = 0x08;
    /// ACCEL_CONFIG: AFS_SEL 1, ±4 g.
    pub const ACCEL_FS_4G: u8 = 0x08;
    /// ACCEL_CONFIG2 (MPU-6500 family): A_DLPF_CFG 3, 45 Hz.
    pub const ACCEL_CONFIG2_DLPF_45HZ: u8 = 0x03;
}

/// The settings block SMPLRT_DIV … ACCEL_CONFIG as written and read back.
const SETTINGS: [u8; 4] = [
    reg::SMPLRT_DIV_1KHZ,
    reg::CONFIG_DLPF_44HZ,
    reg::GYRO_FS_500DPS,
    reg::ACCEL_FS_4G,
];

/// The parts [`Mpu6050::init`] accepts, by their WHO_AM_I value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// MPU-6050 or MPU-6000 (WHO_AM_I 0x68).
    Mpu6050,
    /// MPU-6500 (0x70).
    Mpu6500,
    /// MPU-9250 (0x71); its magnetometer is not used.
    Mpu9250,
    /// MPU-9255 (0x73); its magnetometer is not used.
    Mpu9255,
}

impl Part {
    /// The part a WHO_AM_I value names, if it is one of these.
    pub const fn from_who_am_i(value: u8) -> Option<Part> {
        match value {
            0x68 => Some(Part::Mpu6050),
            0x70 => Some(Part::Mpu6500),
            0x71 => Some(Part::Mpu9250),
            0x73 => Some(Part::Mpu9255),
            _ => None,
        }
    }

    /// Whether the part is of the MPU-6500 family (its accelerometer filter is ACCEL_CONFIG2).
    pub const fn is_6500_family(self) -> bool {
        !matches!(self, Part::Mpu6050)
    }
}

/// One of the chip's axes, with a sign: which way along the chip's axes a body axis points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChipAxis {
    /// The chip's +X.
    PlusX,
    /// The chip's −X.
    MinusX,
    /// The chip's +Y.
    PlusY,
    /// The chip's −Y.
    MinusY,
    /// The chip's +Z.
    PlusZ,
    /// The chip's −Z.
    MinusZ,
}

impl ChipAxis {
    /// The unit vector in chip coordinates.
    const fn unit(self) -> [i8; 3] {
        match self {
            ChipAxis::PlusX => [1, 0, 0],
            ChipAxis::MinusX => [-1, 0, 0],
            ChipAxis::PlusY => [0, 1, 0],
            ChipAxis::MinusY => [0, -1, 0],
            ChipAxis::PlusZ => [0, 0, 1],
            ChipAxis::MinusZ => [0, 0, -1],
        }
    }

    /// The component of a chip-axes vector along this axis.
    fn pick(self, [x, y, z]: [f32; 3]) -> f32 {
        match self {
            ChipAxis::PlusX => x,
            ChipAxis::MinusX => -x,
            ChipAxis::PlusY => y,
            ChipAxis::MinusY => -y,
            ChipAxis::PlusZ => z,
            ChipAxis::MinusZ => -z,
        }
    }
}

/// Why [`Mounting::new`] refused an axis map.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MountingError {
    /// Two body axes were given the same chip axis.
    RepeatedAxis,
    /// The axes are a mirror image, not a rotation (one sign is wrong): no way to mount a chip.
    LeftHanded,
}

impl core::fmt::Display for MountingError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            MountingError::RepeatedAxis => f.write_str("two body axes on the same chip axis"),
            MountingError::LeftHanded => {
                f.write_str("the axis map is a mirror image: one sign is wrong")
            }
        }
    }
}

/// How the IMU is mounted: for each body axis (x forward, y left, z up), the chip axis that
/// points along it, with its sign. Always a rotation (checked by [`Mounting::new`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mounting {
    body: [ChipAxis; 3],
}

impl Mounting {
    /// The chip's axes are the body's: the board flat, component side up, its X arrow forward
    /// and Y arrow to the left.
    pub const IDENTITY: Mounting = Mounting {
        body: [ChipAxis::PlusX, ChipAxis::PlusY, ChipAxis::PlusZ],
    };

    /// The board flat, component side up, turned half a turn: its X arrow backward, Y arrow
    /// to the right.
    pub const YAW_180: Mounting = Mounting {
        body: [ChipAxis::MinusX, ChipAxis::MinusY, ChipAxis::PlusZ],
    };

    /// The board flat, component side up, its X arrow to the right and Y arrow forward.
    pub const YAW_MINUS_90: Mounting = Mounting {
        body: [ChipAxis::PlusY, ChipAxis::MinusX, ChipAxis::PlusZ],
    };

    /// The board flat, component side up, its X arrow to the left and Y arrow backward.
    pub const YAW_90: Mounting = Mounting {
        body: [ChipAxis::MinusY, ChipAxis::PlusX, ChipAxis::PlusZ],
    };

    /// The board upside down (component side down), its X arrow forward, Y arrow to the right.
    pub const UPSIDE_DOWN: Mounting = Mounting {
        body: [ChipAxis::PlusX, ChipAxis::MinusY, ChipAxis::MinusZ],
    };

    /// The mounting where the body's x (forward), y (left) and z (up) point along the chip axes
    /// `x`, `y`, `z`. Read them off the board: the arrow printed as "X" pointing to the robot's
    /// left makes body y [`ChipAxis::PlusX`]; an X arrow pointing backward makes body x
    /// [`ChipAxis::MinusX`]. Refused unless the three are different chip axes forming a
    /// rotation (`x × y = z`).
    ///
    /// ```
    /// use quadwalk_robot::imu::{ChipAxis, Mounting};
    /// // Chip Y forward, chip X to the right, chip Z up.
    /// const M: Mounting = match Mounting::new(ChipAxis::PlusY, ChipAxis::MinusX, ChipAxis::PlusZ) {
    ///     Ok(m) => m,
    ///     Err(_) => panic!("not a rotation"),
    /// };
    /// assert_eq!(M, Mounting::YAW_MINUS_90);
    /// assert_eq!(M.apply([1.0, 2.0, 3.0]), [2.0, -1.0, 3.0]);
    /// ```
    pub const fn new(x: ChipAxis, y: ChipAxis, z: ChipAxis) -> Result<Mounting, MountingError> {
        let (a, b, c) = (x.unit(), y.unit(), z.unit());
        // x × y in chip coordinates; the components are products of 0 and ±1.
        let cross = [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ];
        if cross[0] == c[0] && cross[1] == c[1] && cross[2] == c[2] {
            Ok(Mounting { body: [x, y, z] })
        } else if cross[0] == -c[0] && cross[1] == -c[1] && cross[2] == -c[2] {
            // x and y are different axes (their cross product is a unit vector) and z is the
            // third one, with the wrong sign.
            Err(MountingError::LeftHanded)
        } else {
            Err(MountingError::RepeatedAxis)
        }
    }

    /// The chip axes the body's x, y and z point along.
    pub const fn axes(self) -> [ChipAxis; 3] {
        self.body
    }

    /// A vector on the chip's axes, on the body's.
    pub fn apply(self, chip: [f32; 3]) -> [f32; 3] {
        let [x, y, z] = self.body;
        [x.pick(chip), y.pick(chip), z.pick(chip)]
    }
}

impl Default for Mounting {
    fn default() -> Self {
        Mounting::IDENTITY
    }
}

/// The words of one 14-byte burst, in the chip's axes and its units (LSB).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RawReading {
    /// Accelerometer x, y, z.
    pub accel: [i16; 3],
    /// The die temperature.
    pub temperature: i16,
    /// Gyro x, y, z.
    pub gyro: [i16; 3],
}

impl RawReading {
    /// The words of a burst from ACCEL_XOUT_H, big-endian.
    pub fn from_burst(b: &[u8; 14]) -> RawReading {
        let mut words = [0i16; 7];
        for (word, pair) in words.iter_mut().zip(b.chunks_exact(2)) {
            if let [high, low] = *pair {
                *word = i16::from_be_bytes([high, low]);
            }
        }
        let [ax, ay, az, temperature, gx, gy, gz] = words;
        RawReading {
            accel: [ax, ay, az],
            temperature,
            gyro: [gx, gy, gz],
        }
    }

    /// The reading in SI units on the body's axes.
    pub fn to_sample(self, mounting: Mounting) -> ImuSample {
        let accel = self
            .accel
            .map(|w| f32::from(w) / ACCEL_LSB_PER_G * STANDARD_GRAVITY);
        let gyro = self
            .gyro
            .map(|w| (f32::from(w) / GYRO_LSB_PER_DEG_S).to_radians());
        ImuSample {
            gyro_rad_s: mounting.apply(gyro),
            accel_m_s2: mounting.apply(accel),
        }
    }
}

/// Whether a burst can be a real reading (see the module docs): not all six motion words
/// zero, not all fourteen bytes `FF`, not all six motion words at full scale.
pub fn plausible(burst: &[u8; 14]) -> bool {
    let raw = RawReading::from_burst(burst);
    let mut motion = raw.accel.iter().chain(raw.gyro.iter());
    let all_zero = motion.clone().all(|w| *w == 0);
    let all_full_scale = motion.all(|w| *w == i16::MAX || *w == i16::MIN);
    let all_ones = burst.iter().all(|b| *b == 0xFF);
    !(all_zero || all_full_scale || all_ones)
}

/// Where [`Mpu6050::poll`] stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Link {
    /// Not set up: [`Mpu6050::init`] is tried at `next_try` (at the next poll when `None`);
    /// until then each poll reports `error`, the last try's.
    Down {
        next_try: Option<Instant>,
        error: ImuError,
    },
    /// Set up; `failing_since`: the first of an unbroken run of failed reads.
    Up { failing_since: Option<Instant> },
}

/// An MPU-6050 (or MPU-6500/9250) on an I2C bus; see the module docs.
#[derive(Debug)]
pub struct Mpu6050<I> {
    i2c: I,
    address: u8,
    mounting: Mounting,
    part: Option<Part>,
    who_am_i: Option<u8>,
    link: Link,
}

impl<I: I2c> Mpu6050<I>
where
    I::Error: ClassifyError,
{
    /// The part at a 7-bit `address` ([`ADDRESS_AD0_LOW`] or [`ADDRESS_AD0_HIGH`]), mounted
    /// [`Mounting::IDENTITY`]; nothing is sent until [`init`](Self::init).
    pub fn new(i2c: I, address: u8) -> Self {
        Mpu6050 {
            i2c,
            address,
            mounting: Mounting::IDENTITY,
            part: None,
            who_am_i: None,
            link: Link::Down {
                next_try: None,
                error: ImuError::NotFound,
            },
        }
    }

    /// The same driver with the part mounted `mounting`.
    pub fn with_mounting(mut self, mounting: Mounting) -> Self {
        self.mounting = mounting;
        self
    }

    /// How the part is mounted.
    pub fn mounting(&self) -> Mounting {
        self.mounting
    }

    /// The part the last successful [`init`](Self::init) found (`None` before, or after a
    /// failed one).
    pub fn part(&self) -> Option<Part> {
        self.part
    }

    /// The WHO_AM_I value the last [`init`](Self::init) read, accepted or not (`None` when it
    /// read none): what to look at when an IMU that is there is reported not found.
    pub fn who_am_i(&self) -> Option<u8> {
        self.who_am_i
    }

    /// Whether the part is set up ([`init`](Self::init) succeeded and [`poll`](Self::poll) has
    /// not given up on it since).
    pub fn is_up(&self) -> bool {
        matches!(self.link, Link::Up { .. })
    }

    /// The I2C bus back.
    pub fn release(self) -> I {
        self.i2c
    }

    /// Checks the part's identity and sets it up (see the module docs for the registers):
    /// [`ImuError::NotFound`] when nothing acknowledges, the identity is not a [`Part`] or the
    /// settings do not read back; [`ImuError::Bus`] for other bus failures.
    pub fn init(&mut self) -> Result<(), ImuError> {
        self.part = None;
        self.who_am_i = None;
        let result = self.configure();
        self.link = match result {
            Ok(()) => Link::Up {
                failing_since: None,
            },
            Err(error) => Link::Down {
                next_try: None,
                error,
            },
        };
        result
    }

    fn configure(&mut self) -> Result<(), ImuError> {
        let at_init = |e: I::Error| match e.bus_error() {
            BusError::Nack => ImuError::NotFound,
            other => ImuError::Bus(other),
        };
        let mut who = [0u8; 1];
        self.i2c
            .write_read(self.address, &[reg::WHO_AM_I], &mut who)
            .map_err(at_init)?;
        let [who] = who;
        self.who_am_i = Some(who);
        let part = Part::from_who_am_i(who).ok_or(ImuError::NotFound)?;
        let [div, config, gyro, accel] = SETTINGS;
        let writes: [(u8, u8); 6] = [
            (reg::PWR_MGMT_1, reg::PWR_MGMT_1_PLL_X),
            (reg::SMPLRT_DIV, div),
            (reg::CONFIG, config),
            (reg::GYRO_CONFIG, gyro),
            (reg::ACCEL_CONFIG, accel),
            (reg::ACCEL_CONFIG2, reg::ACCEL_CONFIG2_DLPF_45HZ),
        ];
        let count = if part.is_6500_family() { 6 } else { 5 };
        for (register, value) in writes.iter().take(count) {
            self.i2c
                .write(self.address, &[*register, *value])
                .map_err(at_init)?;
        }
        let mut back = [0u8; 4];
        self.i2c
            .write_read(self.address, &[reg::SMPLRT_DIV], &mut back)
            .map_err(at_init)?;
        if back != SETTINGS {
            return Err(ImuError::NotFound);
        }
        self.part = Some(part);
        Ok(())
    }

    /// The 14 data registers in one burst, unconverted.
    pub fn read_raw(&mut self) -> Result<[u8; 14], ImuError> {
        let mut burst = [0u8; 14];
        self.i2c
            .write_read(self.address, &[reg::ACCEL_XOUT_H], &mut burst)
            .map_err(|e| ImuError::Bus(e.bus_error()))?;
        Ok(burst)
    }

    /// One sample in SI units on the body's axes: [`ImuError::Bus`] when the transfer fails
    /// (no acknowledge included), [`ImuError::Implausible`] when the burst cannot be a real
    /// reading ([`plausible`]). Reads whether or not [`init`](Self::init) succeeded.
    pub fn read(&mut self) -> Result<ImuSample, ImuError> {
        let burst = self.read_raw()?;
        if !plausible(&burst) {
            return Err(ImuError::Implausible);
        }
        Ok(RawReading::from_burst(&burst).to_sample(self.mounting))
    }

    /// One control step's sample, the part set up when it is not; `now` is the step's time.
    ///
    /// - Not set up (never, or given up on): [`init`](Self::init) is tried at the first poll
    ///   and then every [`RETRY_US`]; a poll that does not try reports the last try's error
    ///   ([`ImuError::NotFound`] when nothing answered). The poll whose try succeeds reads
    ///   nothing (the part has just woken, its first sample is not ready) and still reports
    ///   [`ImuError::NotFound`]; the next one reads.
    /// - Set up: one [`read`](Self::read). After [`REINIT_AFTER_US`] of reads failing without
    ///   a break the part counts as not set up (a part that lost power has forgotten its
    ///   settings) and the next poll tries [`init`](Self::init).
    ///
    /// At most one [`init`](Self::init) or one [`read`](Self::read) per call, so a poll's bus
    /// time is bounded by the longer of the two.
    pub fn poll(&mut self, now: Instant) -> Result<ImuSample, ImuError> {
        match self.link {
            Link::Down { next_try, error } => {
                if next_try.is_some_and(|t| now < t) {
                    return Err(error);
                }
                match self.init() {
                    Ok(()) => Err(ImuError::NotFound),
                    Err(error) => {
                        self.link = Link::Down {
                            next_try: Some(now.plus_micros(RETRY_US)),
                            error,
                        };
                        Err(error)
                    }
                }
            }
            Link::Up { failing_since } => match self.read() {
                Ok(sample) => {
                    self.link = Link::Up {
                        failing_since: None,
                    };
                    Ok(sample)
                }
                Err(error) => {
                    let since = failing_since.unwrap_or(now);
                    self.link = if now.micros_since(since) >= REINIT_AFTER_US {
                        self.part = None;
                        Link::Down {
                            next_try: None,
                            error,
                        }
                    } else {
                        Link::Up {
                            failing_since: Some(since),
                        }
                    };
                    Err(error)
                }
            },
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use embedded_hal::i2c::{ErrorKind, NoAcknowledgeSource};
    use embedded_hal_mock::eh1::i2c::{Mock as I2cMock, Transaction as T};
    use std::vec;
    use std::vec::Vec;

    const A: u8 = ADDRESS_AD0_LOW;
    const NACK: ErrorKind = ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address);

    /// The transactions of a successful init of a part answering `who`.
    fn init_transactions(address: u8, who: u8) -> Vec<T> {
        let mut t = vec![
            T::write_read(address, vec![0x75], vec![who]),
            T::write(address, vec![0x6B, 0x01]),
            T::write(address, vec![0x19, 0x00]),
            T::write(address, vec![0x1A, 0x03]),
            T::write(address, vec![0x1B, 0x08]),
            T::write(address, vec![0x1C, 0x08]),
        ];
        if who != 0x68 {
            t.push(T::write(address, vec![0x1D, 0x03]));
        }
        t.push(T::write_read(
            address,
            vec![0x19],
            vec![0x00, 0x03, 0x08, 0x08],
        ));
        t
    }

    /// A burst of the given words (accel xyz, temperature, gyro xyz), big-endian.
    fn burst_of(words: [i16; 7]) -> Vec<u8> {
        words.iter().flat_map(|w| w.to_be_bytes()).collect()
    }

    fn read_of(address: u8, words: [i16; 7]) -> T {
        T::write_read(address, vec![0x3B], burst_of(words))
    }

    fn close(a: [f32; 3], b: [f32; 3]) -> bool {
        a.iter().zip(b.iter()).all(|(x, y)| (x - y).abs() < 1e-5)
    }

    #[test]
    fn init_checks_the_identity_then_writes_the_settings_in_order() {
        let mut i2c = I2cMock::new(&init_transactions(A, 0x68));
        let mut imu = Mpu6050::new(i2c.clone(), A);
        assert_eq!(imu.init(), Ok(()));
        assert_eq!(imu.part(), Some(Part::Mpu6050));
        assert_eq!(imu.who_am_i(), Some(0x68));
        assert!(imu.is_up());
        i2c.done();
    }

    #[test]
    fn the_6500_family_also_gets_its_accelerometer_filter_and_the_other_address_is_used() {
        for (who, part) in [
            (0x70, Part::Mpu6500),
            (0x71, Part::Mpu9250),
            (0x73, Part::Mpu9255),
        ] {
            let mut i2c = I2cMock::new(&init_transactions(ADDRESS_AD0_HIGH, who));
            let mut imu = Mpu6050::new(i2c.clone(), ADDRESS_AD0_HIGH);
            assert_eq!(imu.init(), Ok(()));
            assert_eq!(imu.part(), Some(part));
            i2c.done();
        }
    }

    #[test]
    fn a_wrong_identity_is_not_found_and_nothing_is_written() {
        for who in [0x00, 0x69, 0x72, 0x98, 0xFF] {
            let mut i2c = I2cMock::new(&[T::write_read(A, vec![0x75], vec![who])]);
            let mut imu = Mpu6050::new(i2c.clone(), A);
            assert_eq!(imu.init(), Err(ImuError::NotFound), "WHO_AM_I {who:#04x}");
            assert_eq!(imu.part(), None);
            assert_eq!(imu.who_am_i(), Some(who));
            assert!(!imu.is_up());
            i2c.done();
        }
    }

    #[test]
    fn no_acknowledge_at_init_is_not_found_other_bus_errors_are_classified() {
        let mut i2c = I2cMock::new(&[T::write_read(A, vec![0x75], vec![0]).with_error(NACK)]);
        let mut imu = Mpu6050::new(i2c.clone(), A);
        assert_eq!(imu.init(), Err(ImuError::NotFound));
        assert_eq!(imu.who_am_i(), None);
        i2c.done();

        // A NACK half-way through the settings (unplugged during init) is not found too.
        let mut t = init_transactions(A, 0x68);
        t.truncate(3);
        t[2] = T::write(A, vec![0x19, 0x00]).with_error(NACK);
        let mut i2c = I2cMock::new(&t);
        let mut imu = Mpu6050::new(i2c.clone(), A);
        assert_eq!(imu.init(), Err(ImuError::NotFound));
        assert_eq!(imu.part(), None);
        i2c.done();

        let mut i2c = I2cMock::new(&[
            T::write_read(A, vec![0x75], vec![0]).with_error(ErrorKind::ArbitrationLoss)
        ]);
        let mut imu = Mpu6050::new(i2c.clone(), A);
        assert_eq!(imu.init(), Err(ImuError::Bus(BusError::ArbitrationLoss)));
        i2c.done();
    }

    #[test]
    fn settings_that_do_not_read_back_are_not_found() {
        let mut t = init_transactions(A, 0x68);
        let last = t.len() - 1;
        // The gyro still at ±250 °/s: every rate would be read at twice its value.
        t[last] = T::write_read(A, vec![0x19], vec![0x00, 0x03, 0x00, 0x08]);
        let mut i2c = I2cMock::new(&t);
        let mut imu = Mpu6050::new(i2c.clone(), A);
        assert_eq!(imu.init(), Err(ImuError::NotFound));
        assert_eq!(imu.part(), None);
        assert!(!imu.is_up());
        i2c.done();
    }

    #[test]
    fn a_known_burst_reads_as_si_units_on_the_body_axes() {
        // 1 g on z, −0.5 g on x, 0.25 g on y; 65.5 LSB = 1 °/s.
        let words = [-4096, 2048, 8192, 1234, 655, -131, 32767];
        let mut i2c = I2cMock::new(&[read_of(A, words), read_of(A, words)]);
        let mut imu = Mpu6050::new(i2c.clone(), A);
        let s = imu.read().unwrap();
        let g = STANDARD_GRAVITY;
        assert!(close(s.accel_m_s2, [-0.5 * g, 0.25 * g, g]), "{s:?}");
        let deg = core::f32::consts::PI / 180.0;
        assert!(
            close(s.gyro_rad_s, [10.0 * deg, -2.0 * deg, 32767.0 / 65.5 * deg]),
            "{s:?}"
        );
        // Level and at rest: the accelerometer reads +g up.
        assert!((s.accel_m_s2[2] - 9.80665).abs() < 1e-5);

        // Turned half a turn about z: body x and y are the chip's negated, z unchanged.
        let mut imu = imu.with_mounting(Mounting::YAW_180);
        let t = imu.read().unwrap();
        assert!(close(t.accel_m_s2, [0.5 * g, -0.25 * g, g]), "{t:?}");
        assert!(close(
            t.gyro_rad_s,
            [-s.gyro_rad_s[0], -s.gyro_rad_s[1], s.gyro_rad_s[2]]
        ));
        i2c.done();
    }

    #[test]
    fn the_mounting_maps_each_body_axis_from_its_chip_axis_and_sign() {
        let v = [1.0, 2.0, 3.0];
        assert_eq!(Mounting::IDENTITY.apply(v), [1.0, 2.0, 3.0]);
        assert_eq!(Mounting::YAW_180.apply(v), [-1.0, -2.0, 3.0]);
        assert_eq!(Mounting::YAW_90.apply(v), [-2.0, 1.0, 3.0]);
        assert_eq!(Mounting::YAW_MINUS_90.apply(v), [2.0, -1.0, 3.0]);
        assert_eq!(Mounting::UPSIDE_DOWN.apply(v), [1.0, -2.0, -3.0]);
        // Mounted standing on its edge: chip Z forward, chip X up, chip Y left.
        let edge = Mounting::new(ChipAxis::PlusZ, ChipAxis::PlusY, ChipAxis::MinusX);
        let edge = edge.unwrap();
        assert_eq!(edge.apply(v), [3.0, 2.0, -1.0]);
        assert_eq!(
            edge.axes(),
            [ChipAxis::PlusZ, ChipAxis::PlusY, ChipAxis::MinusX]
        );
        // Every named mounting is a rotation that new() accepts.
        for m in [
            Mounting::IDENTITY,
            Mounting::YAW_180,
            Mounting::YAW_90,
            Mounting::YAW_MINUS_90,
            Mounting::UPSIDE_DOWN,
        ] {
            let [x, y, z] = m.axes();
            assert_eq!(Mounting::new(x, y, z), Ok(m));
        }
        assert_eq!(Mounting::default(), Mounting::IDENTITY);
    }

    #[test]
    fn a_mounting_must_be_a_rotation() {
        use ChipAxis::*;
        assert_eq!(
            Mounting::new(PlusX, PlusX, PlusZ),
            Err(MountingError::RepeatedAxis)
        );
        assert_eq!(
            Mounting::new(PlusX, PlusY, PlusX),
            Err(MountingError::RepeatedAxis)
        );
        assert_eq!(
            Mounting::new(PlusX, MinusX, PlusZ),
            Err(MountingError::RepeatedAxis)
        );
        // One sign wrong: a mirror image.
        assert_eq!(
            Mounting::new(PlusX, PlusY, MinusZ),
            Err(MountingError::LeftHanded)
        );
        assert_eq!(
            Mounting::new(PlusY, PlusX, PlusZ),
            Err(MountingError::LeftHanded)
        );
        // All 48 signed permutations: exactly the 24 rotations are accepted.
        let all = [PlusX, MinusX, PlusY, MinusY, PlusZ, MinusZ];
        let mut accepted = 0;
        for x in all {
            for y in all {
                for z in all {
                    accepted += usize::from(Mounting::new(x, y, z).is_ok());
                }
            }
        }
        assert_eq!(accepted, 24);
    }

    #[test]
    fn no_acknowledge_at_read_is_a_bus_error() {
        let mut i2c = I2cMock::new(&[
            T::write_read(A, vec![0x3B], vec![0; 14]).with_error(NACK),
            T::write_read(A, vec![0x3B], vec![0; 14]).with_error(ErrorKind::Bus),
        ]);
        let mut imu = Mpu6050::new(i2c.clone(), A);
        assert_eq!(imu.read(), Err(ImuError::Bus(BusError::Nack)));
        assert_eq!(imu.read(), Err(ImuError::Bus(BusError::Bus)));
        i2c.done();
    }

    #[test]
    fn implausible_bursts_are_refused() {
        let max = i16::MAX;
        let min = i16::MIN;
        let bad: [Vec<u8>; 4] = [
            // A part asleep or just reset: all zero, temperature included.
            vec![0; 14],
            // Motion all zero, a temperature word present: still no gravity.
            burst_of([0, 0, 0, -1500, 0, 0, 0]),
            // Released lines read as ones.
            vec![0xFF; 14],
            // Every motion axis at full scale.
            burst_of([max, min, max, 0, min, max, min]),
        ];
        for b in &bad {
            let mut i2c = I2cMock::new(&[T::write_read(A, vec![0x3B], b.clone())]);
            let mut imu = Mpu6050::new(i2c.clone(), A);
            assert_eq!(imu.read(), Err(ImuError::Implausible), "{b:02x?}");
            i2c.done();
        }
        // Real extremes stay plausible: free fall with a little noise, an impact saturating
        // the accelerometer but not the gyro, a gyro word of -1.
        let good = [
            burst_of([1, -2, 3, 0, 0, 0, 0]),
            burst_of([max, min, max, 0, 100, -5, 7]),
            burst_of([-1, -1, -1, -1, -1, -1, 0]),
            burst_of([0, 0, 8192, 0, 0, 0, 0]),
        ];
        for b in &good {
            let arr: [u8; 14] = b.as_slice().try_into().unwrap();
            assert!(plausible(&arr), "{b:02x?}");
        }
    }

    #[test]
    fn poll_sets_the_part_up_then_reads_each_step() {
        let level = [0, 0, 8192, 0, 0, 0, 0];
        let mut t = init_transactions(A, 0x68);
        t.push(read_of(A, level));
        let mut i2c = I2cMock::new(&t);
        let mut imu = Mpu6050::new(i2c.clone(), A);
        let t0 = Instant::from_millis(10);
        // The step that sets it up reads nothing yet.
        assert_eq!(imu.poll(t0), Err(ImuError::NotFound));
        assert!(imu.is_up());
        let s = imu.poll(t0.plus_millis(10)).unwrap();
        assert!(close(s.accel_m_s2, [0.0, 0.0, STANDARD_GRAVITY]));
        i2c.done();
    }

    #[test]
    fn poll_without_an_imu_reports_not_found_and_tries_once_a_second() {
        let nack = || T::write_read(A, vec![0x75], vec![0]).with_error(NACK);
        // Boot, then the tries at 10 ms, 1.01 s and 2.01 s; the one at 3.01 s finds it.
        let mut t = vec![nack(), nack(), nack(), nack()];
        t.extend(init_transactions(A, 0x68));
        let mut i2c = I2cMock::new(&t);
        let mut imu = Mpu6050::new(i2c.clone(), A);
        assert_eq!(imu.init(), Err(ImuError::NotFound));
        let next_try = |imu: &Mpu6050<I2cMock>| match imu.link {
            Link::Down { next_try, .. } => next_try,
            Link::Up { .. } => None,
        };
        let mut tries_at = Vec::new();
        // 100 Hz for 2.5 s: NotFound every step, a try (a new next_try) once a second; the
        // mock fails on any transfer between tries.
        for step in 1..=250u64 {
            let now = Instant::from_millis(10 * step);
            let before = next_try(&imu);
            assert_eq!(imu.poll(now), Err(ImuError::NotFound));
            if next_try(&imu) != before {
                assert_eq!(next_try(&imu), Some(now.plus_micros(RETRY_US)));
                tries_at.push(step);
            }
        }
        assert_eq!(tries_at, vec![1, 101, 201]);
        // Plugged in at last: the try at 3.01 s finds it.
        assert_eq!(
            imu.poll(Instant::from_millis(3_000)),
            Err(ImuError::NotFound)
        );
        assert!(!imu.is_up());
        assert_eq!(
            imu.poll(Instant::from_millis(3_010)),
            Err(ImuError::NotFound)
        );
        assert!(imu.is_up());
        assert_eq!(imu.part(), Some(Part::Mpu6050));
        i2c.done();
    }

    #[test]
    fn poll_reports_the_last_tries_bus_error_between_tries() {
        let mut i2c = I2cMock::new(&[
            T::write_read(A, vec![0x75], vec![0]).with_error(ErrorKind::ArbitrationLoss)
        ]);
        let mut imu = Mpu6050::new(i2c.clone(), A);
        let lost = Err(ImuError::Bus(BusError::ArbitrationLoss));
        assert_eq!(imu.poll(Instant::from_millis(10)), lost);
        assert_eq!(imu.poll(Instant::from_millis(20)), lost);
        assert_eq!(imu.poll(Instant::from_millis(1_000)), lost);
        i2c.done();
    }

    #[test]
    fn poll_sets_the_part_up_again_after_a_second_of_failed_reads() {
        let level = [0, 0, 8192, 0, 0, 0, 0];
        let mut t = init_transactions(A, 0x68);
        t.push(read_of(A, level));
        // The part browns out: it answers all zeros (asleep, defaults) for a second.
        for _ in 0..=100 {
            t.push(read_of(A, [0; 7]));
        }
        t.extend(init_transactions(A, 0x68));
        t.push(read_of(A, level));
        let mut i2c = I2cMock::new(&t);
        let mut imu = Mpu6050::new(i2c.clone(), A);
        assert_eq!(imu.init(), Ok(()));
        let at = |step: u64| Instant::from_millis(10 * step);
        assert!(imu.poll(at(1)).is_ok());
        // Steps 2..=101 fail (990 ms): still up, the reads go on.
        for step in 2..=101 {
            assert_eq!(imu.poll(at(step)), Err(ImuError::Implausible));
            assert!(imu.is_up(), "step {step}");
        }
        // Step 102: a second since the first failure; it gives up on the settings.
        assert_eq!(imu.poll(at(102)), Err(ImuError::Implausible));
        assert!(!imu.is_up());
        assert_eq!(imu.part(), None);
        // Step 103 sets it up again, step 104 reads.
        assert_eq!(imu.poll(at(103)), Err(ImuError::NotFound));
        assert!(imu.is_up());
        assert!(imu.poll(at(104)).is_ok());
        i2c.done();
    }

    #[test]
    fn a_failed_read_between_good_ones_restarts_the_count() {
        let level = [0, 0, 8192, 0, 0, 0, 0];
        let nack = || T::write_read(A, vec![0x3B], vec![0; 14]).with_error(NACK);
        let mut t = init_transactions(A, 0x68);
        t.extend([nack(), read_of(A, level), nack(), nack()]);
        let mut i2c = I2cMock::new(&t);
        let mut imu = Mpu6050::new(i2c.clone(), A);
        assert_eq!(imu.init(), Ok(()));
        let nacked = Err(ImuError::Bus(BusError::Nack));
        assert_eq!(imu.poll(Instant::from_millis(0)), nacked);
        assert!(imu.poll(Instant::from_millis(900)).is_ok());
        // 1.2 s after the first failure, but only 0.3 s into this run of failures.
        assert_eq!(imu.poll(Instant::from_millis(1_200)), nacked);
        assert_eq!(imu.poll(Instant::from_millis(1_500)), nacked);
        assert!(imu.is_up());
        i2c.done();
    }
}
