//! Property tests of the motion core across crates: kinematics, the tick's invariants under random
//! command sequences, the gait's geometry and timing, timed servo moves, stability and turning.
//!
//! The core is compiled optimised even in test builds (see the workspace `Cargo.toml`), so the
//! hundreds of thousands of ticks here take seconds.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test helpers: a failed unwrap is a failed test"
)]

use proptest::prelude::*;
use proptest::test_runner::{FileFailurePersistence, RngAlgorithm, TestCaseError, TestRng};
use quadwalk_core::{
    Body, BodyState, Command, CommandError, Gait, GaitTiming, Input, Joint, JointAngles, LegId,
    MAX_DT_S, Mode, RobotConfig, Steering, SteeringError, TickOutput, Vector2, Vector3,
    forward_kinematics, inverse_kinematics, step_motion,
};
use quadwalk_tests::body::{
    check_joint_limits, first_non_finite, neutral_radius, walk, yaw, yaw_step,
};

const SEED: RobotConfig = RobotConfig::SEED;
const MAX_SPEED: f32 = RobotConfig::SEED.gait.max_speed_mps;

/// The proptest configuration of this file: `cases` cases, failures saved next to this file
/// in `properties.proptest-regressions`.
fn cases(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        max_global_rejects: 100_000,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        ..ProptestConfig::default()
    }
}

// ---------------------------------------------------------------------------------------------
// Strategies
// ---------------------------------------------------------------------------------------------

fn any_leg() -> impl Strategy<Value = LegId> {
    prop::sample::select(LegId::ALL.to_vec())
}

fn any_gait() -> impl Strategy<Value = Gait> {
    prop::sample::select(Gait::NAMED.to_vec())
}

/// The seed robot with quadwalk's defaults (stance 0.8, compensation) or as the seed ran it,
/// each with the seed's timing or the planner's.
fn any_config() -> impl Strategy<Value = RobotConfig> {
    let planned = |mut c: RobotConfig| {
        c.gait.timing = GaitTiming::Servo;
        c
    };
    prop_oneof![
        Just(RobotConfig::SEED),
        Just(RobotConfig::SEED_ORIGINAL),
        Just(planned(RobotConfig::SEED)),
        Just(planned(RobotConfig::SEED_ORIGINAL)),
    ]
}

/// The seed robot under the seed's timing, with quadwalk's defaults or as the seed ran it.
fn seed_timed_config() -> impl Strategy<Value = RobotConfig> {
    prop_oneof![Just(RobotConfig::SEED), Just(RobotConfig::SEED_ORIGINAL)]
}

/// A motion input in [−1, 1], often exactly 0 (so stops happen).
fn motion_input() -> impl Strategy<Value = f32> {
    prop_oneof![1 => Just(0.0f32), 3 => -1.0f32..=1.0]
}

/// A posture input in [−1, 1], mostly 0.
fn posture_input() -> impl Strategy<Value = f32> {
    prop_oneof![2 => Just(0.0f32), 1 => -1.0f32..=1.0]
}

/// Any valid steering: every unit input in [−1, 1], speed in [0, max], any ramp and slew.
fn any_steering() -> impl Strategy<Value = Steering> {
    (
        (motion_input(), motion_input(), motion_input()),
        (
            posture_input(),
            posture_input(),
            posture_input(),
            posture_input(),
            posture_input(),
            posture_input(),
        ),
        (
            prop_oneof![1 => Just(0.0f32), 4 => 0.0f32..=MAX_SPEED],
            0.0f32..=1.0,
            prop_oneof![0.05f32..10.0, 10.0f32..=1000.0],
        ),
    )
        .prop_map(
            |(
                (forward, left, turn),
                (height, roll, pitch, yaw, shift_x, shift_y),
                (speed_mps, ramp, slew_per_s),
            )| Steering {
                forward,
                left,
                turn,
                height,
                roll,
                pitch,
                yaw,
                shift_x,
                shift_y,
                speed_mps,
                ramp,
                slew_per_s,
            },
        )
}

fn any_mode() -> impl Strategy<Value = Mode> {
    prop_oneof![6 => Just(Mode::Walk), 2 => Just(Mode::Stand), 1 => Just(Mode::Home)]
}

/// A valid command: any steering, a named gait, any mode.
fn any_command() -> impl Strategy<Value = Command> {
    (any_steering(), any_gait(), any_mode()).prop_map(|(steering, gait, mode)| Command {
        steering,
        gait,
        mode,
    })
}

/// A valid time step, 1 to 20 ms.
fn any_dt() -> impl Strategy<Value = f32> {
    0.001f32..=0.020
}

/// What a step of a random sequence breaks, if anything.
#[derive(Clone, Copy, Debug)]
enum Fault {
    /// Nothing: a valid command and time step.
    None,
    /// Steering input `index` (in [`INPUTS`] order) gets a bad value of `kind` (0 NaN, 1 +∞,
    /// 2 −∞, 3 above its range by `by`, 4 below it by `by`).
    Input { index: usize, kind: u8, by: f32 },
    /// A custom gait whose offset `index` is bad (`kind` as above, 3: 1 + `by`, 4: −`by`).
    Gait { index: usize, kind: u8, by: f32 },
    /// A time step that is NaN, infinite, negative or larger than `MAX_DT_S`.
    Dt { kind: u8, by: f32 },
}

/// The steering inputs in the order [`Fault::Input`] indexes them.
const INPUTS: [Input; 12] = Input::ALL;

/// One step of a random sequence: a command held for a few ticks.
#[derive(Clone, Copy, Debug)]
struct Step {
    command: Command,
    dt: f32,
    ticks: u8,
    fault: Fault,
}

/// Uniform draws from proptest's RNG. The 100,000-command property draws its commands here
/// rather than through strategies: strategies (built for shrinking) cost ~0.1 ms a command in
/// this unoptimised test crate, which would make that test take minutes.
struct Draw(TestRng);

impl Draw {
    /// Uniform in `[0, 1)`.
    fn unit(&mut self) -> f32 {
        (self.0.next_u32() >> 8) as f32 / (1u32 << 24) as f32
    }

    /// Uniform in `[lo, hi)`.
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform in `0..n`.
    fn below(&mut self, n: u32) -> u32 {
        self.0.next_u32() % n
    }

    /// True with probability `p`.
    fn chance(&mut self, p: f32) -> bool {
        self.unit() < p
    }

    /// An input in `[lo, hi]`: `zero` of the time exactly 0, sometimes exactly an end.
    fn input(&mut self, lo: f32, hi: f32, zero: f32) -> f32 {
        match self.unit() {
            u if u < zero => 0.0,
            u if u < zero + 0.03 => lo,
            u if u < zero + 0.06 => hi,
            _ => self.range(lo, hi),
        }
    }

