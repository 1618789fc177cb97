//! # quadwalk-scenario — one scripted minute, run the same way everywhere
//!
//! The scripted 60 s scenario of [`Command`]s as data ([`SCENARIO`]), a fixed-rate runner that
//! drives [`Body::tick`] through it ([`run`], [`run_with`]) and an FNV-1a 64 hash of the
//! resulting stream of joint commands ([`Summary::stream_hash`]). The host and the emulated
//! Cortex-M7 (`harness/m7`) run exactly this code on `Body::new(RobotConfig::SEED)` and must
//! print the same [`Summary`]: that is the proof of the promise of docs/design.md §1, same inputs → the same
//! joint commands, bit for bit.
//!
//! `no_std`, no allocation, no floating point of its own beyond `1 / rate` and the change
//! times' conversion to ticks (both exact IEEE operations, identical on every target).
//!
//! ## What is hashed
//! Per tick, in this order, little-endian: the
//! [`BodyState::kind`](quadwalk_core::BodyState::kind) byte, the [`Gait::kind`] byte (plus
//! the four offsets' bits for a custom gait), one byte for "this tick's command was
//! rejected", then for each joint in `[leg][joint]` order its `pulse_ticks` (`u16`), the
//! `to_bits()` of its `angle_rad` and `servo_deg` (`u32` each) and its clamp as one byte. The
//! [`Summary::detail_hash`] covers the rest of the [`TickOutput`] that is not derived from the
//! joint commands alone: tick number, phase, steering, feet, COM, margin, compensation, pose.
#![no_std]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

use quadwalk_core::{
    Body, Clamp, Command, Gait, MAX_DT_S, Measurement, Mode, Steering, TickOutput, Vector2, Vector3,
};

/// Length of the scenario, seconds.
pub const DURATION_S: u32 = 60;

/// The control rate the scenario is meant for (docs/design.md §5), ticks per second.
pub const DEFAULT_RATE_HZ: u32 = 100;

/// How many checkpoint hashes a [`Summary`] keeps (one at the end of each tenth of the run).
pub const CHECKPOINTS: usize = 10;

const fn steer(speed_mps: f32, forward: f32, left: f32, turn: f32) -> Steering {
    Steering {
        forward,
        left,
        turn,
        speed_mps,
        ..Steering::STAND
    }
}

const fn walk(gait: Gait, steering: Steering) -> Command {
    Command {
        steering,
        gait,
        mode: Mode::Walk,
    }
}

const fn posture(height: f32, roll: f32, pitch: f32, yaw: f32, sx: f32, sy: f32) -> Steering {
    Steering {
        height,
        roll,
        pitch,
        yaw,
        shift_x: sx,
        shift_y: sy,
        ..Steering::STAND
    }
}

/// Walking forward while posing: height, roll, pitch and yaw all at once.
const POSED_WALK: Steering = Steering {
    forward: 0.6,
    height: 0.5,
    roll: 0.4,
    pitch: -0.4,
    yaw: 0.3,
    ..Steering::STAND
};

