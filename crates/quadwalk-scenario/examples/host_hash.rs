//! Runs the scenario on the host, open loop and then with the scripted IMU
//! ([`quadwalk_scenario::run_imu`]), on the seed's timing (`RobotConfig::SEED`) and then on the
//! planner's (`RobotConfig::PLANNED`, the default robot's), and prints the four
//! [`quadwalk_scenario::Summary`]s, the same lines the M7 harness prints (`harness/run.sh`
//! compares them). `--timeline` and `--trace` cover the seed's open-loop run only.
//!
//! `cargo run -p quadwalk-scenario --example host_hash [-- --timeline | --trace]`:
//! `--timeline` also prints every change of state or gait and every rejected command;
//! `--trace` prints one [`quadwalk_scenario::TraceLine`] per tick (as the M7 harness's `trace`
//! feature does).

use quadwalk_core::{Body, RobotConfig};
use std::process::ExitCode;

fn main() -> ExitCode {
    let timeline = std::env::args().any(|a| a == "--timeline");
    let trace = std::env::args().any(|a| a == "--trace");
    let mut body = match Body::new(RobotConfig::SEED) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("seed config rejected: {e:?}");
            return ExitCode::FAILURE;
        }
    };
    let mut imu_body = body.clone();
    let planned_body = match Body::new(RobotConfig::PLANNED) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("planned config rejected: {e:?}");
            return ExitCode::FAILURE;
        }
    };
    let rate = quadwalk_scenario::DEFAULT_RATE_HZ;
    let mut last = None;
    let mut last_error = None;
    let summary = quadwalk_scenario::run(&mut body, rate, |k, out| {
        if trace {
            println!("{}", quadwalk_scenario::TraceLine(k, out));
        }
        if !timeline {
            return;
        }
        let t = k as f32 / rate as f32;
        let now = (out.state, out.gait);
        if last != Some(now) {
            println!("# t={t:.2}s {} {}", out.state.name(), out.gait.name());
            last = Some(now);
        }
        if out.error != last_error {
            if let Some(e) = out.error {
                println!("# t={t:.2}s rejected: {e}");
            }
            last_error = out.error;
        }
    });
    let imu = summary
        .and_then(|s| quadwalk_scenario::run_imu(&mut imu_body, rate, |_, _| {}).map(|i| (s, i)));
    let planned = imu.and_then(|runs| {
        let p = quadwalk_scenario::run(&mut planned_body.clone(), rate, |_, _| {})?;
        let pi = quadwalk_scenario::run_imu(&mut planned_body.clone(), rate, |_, _| {})?;
        Ok((runs, p, pi))
    });
    match planned {
        Ok(((s, i), p, pi)) => {
            println!("{s}");
            println!("{i}");
            println!("{p}");
            println!("{pi}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}
