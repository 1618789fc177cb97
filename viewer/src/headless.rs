//! Headless runs: a script ticks the body as fast as the CPU allows, every tick goes to the
//! MCAP log, and nothing touches a GPU unless a screenshot is asked for. Served to Foxglove
//! (`--foxglove`), a run goes at the script's own pace instead, tick `k` at `k / rate` seconds
//! after the start, so that it can be watched. Also the offscreen frame-time benchmark
//! (`--headless --bench-frames N`).

use crate::logio::{self, LogRobot};
use crate::script::Script;
use crate::sources::physics::{self, PhysicsSim};
use crate::sources::sim::{self as sim_clock, Sim};
use crate::ui::hud::HudInfo;
use crate::ui::scene::{BodyView, Trails};
use crate::ui::still::{self, StillRenderer};
use crate::ui::telemetry::History;
use quadwalk_core::{Command, Steering, TickOutput};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// A headless run's settings.
pub struct HeadlessRun<'a> {
    /// The parsed script.
    pub script: &'a Script,
    /// Its file name (for the HUD).
    pub script_name: String,
    /// Control rate, Hz.
    pub rate_hz: u32,
    /// Where the log goes.
    pub mcap: &'a Path,
    /// The robot, for the log's metadata.
    pub robot: &'a LogRobot,
    /// Screenshot of the last tick, and its size.
    pub screenshot: Option<(PathBuf, [u32; 2])>,
    /// Leave the HUD out of the screenshot.
    pub no_hud: bool,
    /// Set by Ctrl-C: stop early, finish the log.
    pub stop: &'a AtomicBool,
    /// Run on the physics simulation of this robot (its configuration replaced by the
    /// script's), the core's pulses driving the simulated servos; with its IMU feeding the
    /// balance (true) or open loop.
    pub physics: Option<(&'a quadwalk_model::Robot, bool)>,
}

/// Where the ticks come from: the core alone, or the core driving the physics.
enum Stepper {
    Kinematic(Box<Sim>),
    Physics(Box<PhysicsSim>),
}

impl Stepper {
    fn step(&mut self, command: &Command) -> TickOutput {
        match self {
            Stepper::Kinematic(sim) => *sim.step(command),
            Stepper::Physics(p) => *p.step(command),
        }
    }

    fn last(&self) -> &TickOutput {
        match self {
            Stepper::Kinematic(sim) => sim.last(),
            Stepper::Physics(p) => p.last(),
        }
    }
}

/// What a headless run did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Summary {
    /// Ticks run (and logged).
    pub ticks: u64,
    /// Ticks the script asked for.
    pub planned: u64,
    /// Distance of the body from where it started, metres.
    pub distance_m: f32,
    /// Wall time, seconds.
    pub wall_s: f64,
    /// On the physics: the run's verdict (also in the log's `/physics/verdict`).
    pub verdict: Option<quadwalk_physics::Verdict>,
}

/// Runs a script headless.
pub fn run(run: &HeadlessRun<'_>) -> Result<Summary, crate::Error> {
    run_live(run, None)
}

/// Runs a script headless; with `live`, also serves every tick to Foxglove, in real time (tick
/// `k` at `k / rate` seconds after the start).
pub fn run_live(
    run: &HeadlessRun<'_>,
    live: Option<logio::LiveLog>,
) -> Result<Summary, crate::Error> {
    let script = run.script;
    let (mut stepper, mut log) = match run.physics {
        None => (
            Stepper::Kinematic(Box::new(Sim::new(script.config, run.rate_hz)?)),
            logio::TickLog::create(run.mcap, run.robot, &script.config)?,
        ),
        Some((robot, imu)) => {
            let mut robot = robot.clone();
            robot.config = script.config;
            let params = physics::params(script.world.as_ref());
            let p = PhysicsSim::new(&robot, params, imu, run.rate_hz)?;
            (
                Stepper::Physics(Box::new(p)),
                logio::TickLog::create_physics(run.mcap, run.robot, &script.config)?,
            )
        }
    };
    let paced = live.is_some();
    log.serve(live);
    let planned = script.ticks(run.rate_hz);
    let bar = if std::io::stderr().is_terminal() {
        let bar = indicatif::ProgressBar::new(planned);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} ticks  {elapsed} (eta {eta})",
        ) {
            bar.set_style(style);
        }
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
    let wants_picture = run.screenshot.is_some();
    let mut trails = Trails::new(400);
    let mut history = History::new(10.0);
    let start = stepper.last().world_from_body.translation.vector;
    let time_ns = |tick| sim_clock::tick_time_ns(tick, run.rate_hz);
    let started = Instant::now();
    let mut ticks = 0;
    for i in 0..planned {
        if run.stop.load(Ordering::Relaxed) {
            break;
        }
        let t_s = i as f64 / f64::from(run.rate_hz);
        if paced {
            let due = started + Duration::from_secs_f64((i + 1) as f64 / f64::from(run.rate_hz));
            std::thread::sleep(due.saturating_duration_since(Instant::now()));
        }
        let command = script.command_at(t_s);
        let out = stepper.step(&command);
        log.record(time_ns(out.tick), &command, &out)?;
        if let Stepper::Physics(p) = &stepper {
            let (sample, status) = p.imu();
            log.record_imu(time_ns(out.tick), out.tick, sample.as_ref(), status)?;
            log.record_physics(time_ns(out.tick), &p.state_message())?;
        }
        if wants_picture {
            trails.push(&BodyView::from(&out));
            history.push(sim_clock::tick_time_s(out.tick, run.rate_hz), &out);
        }
        ticks += 1;
        if ticks % 256 == 0 {
            bar.set_position(ticks);
        }
    }
    bar.finish_and_clear();
    let out = *stepper.last();
    let verdict = match &stepper {
        Stepper::Kinematic(_) => None,
        Stepper::Physics(p) => {
            let verdict = p.verdict();
            log.record_verdict(time_ns(out.tick), &physics::verdict_message(&verdict))?;
            Some(verdict)
        }
    };
    log.finish()?;
    let time_s = sim_clock::tick_time_s(out.tick, run.rate_hz);
    if let Some((path, size)) = &run.screenshot {
        let log_line = format!("wrote {}", run.mcap.display());
        let source = format!("script {}", run.script_name);
        let info = HudInfo::offscreen(&out, &history, (time_s, run.rate_hz), &source, &log_line);
        let hud = if run.no_hud { None } else { Some(&info) };
        still::screenshot(path, *size, &out, &trails, hud)?;
    }
    Ok(Summary {
        ticks,
        planned,
        distance_m: (out.world_from_body.translation.vector - start).xy().norm(),
        wall_s: started.elapsed().as_secs_f64(),
        verdict,
    })
}