/// The scenario: `(t_s, command)` changes, in time order. Each command holds from its time until
/// the next change. The entries between 31.0 s and 32.5 s are invalid and must be rejected (the
/// body keeps the last valid command); every other entry is valid for [`quadwalk_core::RobotConfig::SEED`].
pub const SCENARIO: [(f32, Command); 27] = [
    // Stand still, then walk forward and back.
    (0.0, Command::STAND),
    (1.0, walk(Gait::Walk, steer(0.2, 1.0, 0.0, 0.0))),
    (5.0, walk(Gait::Walk, steer(0.2, -1.0, 0.0, 0.0))),
    // Sideways both ways, then diagonally.
    (7.0, walk(Gait::Walk, steer(0.2, 0.0, 1.0, 0.0))),
    (9.0, walk(Gait::Walk, steer(0.2, 0.0, -1.0, 0.0))),
    (11.0, walk(Gait::Walk, steer(0.25, 0.7, -0.7, 0.0))),
    // Turning while walking, both ways.
    (14.0, walk(Gait::Walk, steer(0.25, 0.8, 0.0, 0.6))),
    (17.0, walk(Gait::Walk, steer(0.25, 0.8, 0.0, -0.6))),
    // Turning in place, both ways.
    (20.0, walk(Gait::Walk, steer(0.2, 0.0, 0.0, 1.0))),
    (23.0, walk(Gait::Walk, steer(0.2, 0.0, 0.0, -1.0))),
    // Posture while walking.
    (26.0, walk(Gait::Walk, POSED_WALK)),
    // Invalid commands: out of range, not finite, too fast, bad custom gait, bad slew.
    (31.0, walk(Gait::Walk, steer(0.2, 1.5, 0.0, 0.0))),
    (31.3, walk(Gait::Walk, steer(0.2, 0.0, 0.0, f32::NAN))),
    (31.6, walk(Gait::Walk, steer(0.5, 1.0, 0.0, 0.0))),
    (
        31.9,
        walk(
            Gait::Custom([0.0, 0.5, 1.0, 0.25]),
            steer(0.2, 1.0, 0.0, 0.0),
        ),
    ),
    (
        32.2,
        walk(
            Gait::Walk,
            Steering {
                slew_per_s: 0.0,
                ..steer(0.2, 1.0, 0.0, 0.0)
            },
        ),
    ),
    // Gait switches: trot, bound, jack-sparrow (each change stops, then starts in the new gait).
    (32.5, walk(Gait::Trot, steer(0.3, 1.0, 0.0, 0.0))),
    (36.0, walk(Gait::Trot, steer(0.3, 0.6, 0.3, -0.4))),
    (38.0, walk(Gait::Bound, steer(0.3, 1.0, 0.0, 0.0))),
    (41.0, walk(Gait::JackSparrow, steer(0.2, 1.0, 0.0, 0.3))),
    // Stop and stand, posing every posture input.
    (
        44.0,
        Command {
            steering: posture(-0.6, -0.5, 0.5, -0.5, 0.7, -0.7),
            gait: Gait::JackSparrow,
            mode: Mode::Stand,
        },
    ),
    (
        46.0,
        Command {
            steering: posture(0.8, 0.3, 0.3, 0.8, -0.7, 0.7),
            gait: Gait::Walk,
            mode: Mode::Stand,
        },
    ),
    // Home (a timed servo move down to the home degrees), then back up and walking.
    (
        48.0,
        Command {
            steering: Steering::STAND,
            gait: Gait::Walk,
            mode: Mode::Home,
        },
    ),
    (53.0, walk(Gait::Walk, steer(0.2, 1.0, 0.0, 0.0))),
    (56.0, walk(Gait::Walk, steer(0.2, 0.5, 0.5, 0.5))),
    // A custom gait that is valid, then stand for the last seconds.
    (
        57.0,
        walk(
            Gait::Custom([0.0, 0.5, 0.75, 0.25]),
            steer(0.2, 1.0, 0.0, 0.0),
        ),
    ),
    (59.0, Command::STAND),
];