    /// A command as [`any_command`] makes them.
    fn command(&mut self) -> Command {
        let mut s = Steering::STAND;
        for i in 0..9 {
            let zero = if i < 3 { 0.25 } else { 0.6 };
            *steering_input(&mut s, i) = self.input(-1.0, 1.0, zero);
        }
        s.speed_mps = self.input(0.0, MAX_SPEED, 0.2);
        s.ramp = self.input(0.0, 1.0, 0.0);
        s.slew_per_s = if self.chance(0.5) {
            self.range(0.05, 10.0)
        } else {
            self.range(10.0, 1000.0)
        };
        let gait = Gait::NAMED[self.below(6) as usize];
        let mode = match self.below(9) {
            0..=5 => Mode::Walk,
            6 | 7 => Mode::Stand,
            _ => Mode::Home,
        };
        Command {
            steering: s,
            gait,
            mode,
        }
    }

    /// A fault: none 85 % of the time, else a bad input, gait or time step.
    fn fault(&mut self) -> Fault {
        let kind = self.below(5) as u8;
        let by = self.range(1e-4, 100.0);
        match self.below(20) {
            0 => Fault::Input {
                index: self.below(12) as usize,
                kind,
                by,
            },
            1 => Fault::Gait {
                index: self.below(4) as usize,
                kind,
                by,
            },
            2 => Fault::Dt { kind, by },
            _ => Fault::None,
        }
    }

    /// A step: a command, dt in 1–20 ms, held 1–4 ticks, perhaps with a fault.
    fn step(&mut self) -> Step {
        Step {
            command: self.command(),
            dt: self.range(0.001, 0.020),
            ticks: 1 + self.below(4) as u8,
            fault: self.fault(),
        }
    }
}

fn steering_input(s: &mut Steering, index: usize) -> &mut f32 {
    match index {
        0 => &mut s.forward,
        1 => &mut s.left,
        2 => &mut s.turn,
        3 => &mut s.height,
        4 => &mut s.roll,
        5 => &mut s.pitch,
        6 => &mut s.yaw,
        7 => &mut s.shift_x,
        8 => &mut s.shift_y,
        9 => &mut s.speed_mps,
        10 => &mut s.ramp,
        _ => &mut s.slew_per_s,
    }
}

impl Step {
    /// The command and time step actually passed to the tick, and the error they must give.
    fn apply(&self) -> (Command, f32, Option<CommandError>) {
        let mut command = self.command;
        let mut dt = self.dt;
        let non_finite = |kind: u8| match kind {
            0 => Some(f32::NAN),
            1 => Some(f32::INFINITY),
            2 => Some(f32::NEG_INFINITY),
            _ => None,
        };
        let expected = match self.fault {
            Fault::None => None,
            Fault::Input { index, kind, by } => {
                let (lo, hi) = match index {
                    9 => (0.0, MAX_SPEED),
                    10 => (0.0, 1.0),
                    // The slew must be > 0: "below" is 0 itself or negative.
                    11 => (by, f32::INFINITY),
                    _ => (-1.0, 1.0),
                };
                let value = non_finite(kind).unwrap_or(if kind == 3 { hi + by } else { lo - by });
                let value = if index == 11 && kind == 3 { 0.0 } else { value };
                *steering_input(&mut command.steering, index) = value;
                let input = INPUTS[index];
                Some(CommandError::Steering(if value.is_finite() {
                    SteeringError::OutOfRange(input)
                } else {
                    SteeringError::NotFinite(input)
                }))
            }
            Fault::Gait { index, kind, by } => {
                let mut offsets = command.gait.offsets();
                offsets[index] = non_finite(kind).unwrap_or(if kind == 3 { 1.0 + by } else { -by });
                command.gait = Gait::Custom(offsets);
                Some(CommandError::Gait)
            }
            Fault::Dt { kind, by } => {
                dt = non_finite(kind).unwrap_or(if kind == 3 { MAX_DT_S + by } else { -by });
                Some(CommandError::TimeStep)
            }
        };
        (command, dt, expected)
    }
}

// ---------------------------------------------------------------------------------------------
// Shared checks
// ---------------------------------------------------------------------------------------------

fn fail(message: String) -> TestCaseError {
    TestCaseError::fail(message)
}

/// The per-tick invariants every output must hold: joint commands within their servo's limits
/// and pulse range, and every `f32` finite.
fn check_output(config: &RobotConfig, out: &TickOutput) -> Result<(), TestCaseError> {
    check_joint_limits(config, out).map_err(|e| fail(format!("tick {}: {e}", out.tick)))?;
    if let Some(name) = first_non_finite(out) {
        return Err(fail(format!("tick {}: {name} is not finite", out.tick)));
    }
    Ok(())
}

/// The number of feet in stance.
fn stance_count(out: &TickOutput) -> usize {
    out.feet.iter().filter(|f| f.stance).count()
}

/// Signed angle from `a` to `b`, radians.
fn angle_between(a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    a.perp(b).atan2(a.dot(b))
}

/// Walks 2 s with constant steering `[forward, left, turn]` and checks every tick with
/// [`check_stance_feet_move_rigidly`]; returns the last output and how many stance feet moved.
fn walk_checking_rigid_stance(
    config: &RobotConfig,
    gait: Gait,
    [forward, left, turn]: [f32; 3],
    speed: f32,
    slew: f32,
    dt: f32,
) -> Result<(TickOutput, usize), TestCaseError> {
    let mut command = walk(gait, forward, left, turn);
    command.steering.speed_mps = speed;
    command.steering.slew_per_s = slew;
    let mut body = Body::new(*config).unwrap();
    let mut prev = body.tick(dt, &command);
    let mut moved = 0;
    for _ in 0..(2.0 / dt) as usize {
        let out = body.tick(dt, &command);
        moved += check_stance_feet_move_rigidly(config, &prev, &out)?;
        prev = out;
    }
    Ok((prev, moved))
}