/// The median of `samples` (sorted in place); 0 when empty.
pub fn median(samples: &mut [f64]) -> f64 {
    if samples.is_empty() {
        return 0.0;
    }
    samples.sort_by(f64::total_cmp);
    let n = samples.len();
    if n % 2 == 1 {
        samples[n / 2]
    } else {
        0.5 * (samples[n / 2 - 1] + samples[n / 2])
    }
}

/// Offscreen benchmark: `frames` frames of a walking robot at `size`, each rendered (with the
/// HUD unless `no_hud`, redrawn every `hud_every` frames and composited from its layer in
/// between) and read back. Returns the report line.
pub fn bench(
    config: quadwalk_core::RobotConfig,
    rate_hz: u32,
    frames: u32,
    size: [u32; 2],
    no_hud: bool,
    hud_every: u32,
) -> Result<String, crate::Error> {
    let mut sim = Sim::new(config, rate_hz)?;
    let mut r = StillRenderer::new(size[0], size[1])?;
    let walk = Command {
        steering: Steering {
            forward: 1.0,
            turn: 0.3,
            ..Steering::STAND
        },
        ..Command::STAND
    };
    let mut trails = Trails::new(400);
    let mut history = History::new(10.0);
    let mut samples = Vec::with_capacity(frames as usize);
    let mut hud_samples = Vec::with_capacity(frames as usize);
    let warmup = 5;
    for frame in 0..frames + warmup {
        let t0 = Instant::now();
        // One 60 Hz frame of simulated time.
        sim.advance(1.0 / 60.0, &walk, |out| {
            trails.push(&BodyView::from(out));
        });
        let out = *sim.last();
        history.push(sim.time_s(), &out);
        let info = HudInfo::offscreen(&out, &history, (sim.time_s(), rate_hz), "bench", "off");
        let camera = still::camera_for(&out);
        let refresh = frame % hud_every.max(1) == 0;
        r.render_with(
            &out,
            &trails,
            &camera,
            if no_hud { None } else { Some(&info) },
            refresh,
        );
        let image = r.read()?;
        std::hint::black_box(&image);
        if frame >= warmup {
            samples.push(t0.elapsed().as_secs_f64() * 1e3);
            hud_samples.push(r.hud_cpu_ms());
        }
    }
    let mean = samples.iter().sum::<f64>() / samples.len().max(1) as f64;
    let med = median(&mut samples);
    let p90 = samples
        .get((samples.len() * 9 / 10).min(samples.len().saturating_sub(1)))
        .copied()
        .unwrap_or(0.0);
    let hud_med = median(&mut hud_samples);
    Ok(format!(
        "offscreen {}x{} hud {}: {} frames, median {med:.2} ms, mean {mean:.2} ms, p90 {p90:.2} ms (render + readback; HUD layout+tessellation median {hud_med:.2} ms of it) on {}",
        size[0],
        size[1],
        if no_hud {
            "off".to_owned()
        } else if hud_every <= 1 {
            "on, redrawn every frame".to_owned()
        } else {
            format!("on, redrawn every {hud_every} frames")
        },
        samples.len(),
        r.gpu().describe()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians() {
        assert_eq!(median(&mut []), 0.0);
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
    }
}