/// The scripted attitude of the IMU run ([`run_imu`]) at tick `k` of a run at `rate_hz`: what a
/// robot's attitude filter could hand the body, with every path of the balance in it.
///
/// | seconds | measurement |
/// |---|---|
/// | 0 – 2 | none (no IMU yet: open loop) |
/// | 2 – 14 | a rocking slope: roll `0.06 sin(2πt/5)`, pitch `0.12 sin(2πt/8)`, with their rates |
/// | 14 – 15 | none (the IMU lost: the levelling fades out) |
/// | 15 – 42 | the rocking slope again |
/// | 42 – 42.4 | a fall: roll ramps up at 2 rad/s to 0.8 rad |
/// | 42.4 – 43 | lying at 0.8 rad |
/// | 43 – 60 | upright, rocking slope; the stand command at 44 s lets the body stand up |
///
/// It does not respond to the body (a scripted input, not a simulation), so the levelling also
/// runs into its limits.
pub fn imu_measurement(k: u64, rate_hz: u32) -> Option<Measurement> {
    let t = k as f32 / rate_hz as f32;
    let tau = 2.0 * core::f32::consts::PI;
    let rocking = || {
        let (wr, wp) = (tau / 5.0, tau / 8.0);
        Measurement {
            roll_rad: 0.06 * libm::sinf(wr * t),
            pitch_rad: 0.12 * libm::sinf(wp * t),
            roll_rate_rps: 0.06 * wr * libm::cosf(wr * t),
            pitch_rate_rps: 0.12 * wp * libm::cosf(wp * t),
        }
    };
    let tipped = |roll_rad: f32, roll_rate_rps: f32| Measurement {
        roll_rad,
        roll_rate_rps,
        ..Measurement::default()
    };
    match t {
        t if t < 2.0 => None,
        t if (14.0..15.0).contains(&t) => None,
        t if (42.0..42.4).contains(&t) => Some(tipped(2.0 * (t - 42.0), 2.0)),
        t if (42.4..43.0).contains(&t) => Some(tipped(0.8, 0.0)),
        _ => Some(rocking()),
    }
}

/// What an IMU on the body of the IMU run would read at tick `k`, `(gyroscope rad/s,
/// accelerometer m/s²)`, body axes: the scripted rates (roll, pitch; no yaw) and gravity at the
/// scripted roll and pitch (no motion); `None` where [`imu_measurement`] has none. The M7
/// harness runs the attitude filter on these to count its instructions.
pub fn imu_reading(k: u64, rate_hz: u32) -> Option<([f32; 3], [f32; 3])> {
    imu_measurement(k, rate_hz).map(|m| {
        let g = 9.806_65;
        let (sr, cr) = (libm::sinf(m.roll_rad), libm::cosf(m.roll_rad));
        let (sp, cp) = (libm::sinf(m.pitch_rad), libm::cosf(m.pitch_rad));
        (
            [m.roll_rate_rps, m.pitch_rate_rps, 0.0],
            [-g * sp, g * sr * cp, g * cr * cp],
        )
    })
}

/// The first tick (0-based) at which a change at `t_s` applies, at `rate_hz`.
pub fn start_tick(t_s: f32, rate_hz: u32) -> u64 {
    // Times are non-negative and small: rounding to the nearest tick is exact in f32.
    (t_s * rate_hz as f32 + 0.5) as u64
}

/// How many ticks the scenario runs at `rate_hz`.
pub const fn ticks(rate_hz: u32) -> u64 {
    DURATION_S as u64 * rate_hz as u64
}

/// Why the scenario cannot run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScenarioError {
    /// The rate is zero or its time step exceeds [`MAX_DT_S`].
    Rate,
}

impl core::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ScenarioError::Rate => write!(f, "rate must be at least {} Hz", min_rate_hz()),
        }
    }
}

/// The lowest rate whose time step `Body::tick` accepts.
pub fn min_rate_hz() -> u32 {
    // 1 / MAX_DT_S, rounded up.
    let r = 1.0 / MAX_DT_S;
    let n = r as u32;
    if (n as f32) < r { n + 1 } else { n }
}

/// FNV-1a, 64 bits: a tiny streaming hash with no tables and no platform dependence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fnv1a64(u64);

impl Fnv1a64 {
    /// The FNV-1a 64 offset basis.
    pub const OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
    /// The FNV-1a 64 prime.
    pub const PRIME: u64 = 0x0000_0100_0000_01b3;

    /// A fresh hash.
    pub const fn new() -> Fnv1a64 {
        Fnv1a64(Self::OFFSET_BASIS)
    }