/// Checks that every foot in stance at both `prev` and `out` moved by one rigid planar motion:
/// the same displacement when `out`'s steering asks for no turn, else the same rotation about
/// the turn centre of `step_motion` (so no stance foot slips against another). Returns how many
/// stance feet moved at all.
fn check_stance_feet_move_rigidly(
    config: &RobotConfig,
    prev: &TickOutput,
    out: &TickOutput,
) -> Result<usize, TestCaseError> {
    let motion = step_motion(config, &out.steering, neutral_radius(config));
    let both: Vec<(Vector2<f64>, Vector2<f64>)> = LegId::ALL
        .iter()
        .filter(|leg| prev.feet[leg.index()].stance && out.feet[leg.index()].stance)
        .map(|leg| {
            let i = leg.index();
            (
                prev.feet[i].target_in_footprint_m.xy().cast::<f64>(),
                out.feet[i].target_in_footprint_m.xy().cast::<f64>(),
            )
        })
        .collect();
    let Some((a0, b0)) = both.first().copied() else {
        return Ok(0);
    };
    match motion.center() {
        None => {
            let d0 = b0 - a0;
            for (a, b) in &both {
                let d = b - a;
                prop_assert!(
                    (d - d0).norm() < 1e-6,
                    "tick {}: stance feet moved by {:?} and {:?}",
                    out.tick,
                    d0,
                    d
                );
            }
            // The ground moves against the walking direction.
            let v = motion.translation_m.cast::<f64>();
            prop_assert!(d0.perp(&v).abs() < 1e-6 * v.norm().max(1e-3));
            prop_assert!(d0.dot(&v) <= 1e-9, "tick {}: {d0:?} along {v:?}", out.tick);
        }
        Some(c) => {
            let c = c.cast::<f64>();
            let theta = angle_between(&(a0 - c), &(b0 - c));
            // The feet turn opposite to the body.
            prop_assert!(
                theta * f64::from(motion.rotation_rad) <= 0.0,
                "tick {}: feet turned by {theta} for a yaw of {}",
                out.tick,
                motion.rotation_rad
            );
            let (s, co) = theta.sin_cos();
            for (a, b) in &both {
                let r = a - c;
                let predicted = c + Vector2::new(co * r.x - s * r.y, s * r.x + co * r.y);
                prop_assert!(
                    (b - predicted).norm() < 1e-5,
                    "tick {}: a stance foot at {:?} went to {:?}, not {:?} on the arc about {:?}",
                    out.tick,
                    a,
                    b,
                    predicted,
                    c
                );
            }
        }
    }
    Ok(both.iter().filter(|(a, b)| (b - a).norm() > 1e-9).count())
}