    /// Feeds bytes.
    pub fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= u64::from(*b);
            self.0 = self.0.wrapping_mul(Self::PRIME);
        }
    }

    /// Feeds one byte.
    pub fn write_u8(&mut self, v: u8) {
        self.write(&[v]);
    }

    /// Feeds a `u16`, little-endian.
    pub fn write_u16(&mut self, v: u16) {
        self.write(&v.to_le_bytes());
    }

    /// Feeds a `u32`, little-endian.
    pub fn write_u32(&mut self, v: u32) {
        self.write(&v.to_le_bytes());
    }

    /// Feeds a `u64`, little-endian.
    pub fn write_u64(&mut self, v: u64) {
        self.write(&v.to_le_bytes());
    }

    /// Feeds an `f32`'s bits (`to_bits`, so `-0.0`, `0.0` and every NaN payload differ).
    pub fn write_f32(&mut self, v: f32) {
        self.write_u32(v.to_bits());
    }

    /// The hash so far.
    pub const fn finish(&self) -> u64 {
        self.0
    }
}

impl Default for Fnv1a64 {
    fn default() -> Self {
        Fnv1a64::new()
    }
}

fn clamp_byte(c: Clamp) -> u8 {
    match c {
        Clamp::None => 0,
        Clamp::Low => 1,
        Clamp::High => 2,
    }
}

fn write_gait(h: &mut Fnv1a64, g: &Gait) {
    h.write_u8(g.kind());
    if let Gait::Custom(offsets) = g {
        for o in offsets {
            h.write_f32(*o);
        }
    }
}

/// Feeds one tick's joint-command stream into `h` (see the crate docs for the exact bytes).
pub fn hash_joints(h: &mut Fnv1a64, out: &TickOutput) {
    h.write_u8(out.state.kind());
    write_gait(h, &out.gait);
    h.write_u8(u8::from(out.error.is_some()));
    for leg in &out.joints {
        for j in leg {
            h.write_u16(j.pulse_ticks);
            h.write_f32(j.angle_rad);
            h.write_f32(j.servo_deg);
            h.write_u8(clamp_byte(j.clamp));
        }
    }
}

fn write_v2(h: &mut Fnv1a64, v: &Vector2<f32>) {
    h.write_f32(v.x);
    h.write_f32(v.y);
}

fn write_v3(h: &mut Fnv1a64, v: &Vector3<f32>) {
    h.write_f32(v.x);
    h.write_f32(v.y);
    h.write_f32(v.z);
}

fn write_steering(h: &mut Fnv1a64, s: &Steering) {
    for v in s.values() {
        h.write_f32(v);
    }
}

/// Feeds the rest of one tick's output into `h`: tick number, phase, steering, joint channels,
/// legs (FK), feet, COM, support polygon, margin, compensation, both poses, speeds.
pub fn hash_detail(h: &mut Fnv1a64, out: &TickOutput) {
    h.write_u64(out.tick);
    h.write_f32(out.phase);
    write_steering(h, &out.steering);
    for leg in &out.joints {
        for j in leg {
            h.write_u8(j.channel);
        }
    }
    for l in &out.legs {
        for p in [&l.coax, &l.femur, &l.tibia, &l.foot] {
            write_v3(h, p);
        }
    }
    for f in &out.feet {
        write_v3(h, &f.position_m);
        write_v3(h, &f.target_m);
        write_v3(h, &f.target_in_footprint_m);
        h.write_f32(f.phase);
        h.write_u8(u8::from(f.stance) | (u8::from(f.reachable) << 1));
    }
    write_v3(h, &out.com_m);
    write_v2(h, &out.com_ground_m);
    let support = out.support.points();
    h.write_u8(support.len() as u8);
    for p in support {
        write_v2(h, p);
    }
    h.write_f32(out.stability_margin_m);
    write_v2(h, &out.compensation_m);
    for pose in [&out.world_from_body, &out.world_from_footprint] {
        write_v3(h, &pose.translation.vector);
        let q = pose.rotation.quaternion();
        for c in [q.i, q.j, q.k, q.w] {
            h.write_f32(c);
        }
    }
    h.write_f32(out.ground_speed_mps);
    h.write_f32(out.yaw_rate_rps);
}

/// Feeds what the balance did in one tick into `h`: the measurement (a presence byte, then its
/// four values) and the levelling's correction.
pub fn hash_balance(h: &mut Fnv1a64, out: &TickOutput) {
    match &out.measurement {
        Some(m) => {
            h.write_u8(1);
            for v in [m.roll_rad, m.pitch_rad, m.roll_rate_rps, m.pitch_rate_rps] {
                h.write_f32(v);
            }
        }
        None => h.write_u8(0),
    }
    write_v2(h, &out.levelling_rad);
}

/// What a run of the scenario produced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Summary {
    /// The IMU run ([`run_imu`]): its lines start with `imu_`.
    pub imu: bool,
    /// The body ran the motion planner ([`quadwalk_core::GaitTiming::Servo`]): its lines start
    /// with `planned_` (before any `imu_`).
    pub planned: bool,
    /// The control rate, ticks per second.
    pub rate_hz: u32,
    /// Ticks run.
    pub ticks: u64,
    /// FNV-1a 64 of every tick's joint-command stream ([`hash_joints`]): the parity check.
    pub stream_hash: u64,
    /// FNV-1a 64 of every tick's remaining output ([`hash_detail`]).
    pub detail_hash: u64,
    /// `stream_hash` at the end of each tenth of the run, to locate a divergence.
    pub checkpoints: [u64; CHECKPOINTS],
    /// Ticks whose command was rejected.
    pub rejected: u64,
    /// Leg-ticks whose foot target was unreachable.
    pub unreachable: u64,
    /// Joint-ticks whose command was clamped to a servo limit.
    pub clamped: u64,
}

impl core::fmt::Display for Summary {
    /// The line-oriented report both the host and the M7 harness print (and `harness/run.sh`
    /// compares): `key=value` lines.
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let p = Prefix(self.planned, self.imu);
        writeln!(f, "{p}rate_hz={}", self.rate_hz)?;
        writeln!(f, "{p}ticks={}", self.ticks)?;
        writeln!(f, "{p}stream_hash={:016x}", self.stream_hash)?;
        writeln!(f, "{p}detail_hash={:016x}", self.detail_hash)?;
        for (i, c) in self.checkpoints.iter().enumerate() {
            writeln!(f, "{p}checkpoint{i}={c:016x}")?;
        }
        writeln!(f, "{p}rejected={}", self.rejected)?;
        writeln!(f, "{p}unreachable={}", self.unreachable)?;
        write!(f, "{p}clamped={}", self.clamped)
    }
}

/// The key prefix of a [`Summary`]'s lines: `planned_` for the planner's runs, then `imu_` for
/// the IMU runs.
struct Prefix(bool, bool);

impl core::fmt::Display for Prefix {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.0 {
            f.write_str("planned_")?;
        }
        if self.1 {
            f.write_str("imu_")?;
        }
        Ok(())
    }
}

/// One tick's trace line: `tick=K state=S joints=H detail=H`, the tick's own (fresh) joint
/// and detail hashes. Host and target print these to find the first tick where they differ.
pub struct TraceLine<'a>(pub u64, pub &'a TickOutput);

impl core::fmt::Display for TraceLine<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let (k, out) = (self.0, self.1);
        let mut joints = Fnv1a64::new();
        hash_joints(&mut joints, out);
        let mut detail = Fnv1a64::new();
        hash_detail(&mut detail, out);
        write!(
            f,
            "tick={k} state={} joints={:016x} detail={:016x}",
            out.state.name(),
            joints.finish(),
            detail.finish()
        )
    }
}