// ---------------------------------------------------------------------------------------------
// Kinematics
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(cases(4000))]

    /// IK of an FK'd pose recovers the pose, and FK of that IK returns the foot, on every leg.
    #[test]
    fn ik_inverts_fk_for_reachable_poses_of_every_leg(
        leg in any_leg(),
        coax in -0.6f32..0.6,
        femur in -1.0f32..1.0,
        tibia in -2.4f32..-0.15,
    ) {
        let g = SEED.geometry;
        let l = g.leg;
        // Keep the foot below the femur axis in the leg's plane (the IK's branch of the coax).
        prop_assume!(l.femur_m * femur.cos() + l.tibia_m * (femur + tibia).cos() > 0.01);
        let angles = JointAngles { coax, femur, tibia };
        let p = forward_kinematics(&g, leg, &angles).foot;
        let solved = inverse_kinematics(&g, leg, &p)
            .map_err(|e| fail(format!("{leg:?} {angles:?} -> {p:?}: {e}")))?;
        let q = forward_kinematics(&g, leg, &solved).foot;
        prop_assert!((q - p).norm() < 1e-5, "{leg:?}: {p:?} -> {solved:?} -> {q:?}");
        prop_assert!((solved.coax - coax).abs() < 1e-3, "{angles:?} vs {solved:?}");
        prop_assert!((solved.femur - femur).abs() < 1e-3, "{angles:?} vs {solved:?}");
        prop_assert!((solved.tibia - tibia).abs() < 1e-3, "{angles:?} vs {solved:?}");
    }

    /// Any target the IK accepts, FK puts the foot back on.
    #[test]
    fn fk_returns_every_target_the_ik_accepts(
        leg in any_leg(),
        x in -0.26f32..0.26,
        outward in -0.15f32..0.33,
        z in -0.33f32..0.15,
    ) {
        let g = SEED.geometry;
        let p = leg.coax_in_body(&g) + Vector3::new(x, leg.side() * outward, z);
        if let Ok(angles) = inverse_kinematics(&g, leg, &p) {
            let q = forward_kinematics(&g, leg, &angles).foot;
            prop_assert!((q - p).norm() < 1e-5, "{leg:?}: {p:?} -> {angles:?} -> {q:?}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Random command sequences
// ---------------------------------------------------------------------------------------------

/// Commands per random sequence, and sequences: 100,000 sequences of 5 commands each, every
/// one on a fresh body (from standing or from home) with a random robot configuration.
const STEPS_PER_SEQUENCE: usize = 5;
const SEQUENCES: u32 = 100_000;

/// Runs `steps` on a fresh body and checks every tick: the tick counter, the error (exactly
/// the one each fault must give, none for valid input), the command in force (an invalid one
/// leaves the last valid one), and [`check_output`].
fn check_sequence(
    config: RobotConfig,
    start_home: bool,
    steps: &[Step],
) -> Result<(), TestCaseError> {
    let mut body = if start_home {
        Body::at_home(config)
    } else {
        Body::new(config)
    }
    .unwrap();
    let mut last_valid = *body.command();
    let mut tick = 0;
    for (k, step) in steps.iter().enumerate() {
        let (command, dt, expected) = step.apply();
        if !matches!(
            expected,
            Some(CommandError::Steering(_) | CommandError::Gait)
        ) {
            last_valid = command;
        }
        for _ in 0..step.ticks {
            let out = body.tick(dt, &command);
            tick += 1;
            prop_assert_eq!(out.tick, tick);
            prop_assert_eq!(out.error, expected, "step {}: {:?}", k, step);
            prop_assert_eq!(*body.command(), last_valid, "step {}: {:?}", k, step);
            check_output(&config, &out).map_err(|e| fail(format!("step {k} {step:?}: {e}")))?;
        }
    }
    Ok(())
}

proptest! {
    // Shrinking a seed finds nothing simpler: report the failing seed as drawn.
    #![proptest_config(ProptestConfig { max_shrink_iters: 0, ..cases(SEQUENCES) })]

    /// Under 100,000 random command sequences (any steering, named gaits, Walk/Stand/Home, dt 1–20 ms,
    /// with NaN, infinite, out-of-range inputs, bad gaits and bad time steps mixed in) no tick
    /// panics, leaves a servo's limits or pulse range, or outputs a non-finite number; every
    /// invalid input is reported with the right error, valid ones with none, and an invalid
    /// command leaves the last valid one in force.
    #[test]
    fn random_command_sequences_keep_servo_limits_finite_outputs_and_report_invalid_input(
        config in any_config(),
        start_home in any::<bool>(),
        seed in any::<[u8; 16]>(),
    ) {
        let mut draw = Draw(TestRng::from_seed(RngAlgorithm::XorShift, &seed));
        let steps: Vec<Step> = (0..STEPS_PER_SEQUENCE).map(|_| draw.step()).collect();
        check_sequence(config, start_home, &steps)?;
    }
}

proptest! {
    #![proptest_config(cases(1000))]

    /// Under the planner, any sequence of walking commands (every direction and turn, any
    /// speed input, every named gait, stance 0.75 and 0.8, a new command every 0.5–3 s) keeps
    /// every joint within the planned fraction of its servo's no-load speed, tick to tick.
    #[test]
    fn the_planner_keeps_every_joint_within_its_speed_limit(
        stance in prop::sample::select(vec![0.75f32, 0.8]),
        commands in prop::collection::vec(
            (motion_input(), motion_input(), motion_input(), 0.0f32..=MAX_SPEED, any_gait(), 50usize..300),
            1..6,
        ),
    ) {
        let mut config = RobotConfig::PLANNED;
        config.gait.stance_fraction = stance;
        let mut body = Body::new(config).unwrap();
        let dt = 0.01;
        let mut last = body.tick(dt, &Command::STAND);
        for (forward, left, turn, speed_mps, gait, ticks) in commands {
            let mut command = Command::walk(forward, turn);
            command.steering.left = left;
            command.steering.speed_mps = speed_mps;
            command.gait = gait;
            for _ in 0..ticks {
                let out = body.tick(dt, &command);
                for leg in LegId::ALL {
                    for joint in Joint::ALL {
                        let kind = config.servo(leg, joint).kind;
                        let limit = config.limits.servo_speed_fraction * config.limits.no_load_rad_s(kind);
                        let speed = (out.joint(leg, joint).angle_rad - last.joint(leg, joint).angle_rad).abs() / dt;
                        prop_assert!(
                            speed <= limit * 1.02,
                            "{:?} {:?} at {:.2} rad/s, limit {:.2} ({:?}, tick {})",
                            leg, joint, speed, limit, out.state, out.tick
                        );
                    }
                }
                last = out;
            }
        }
    }
}

#[test]
fn a_zero_time_step_is_reported_as_an_invalid_time_step() {
    // `CommandError::TimeStep` is documented as "`dt` is not in `(0, MAX_DT_S]`"; 0 is not.
    let mut body = Body::new(SEED).unwrap();
    let out = body.tick(0.0, &Command::STAND);
    assert_eq!(out.error, Some(CommandError::TimeStep));
}

#[test]
fn invalid_time_steps_do_not_advance_the_gait() {
    let mut body = Body::new(SEED).unwrap();
    let command = walk(Gait::Walk, 1.0, 0.0, 0.0);
    for _ in 0..100 {
        body.tick(0.01, &command);
    }
    let before = body.tick(0.01, &command);
    assert_eq!(before.state, BodyState::Walking);
    for dt in [-0.01, f32::NAN, f32::INFINITY, MAX_DT_S * 1.01] {
        let out = body.tick(dt, &command);
        assert_eq!(out.error, Some(CommandError::TimeStep), "dt {dt}");
        assert_eq!(out.phase, before.phase, "dt {dt}");
        assert_eq!(out.feet, before.feet, "dt {dt}");
        assert_eq!(
            out.world_from_footprint, before.world_from_footprint,
            "dt {dt}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Slew
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(cases(256))]

    /// Each tick, every steering input changes by at most `slew_per_s · dt` (the speed by that
    /// fraction of its maximum); posture inputs (never forced to zero outside home moves) move
    /// toward their command at exactly that rate.
    #[test]
    fn slew_bounds_every_steering_input_change_per_tick(
        config in any_config(),
        steps in prop::collection::vec((any_command(), any_dt(), 1usize..12), 30),
    ) {
        let mut body = Body::new(config).unwrap();
        let mut prev = body.tick(0.01, &Command::STAND);
        for (command, dt, ticks) in steps {
            for _ in 0..ticks {
                let out = body.tick(dt, &command);
                let step = command.steering.slew_per_s * dt;
                let mut a = prev.steering;
                let mut b = out.steering;
                let mut goal = command.steering;
                for (i, input) in INPUTS.iter().enumerate().take(10) {
                    let scale = if i == 9 { config.gait.max_speed_mps } else { 1.0 };
                    let (was, now) = (*steering_input(&mut a, i), *steering_input(&mut b, i));
                    prop_assert!(
                        (now - was).abs() <= step * scale + 1e-6,
                        "input {:?} moved {} -> {} with slew {} and dt {}",
                        input, was, now, command.steering.slew_per_s, dt
                    );
                    let posture = (3..9).contains(&i);
                    if posture && !matches!(prev.state, BodyState::Home | BodyState::Moving) {
                        let g = *steering_input(&mut goal, i);
                        let expected = was + (g - was).clamp(-step, step);
                        prop_assert!(
                            (now - expected).abs() <= 1e-6,
                            "input {:?}: {} -> {}, expected {} toward {}",
                            input, was, now, expected, g
                        );
                    }
                }
                prev = out;
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Gait geometry and timing
// ---------------------------------------------------------------------------------------------

/// Straight walking inputs whose motion is not negligible.
fn straight_inputs() -> impl Strategy<Value = (f32, f32)> {
    (-1.0f32..=1.0, -1.0f32..=1.0).prop_filter("moving", |(f, l)| f.hypot(*l) > 0.05)
}

proptest! {
    #![proptest_config(cases(64))]

    /// With constant straight steering, all feet in stance at two consecutive ticks move by the
    /// same displacement, against the walking direction: none slips.
    #[test]
    fn stance_feet_never_slip_when_walking_straight(
        config in any_config(),
        gait in any_gait(),
        (forward, left) in straight_inputs(),
        speed in 0.05f32..=MAX_SPEED,
        slew in 0.5f32..1000.0,
        dt in any_dt(),
    ) {
        let (_, moved) = walk_checking_rigid_stance(&config, gait, [forward, left, 0.0], speed, slew, dt)?;
        prop_assert!(moved > 100, "only {} stance feet moved", moved);
    }

    /// With constant turning steering, all feet in stance at two consecutive ticks move on arcs
    /// about the one turn centre of `step_motion`, by the same angle: none slips.
    #[test]
    fn stance_feet_share_one_arc_centre_and_rate_when_turning(
        config in any_config(),
        gait in any_gait(),
        forward in motion_input(),
        left in motion_input(),
        turn in prop_oneof![-1.0f32..=-0.05, 0.05f32..=1.0],
        speed in 0.05f32..=MAX_SPEED,
        slew in 0.5f32..1000.0,
        dt in any_dt(),
    ) {
        let (last, moved) = walk_checking_rigid_stance(&config, gait, [forward, left, turn], speed, slew, dt)?;
        prop_assert_eq!(last.state, BodyState::Walking);
        prop_assert!(moved > 100, "only {} stance feet moved", moved);
    }

    /// While walking, each leg's phase is the global phase plus the gait's offset, a foot is in
    /// stance exactly while its phase ≤ the stance fraction, and the phase advances by
    /// dt / (stride / speed): the seed's timing (the planner's chooses its own cycle).
    #[test]
    fn leg_phases_follow_the_gait_table_and_the_cadence(
        config in seed_timed_config(),
        gait in any_gait(),
        (forward, left) in straight_inputs(),
        turn in -1.0f32..=1.0,
        speed in 0.05f32..=MAX_SPEED,
        dt in any_dt(),
    ) {
        let mut command = walk(gait, forward, left, turn);
        command.steering.speed_mps = speed;
        command.steering.slew_per_s = 1000.0;
        let stance = config.gait.stance_fraction;
        let mut body = Body::new(config).unwrap();
        let mut prev = body.tick(dt, &command);
        let mut walking_ticks = 0;
        let ticks = (3.0 / dt) as usize;
        for _ in 0..ticks {
            let out = body.tick(dt, &command);
            if out.state == BodyState::Walking {
                walking_ticks += 1;
                prop_assert_eq!(out.gait, gait);
                for leg in LegId::ALL {
                    let foot = &out.feet[leg.index()];
                    let expected = frac(out.phase + gait.offsets()[leg.index()]);
                    let d = (foot.phase - expected).abs();
                    prop_assert!(d.min(1.0 - d) < 1e-6, "{:?}: {} vs {}", leg, foot.phase, expected);
                    prop_assert_eq!(foot.stance, foot.phase <= stance, "{:?} at {}", leg, foot.phase);
                }
                if prev.state == BodyState::Walking {
                    let cycle_s = config.gait.stride_m / speed.max(0.1 * config.gait.max_speed_mps);
                    let advanced = frac(out.phase - prev.phase);
                    prop_assert!(
                        (advanced - dt / cycle_s).abs() < 1e-5,
                        "phase advanced {} for dt {} and a cycle of {} s", advanced, dt, cycle_s
                    );
                }
            }
            prev = out;
        }
        prop_assert!(walking_ticks > ticks / 2, "walked {} of {} ticks", walking_ticks, ticks);
    }
}

/// The fractional part, as the gait clock uses it.
fn frac(x: f32) -> f32 {
    let f = x - x.floor();
    if f >= 1.0 { 0.0 } else { f }
}

// ---------------------------------------------------------------------------------------------
// Continuity across start, stop, gait and mode changes
// ---------------------------------------------------------------------------------------------

/// The largest move of a foot target in one 1 ms tick: 8 m/s. The fastest motion the design
/// asks for is the COM compensation crossing a support diagonal (twice the 13 mm inset) in a
/// four-foot phase of 20 ms at the default cadence, about 2 m/s at the smoothstep's peak; a
/// discontinuity (a foot target snapping to a new place) moves centimetres in one tick.
const MAX_JUMP_M: f32 = 0.008;

/// The fastest continuous motion of a foot target `config` makes, m/s: the compensation
/// crossing above (about 2 m/s at its peak), or a swing at the top cadence — the stride in
/// (1 − stance fraction) of a cycle, its Bézier peaking at up to about three times that mean.
fn max_continuous_mps(config: &RobotConfig) -> f32 {
    let gait = &config.gait;
    let swing_s = (1.0 - gait.stance_fraction) * gait.stride_m / gait.max_speed_mps;
    (3.0 * gait.stride_m / swing_s).max(2.5)
}

/// Runs `segments` (command, seconds) from standing at dt = 1 ms and at dt = 0.5 ms and checks
/// that no foot target, in the footprint or the body frame, moves by more than [`MAX_JUMP_M`]
/// in a 1 ms tick, and that halving the tick halves the largest move (within 20 %, +0.1 mm) or
/// leaves it within [`max_continuous_mps`]: continuous motion scales with dt, a jump does not. Returns the (state, gait) pairs seen.
fn check_no_jumps(
    config: RobotConfig,
    segments: &[(Command, f32)],
) -> Result<Vec<(BodyState, Gait)>, TestCaseError> {
    let (coarse, detail, seen) = largest_move(config, segments, 0.001)?;
    prop_assert!(
        coarse <= MAX_JUMP_M,
        "largest move in one 1 ms tick: {}",
        detail
    );
    let (fine, fine_detail, _) = largest_move(config, segments, 0.0005)?;
    // The two runs take their transitions on different tick boundaries, so after a few of them
    // they are not the same trajectory: the fine run may reach a fast phase (a swing, a
    // compensation crossing) that the coarse one did not. A move within the design's fastest
    // continuous motion is therefore no jump either.
    prop_assert!(
        fine <= 0.6 * coarse + 1e-4 || fine <= max_continuous_mps(&config) * 0.0005,
        "halving the tick did not halve the largest move ({:.3} mm at 1 ms: {}; {:.3} mm at \
         0.5 ms: {})",
        coarse * 1000.0,
        detail,
        fine * 1000.0,
        fine_detail
    );
    Ok(seen)
}

/// The largest per-tick move (metres), where it happened, and the (state, gait) pairs seen.
type LargestMove = (f32, String, Vec<(BodyState, Gait)>);

/// The largest per-tick move of any foot target over `segments` at time step `dt`, with a
/// description of where it happened, and the (state, gait) pairs seen in order.
fn largest_move(
    config: RobotConfig,
    segments: &[(Command, f32)],
    dt: f32,
) -> Result<LargestMove, TestCaseError> {
    let mut body = Body::new(config).unwrap();
    let mut prev = body.tick(dt, &Command::STAND);
    let mut seen = vec![(prev.state, prev.gait)];
    let mut worst = (0.0f32, String::new());
    for (command, seconds) in segments {
        prop_assert!(command.mode != Mode::Home);
        for _ in 0..(seconds / dt).round() as usize {
            let out = body.tick(dt, command);
            check_output(&config, &out)?;
            for leg in LegId::ALL {
                let (a, b) = (&prev.feet[leg.index()], &out.feet[leg.index()]);
                let d_fp = (b.target_in_footprint_m - a.target_in_footprint_m).norm();
                let d_body = (b.target_m - a.target_m).norm();
                if d_fp.max(d_body) > worst.0 {
                    worst = (
                        d_fp.max(d_body),
                        format!(
                            "tick {} ({:?} -> {:?}, {:?} -> {:?}, phase {:.4}) {:?}: footprint \
                             target moved {:.2} mm, body-frame target {:.2} mm, body shift {:.2} mm",
                            out.tick,
                            prev.state,
                            out.state,
                            prev.gait,
                            out.gait,
                            out.phase,
                            leg,
                            d_fp * 1000.0,
                            d_body * 1000.0,
                            (out.compensation_m - prev.compensation_m).norm() * 1000.0
                        ),
                    );
                }
            }
            if seen.last() != Some(&(out.state, out.gait)) {
                seen.push((out.state, out.gait));
            }
            prev = out;
        }
    }
    Ok((worst.0, worst.1, seen))
}

#[test]
fn no_foot_target_jumps_across_start_stop_gait_and_mode_changes() {
    for config in [RobotConfig::SEED, RobotConfig::SEED_ORIGINAL] {
        let forward = |gait| walk(gait, 1.0, 0.0, 0.0);
        let segments = [
            (forward(Gait::Walk), 2.0),
            (walk(Gait::Walk, 0.0, 0.0, 0.0), 2.0), // stop
            (forward(Gait::Walk), 1.0),
            (forward(Gait::Trot), 2.5), // walk → trot while walking
            (walk(Gait::Bound, 0.5, 0.3, 0.5), 2.5),
            (walk(Gait::Pace, -0.5, 0.0, -0.5), 2.5),
            (walk(Gait::Canter, 0.7, -0.7, 0.0), 2.5),
            (walk(Gait::JackSparrow, 0.0, 0.0, 1.0), 2.5),
            (walk(Gait::Walk, 1.0, 0.0, 0.0), 2.5),
            (
                Command {
                    mode: Mode::Stand,
                    ..forward(Gait::Walk)
                },
                2.0,
            ),
            (forward(Gait::Walk), 2.0),
        ];
        let seen = check_no_jumps(config, &segments).unwrap_or_else(|e| panic!("{e}"));
        // The script really did start, stop and change gait.
        for gait in Gait::NAMED {
            assert!(
                seen.contains(&(BodyState::Walking, gait)),
                "{gait:?} never walked: {seen:?}"
            );
        }
        let stops = seen
            .windows(2)
            .filter(|w| w[0].0 == BodyState::Stopping && w[1].0 == BodyState::Standing)
            .count();
        assert!(stops >= 8, "{stops} stops: {seen:?}");
    }
}

#[test]
fn com_compensation_moves_foot_targets_continuously() {
    // The compensation shifts the body between support triangles; the body-frame foot targets
    // follow the shift, so a fast shift is a fast (servo-driven) lurch of every leg.
    let mut compensated_075 = RobotConfig::SEED;
    compensated_075.gait.stance_fraction = 0.75;
    let mut failures = Vec::new();
    for (config_name, config) in [
        ("stance 0.8", RobotConfig::SEED),
        ("stance 0.75", compensated_075),
    ] {
        for gait in [Gait::Walk, Gait::JackSparrow] {
            for (name, forward, left, turn) in STABILITY_CASES {
                let segments = [(walk(gait, forward, left, turn), 3.0)];
                if let Err(e) = check_no_jumps(config, &segments) {
                    failures.push(format!("{config_name} {gait:?} {name}: {e}"));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} cases: {failures:#?}",
        failures.len()
    );
}

proptest! {
    #![proptest_config(cases(16))]

    /// Random walks, stops, gait and mode changes at dt = 1 ms at up to the default speed with
    /// the slew at up to 8/s: no foot target jumps (see `check_no_jumps`).
    #[test]
    fn no_foot_target_jumps_in_random_walk_and_stand_sequences(
        config in any_config(),
        segments in prop::collection::vec(
            (
                any_gait(),
                prop_oneof![4 => Just(Mode::Walk), 1 => Just(Mode::Stand)],
                (motion_input(), motion_input(), motion_input()),
                (posture_input(), posture_input(), posture_input()),
                (0.05f32..=0.2, 1.0f32..=8.0),
                0.2f32..1.5,
            ),
            8,
        ),
    ) {
        let segments: Vec<(Command, f32)> = segments
            .into_iter()
            .map(|(gait, mode, (forward, left, turn), (height, roll, yaw), (speed, slew), t)| {
                let steering = Steering {
                    forward,
                    left,
                    turn,
                    height,
                    roll,
                    yaw,
                    speed_mps: speed,
                    slew_per_s: slew,
                    ..Steering::STAND
                };
                (Command { steering, gait, mode }, t)
            })
            .collect();
        check_no_jumps(config, &segments)?;
    }
}

// ---------------------------------------------------------------------------------------------
// Timed servo moves
// ---------------------------------------------------------------------------------------------

/// Servo degrees (before offset) of the walking position: the standing foot targets through IK
/// and each servo's calibration, within its limits.
fn walking_position_deg(config: &RobotConfig) -> [[f32; 3]; 4] {
    LegId::ALL.map(|leg| {
        let n = config.neutral_foot(leg);
        let foot = Vector3::new(n.x, n.y, -config.stand.height_m);
        let angles = inverse_kinematics(&config.geometry, leg, &foot).unwrap();
        quadwalk_core::Joint::ALL.map(|joint| {
            let s = config.servo(leg, joint);
            s.degrees_from_angle(angles.get(joint))
                .clamp(s.min_deg, s.max_deg)
        })
    })
}

fn home_position_deg(config: &RobotConfig) -> [[f32; 3]; 4] {
    LegId::ALL.map(|leg| quadwalk_core::Joint::ALL.map(|joint| config.servo(leg, joint).home_deg))
}

/// Drives `body` with `command` from its current state through one timed move from `from` to
/// `to` (servo degrees before offset) and checks the trapezoid: every joint command is the
/// calibration's command for a value between the ends, moving monotonically at no more than the
/// move speed; the body arrives in `end` within the planned duration plus one tick, and the
/// first tick after the move commands what the move ended on.
fn check_timed_move(
    body: &mut Body,
    command: &Command,
    dt: f32,
    (from, to): ([[f32; 3]; 4], [[f32; 3]; 4]),
    end: BodyState,
) -> Result<(), TestCaseError> {
    let config = *body.config();
    let speed = config.servo_move_speed_dps;
    let ramp = command.steering.ramp.clamp(0.0, 0.4);
    let largest = from
        .iter()
        .flatten()
        .zip(to.iter().flatten())
        .map(|(a, b)| (b - a).abs())
        .fold(0.0f32, f32::max);
    let duration = (largest / speed / (1.0 - ramp)).max(0.05);
    let mut out = body.tick(dt, command);
    prop_assert_eq!(out.state, BodyState::Moving);
    let mut last = from;
    let mut elapsed = 0.0f32;
    loop {
        check_output(&config, &out)?;
        let mut now = [[0.0f32; 3]; 4];
        for leg in LegId::ALL {
            for joint in quadwalk_core::Joint::ALL {
                let (i, j) = (leg.index(), joint.index());
                let s = config.servo(leg, joint);
                let cmd = *out.joint(leg, joint);
                let name = leg.joint_name(joint);
                let step_bound = speed * dt * 1.001 + 1e-3;
                if out.state != BodyState::Moving {
                    // The first tick after the move: no jump from where it ended.
                    let sent = s.command_degrees(last[i][j]).servo_deg;
                    prop_assert!(
                        (cmd.servo_deg - sent).abs() <= step_bound,
                        "{name}: the move ended at {sent} deg, {end:?} commands {}",
                        cmd.servo_deg
                    );
                    continue;
                }
                let value = cmd.servo_deg - s.offset_deg;
                prop_assert_eq!(cmd, s.command_degrees(value), "{}", name);
                let (a, b) = (from[i][j], to[i][j]);
                prop_assert!(
                    value >= a.min(b) - 1e-3 && value <= a.max(b) + 1e-3,
                    "{name}: {value} outside [{a}, {b}]"
                );
                prop_assert!(
                    (value - last[i][j]) * (b - a) >= -1e-3,
                    "{name}: moved back from {} to {value} on the way from {a} to {b}",
                    last[i][j]
                );
                prop_assert!(
                    (value - last[i][j]).abs() <= step_bound,
                    "{name}: jumped from {} to {value} in one tick of {dt} s",
                    last[i][j]
                );
                now[i][j] = value;
            }
        }
        if out.state != BodyState::Moving {
            // The arrival tick commands the end of the move.
            for leg in LegId::ALL {
                for joint in quadwalk_core::Joint::ALL {
                    let s = config.servo(leg, joint);
                    let value = out.joint(leg, joint).servo_deg - s.offset_deg;
                    let target = to[leg.index()][joint.index()];
                    prop_assert!(
                        (value - target).abs() < 1e-3,
                        "{}: arrived at {value}, not {target}",
                        leg.joint_name(joint)
                    );
                }
            }
            break;
        }
        last = now;
        prop_assert!(
            elapsed <= duration + dt + 1e-4,
            "still moving after {elapsed} s of a {duration} s move"
        );
        out = body.tick(dt, command);
        elapsed += dt;
    }
    prop_assert_eq!(out.state, end);
    prop_assert!(
        elapsed <= duration + dt + 1e-4,
        "arrived after {elapsed} s of a {duration} s move"
    );
    prop_assert!(
        elapsed + 1e-4 >= duration,
        "arrived after {elapsed} s of a {duration} s move"
    );
    Ok(())
}

proptest! {
    #![proptest_config(cases(64))]

    /// Home → walking position at boot and back home follow the trapezoid (see
    /// `check_timed_move`) for any ramp and time step.
    #[test]
    fn timed_servo_moves_follow_the_trapezoid_from_home_and_back(
        ramp in 0.0f32..=1.0,
        dt in any_dt(),
        forward in motion_input(),
    ) {
        let config = RobotConfig::SEED;
        let mut body = Body::at_home(config).unwrap();
        let mut command = walk(Gait::Walk, forward, 0.0, 0.0);
        command.steering.ramp = ramp;
        let home = home_position_deg(&config);
        let standing = walking_position_deg(&config);
        check_timed_move(&mut body, &command, dt, (home, standing), BodyState::Standing)?;
        // Bring it to a stand again (it may have started walking), then home.
        for _ in 0..(4.0 / dt) as usize {
            body.tick(dt, &walk(Gait::Walk, 0.0, 0.0, 0.0));
        }
        prop_assert_eq!(body.state(), BodyState::Standing);
        let mut home_cmd = quadwalk_tests::body::mode(Mode::Home);
        home_cmd.steering.ramp = ramp;
        check_timed_move(&mut body, &home_cmd, dt, (standing, home), BodyState::Home)?;
        let out = body.tick(dt, &home_cmd);
        prop_assert_eq!(out.state, BodyState::Home);
    }
}

#[test]
fn timed_move_from_home_ends_where_standing_begins_with_servo_offsets() {
    // Servo offsets (corrections) are applied after the limits (docs/design.md §4.7): the move to the
    // walking position must end on the very command the standing pose then sends.
    let mut config = RobotConfig::SEED;
    for leg in LegId::ALL {
        config.servos[leg.index()][0].offset_deg = 3.0;
        config.servos[leg.index()][1].offset_deg = 5.0;
        config.servos[leg.index()][2].offset_deg = -4.0;
    }
    let mut body = Body::at_home(config).unwrap();
    let ends = (home_position_deg(&config), walking_position_deg(&config));
    check_timed_move(&mut body, &Command::STAND, 0.01, ends, BodyState::Standing)
        .unwrap_or_else(|e| panic!("{e}"));
}

// ---------------------------------------------------------------------------------------------
// Stability
// ---------------------------------------------------------------------------------------------

/// The steering cases of the stability tests: (name, forward, left, turn).
const STABILITY_CASES: [(&str, f32, f32, f32); 12] = [
    ("forward", 1.0, 0.0, 0.0),
    ("backward", -1.0, 0.0, 0.0),
    ("left", 0.0, 1.0, 0.0),
    ("right", 0.0, -1.0, 0.0),
    ("diagonal forward-left", 0.7, 0.7, 0.0),
    ("diagonal backward-right", -0.7, -0.7, 0.0),
    ("forward turning left", 1.0, 0.0, 0.5),
    ("forward turning right", 1.0, 0.0, -0.5),
    ("forward turning hard left", 1.0, 0.0, 1.0),
    ("forward turning hard right", 1.0, 0.0, -1.0),
    ("turning in place left", 0.0, 0.0, 1.0),
    ("turning in place right", 0.0, 0.0, -1.0),
];

/// The smallest stability margin over every tick of: start from standing, walk `seconds` with
/// `command` at dt 10 ms, stop and stand 3 s. Also returns how many ticks had ≥ 1 foot in swing.
fn min_margin(config: RobotConfig, command: &Command, seconds: f32) -> (f32, usize) {
    let mut body = Body::new(config).unwrap();
    let stop = Command {
        mode: Mode::Stand,
        ..*command
    };
    let dt = 0.01;
    let walk_ticks = (seconds / dt) as usize;
    let mut min = f32::MAX;
    let mut swinging = 0;
    for k in 0..walk_ticks + 300 {
        let out = body.tick(dt, if k < walk_ticks { command } else { &stop });
        min = min.min(out.stability_margin_m);
        swinging += usize::from(stance_count(&out) < 4);
    }
    assert_eq!(body.state(), BodyState::Standing);
    (min, swinging)
}

/// The steering cases whose walk gait, `seconds` from standing, gets closer than `least_m` to
/// the edge of the support (their smallest margin, [`min_margin`]).
fn margin_failures(config: RobotConfig, seconds: f32, least_m: f32) -> Vec<String> {
    STABILITY_CASES
        .iter()
        .filter_map(|&(name, forward, left, turn)| {
            let (min, swinging) =
                min_margin(config, &walk(Gait::Walk, forward, left, turn), seconds);
            assert!(swinging > 100, "{name}: the feet hardly swung");
            (min < least_m).then(|| format!("{name}: min margin {min} m"))
        })
        .collect()
}

#[test]
fn walk_gait_keeps_ten_millimetres_of_margin_at_every_tick_with_stance_0_8() {
    let config = RobotConfig::SEED;
    assert_eq!(config.gait.stance_fraction, 0.8);
    assert!(config.gait.com_compensation);
    let failures = margin_failures(config, 6.0, 0.010);
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The planned walk (the default robot's timing) at stance 0.75 and 0.8, every steering case,
/// 12 s from standing (three cycles and more): the margin the core reports stays at least 5 mm
/// at every tick, the first cycle's hand-overs included. (Its feet still stand where the robot
/// stood: planned on the feet of the steady gait, the forward walk's second swing passed
/// 1.5 mm from the diagonal.)
#[test]
fn the_planned_walk_keeps_five_millimetres_of_margin_from_the_first_cycle_on() {
    for stance in [0.75, 0.8] {
        let mut config = RobotConfig::PLANNED;
        config.gait.stance_fraction = stance;
        let failures = margin_failures(config, 12.0, 0.005);
        assert!(failures.is_empty(), "stance {stance}: {failures:#?}");
    }
}

#[test]
fn walk_gait_with_stance_0_75_and_compensation_never_loses_more_than_a_millimetre() {
    let mut config = RobotConfig::SEED;
    config.gait.stance_fraction = 0.75;
    let failures = margin_failures(config, 6.0, -0.001);
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn without_compensation_the_walk_gait_at_stance_0_75_tips_outside_the_support() {
    let command = walk(Gait::Walk, 1.0, 0.0, 0.0);
    let (uncompensated, _) = min_margin(RobotConfig::SEED_ORIGINAL, &command, 6.0);
    let mut compensated_config = RobotConfig::SEED_ORIGINAL;
    compensated_config.gait.com_compensation = true;
    let (compensated, _) = min_margin(compensated_config, &command, 6.0);
    assert!(
        uncompensated < -0.001,
        "uncompensated min margin {uncompensated} m"
    );
    assert!(
        compensated >= -0.001,
        "compensated min margin {compensated} m"
    );
}

#[test]
fn trot_reports_a_non_positive_margin_while_two_feet_swing() {
    let mut body = Body::new(RobotConfig::SEED).unwrap();
    let command = walk(Gait::Trot, 1.0, 0.0, 0.0);
    let mut two_feet = 0;
    for _ in 0..600 {
        let out = body.tick(0.01, &command);
        if stance_count(&out) == 2 {
            two_feet += 1;
            assert_eq!(out.support.points().len(), 2, "tick {}", out.tick);
            assert!(
                out.stability_margin_m <= 0.0,
                "tick {}: margin {} with two feet down",
                out.tick,
                out.stability_margin_m
            );
        }
    }
    assert!(two_feet > 100, "only {two_feet} ticks with two feet down");
}

// ---------------------------------------------------------------------------------------------
// Turning and odometry
// ---------------------------------------------------------------------------------------------

/// Least-squares circle (Kåsa) through `points`: centre and radius.
fn fit_circle(points: &[Vector2<f64>]) -> (Vector2<f64>, f64) {
    // Minimise Σ (x² + y² + D·x + E·y + F)²: normal equations A·[D, E, F] = b.
    let mut a = [[0.0f64; 3]; 3];
    let mut b = [0.0f64; 3];
    for p in points {
        let row = [p.x, p.y, 1.0];
        let rhs = -(p.x * p.x + p.y * p.y);
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] += row[i] * row[j];
            }
            b[i] += row[i] * rhs;
        }
    }
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&a);
    let solve = |k: usize| {
        let mut m = a;
        for (row, rhs) in m.iter_mut().zip(b) {
            row[k] = rhs;
        }
        det(&m) / d
    };
    let (dd, ee, ff) = (solve(0), solve(1), solve(2));
    let centre = Vector2::new(-dd / 2.0, -ee / 2.0);
    (centre, (centre.norm_squared() - ff).sqrt())
}

#[test]
fn walking_with_a_turn_input_traces_a_circle_of_the_configured_radius() {
    let config = RobotConfig::SEED;
    let g = config.gait;
    for turn in [0.25f32, 0.5, 1.0, -0.5, -1.0] {
        let expected = f64::from(
            g.max_turn_radius_m - turn.abs() * (g.max_turn_radius_m - g.min_turn_radius_m),
        );
        let mut body = Body::new(config).unwrap();
        let command = walk(Gait::Walk, 1.0, 0.0, turn);
        let mut points = Vec::new();
        let mut yaw_total = 0.0f32;
        let mut last_yaw = 0.0f32;
        for k in 0..4000 {
            let out = body.tick(0.01, &command);
            let y = yaw(&out.world_from_footprint);
            let dy = yaw_step(last_yaw, y);
            yaw_total += dy;
            last_yaw = y;
            if k >= 100 && k % 10 == 0 {
                points.push(
                    out.world_from_footprint
                        .translation
                        .vector
                        .xy()
                        .cast::<f64>(),
                );
            }
        }
        let (centre, radius) = fit_circle(&points);
        assert!(
            ((radius - expected) / expected).abs() < 0.03,
            "turn {turn}: radius {radius} m, configured {expected} m"
        );
        // Starting at the origin heading +x: the centre lies on the y axis, on the turn's side.
        assert!(
            (centre.y - f64::from(turn.signum()) * expected).abs() < 0.05 * expected,
            "turn {turn}: centre {centre:?}"
        );
        assert!(
            centre.x.abs() < 0.05 * expected,
            "turn {turn}: centre {centre:?}"
        );
        assert!(
            yaw_total * turn.signum() > 0.5,
            "turn {turn}: yaw {yaw_total}"
        );
        // Every point really lies on that circle.
        for p in &points {
            let r = (p - centre).norm();
            assert!(
                (r - radius).abs() < 0.01 * expected,
                "turn {turn}: {p:?} at {r} m"
            );
        }
    }
}

#[test]
fn turning_in_place_keeps_the_body_in_place_while_the_yaw_grows() {
    for turn in [1.0f32, -1.0, 0.5] {
        let mut body = Body::new(RobotConfig::SEED).unwrap();
        let command = walk(Gait::Walk, 0.0, 0.0, turn);
        let mut yaw_total = 0.0f32;
        let mut last_yaw = 0.0f32;
        for _ in 0..1000 {
            let out = body.tick(0.01, &command);
            let y = yaw(&out.world_from_footprint);
            let dy = yaw_step(last_yaw, y);
            assert!(dy * turn >= -1e-6, "turn {turn}: the yaw went back by {dy}");
            yaw_total += dy;
            last_yaw = y;
            let p = out.world_from_footprint.translation.vector;
            assert!(p.norm() < 0.003, "turn {turn}: drifted to {p:?}");
        }
        assert!(
            yaw_total * turn.signum() > 2.0,
            "turn {turn}: yaw {yaw_total} in 10 s"
        );
    }
}