/// Runs the scenario on `body` at `rate_hz`, calling `on_tick(tick, &output)` after every tick
/// (`tick` counts from 0). See [`run_with`].
pub fn run<F>(body: &mut Body, rate_hz: u32, on_tick: F) -> Result<Summary, ScenarioError>
where
    F: FnMut(u64, &TickOutput),
{
    run_with(body, rate_hz, false, Body::tick_measured, on_tick)
}

/// Runs the scenario as [`run`] does, with the scripted attitude of [`imu_measurement`] handed
/// to [`Body::tick_measured`] every tick: the IMU run.
pub fn run_imu<F>(body: &mut Body, rate_hz: u32, on_tick: F) -> Result<Summary, ScenarioError>
where
    F: FnMut(u64, &TickOutput),
{
    run_with(body, rate_hz, true, Body::tick_measured, on_tick)
}

/// Runs the scenario on `body` at `rate_hz`, ticking through `tick(body, dt, command,
/// measurement)` (which must call [`Body::tick_measured`] once: the M7 harness wraps it in
/// instruction-count markers) and calling `on_tick(tick, &output)` after every tick. With `imu`
/// the measurement is [`imu_measurement`]'s, else none, and the tick also hashes what the
/// balance did (the measurement and the levelling's correction, after the rest).
///
/// Tick `k` (from 0) runs the last [`SCENARIO`] change whose [`start_tick`] is ≤ `k`, with
/// `dt = 1 / rate_hz`, for [`ticks`]`(rate_hz)` ticks.
pub fn run_with<T, F>(
    body: &mut Body,
    rate_hz: u32,
    imu: bool,
    mut tick: T,
    mut on_tick: F,
) -> Result<Summary, ScenarioError>
where
    T: FnMut(&mut Body, f32, &Command, Option<&Measurement>) -> TickOutput,
    F: FnMut(u64, &TickOutput),
{
    if rate_hz < min_rate_hz() {
        return Err(ScenarioError::Rate);
    }
    let dt = 1.0 / rate_hz as f32;
    let total = ticks(rate_hz);
    let mut stream = Fnv1a64::new();
    let mut detail = Fnv1a64::new();
    let mut summary = Summary {
        imu,
        planned: body.config().gait.timing == quadwalk_core::GaitTiming::Servo,
        rate_hz,
        ticks: 0,
        stream_hash: 0,
        detail_hash: 0,
        checkpoints: [0; CHECKPOINTS],
        rejected: 0,
        unreachable: 0,
        clamped: 0,
    };
    let mut next = 0;
    let mut command = Command::STAND;
    let mut checkpoint = 0;
    for k in 0..total {
        while let Some((t_s, c)) = SCENARIO.get(next) {
            if start_tick(*t_s, rate_hz) > k {
                break;
            }
            command = *c;
            next += 1;
        }
        let measurement = if imu {
            imu_measurement(k, rate_hz)
        } else {
            None
        };
        let out = tick(body, dt, &command, measurement.as_ref());
        hash_joints(&mut stream, &out);
        hash_detail(&mut detail, &out);
        if imu {
            hash_balance(&mut detail, &out);
        }
        summary.ticks += 1;
        summary.rejected += u64::from(out.error.is_some());
        summary.unreachable += out.feet.iter().filter(|f| !f.reachable).count() as u64;
        summary.clamped += out
            .joints
            .iter()
            .flatten()
            .filter(|j| j.clamp.is_clamped())
            .count() as u64;
        while checkpoint < CHECKPOINTS
            && (k + 1) * CHECKPOINTS as u64 >= total * (checkpoint as u64 + 1)
        {
            summary.checkpoints[checkpoint] = stream.finish();
            checkpoint += 1;
        }
        on_tick(k, &out);
    }
    summary.stream_hash = stream.finish();
    summary.detail_hash = detail.finish();
    Ok(summary)
}

#[cfg(test)]
mod tests;
