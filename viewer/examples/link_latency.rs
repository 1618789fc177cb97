//! The link's round trip and telemetry rate against the virtual robot on a pseudo-terminal:
//! `cargo run --release -p quadwalk-viewer --example link_latency`. Prints the median and 90th
//! percentile ping round trip (the robot answers at its next control step, so up to one
//! 10 ms period of it is the robot's schedule, not the link) and the telemetry frames per second.
#![allow(clippy::unwrap_used, clippy::expect_used)] // a measurement program: fail loudly

use quadwalk_link::Report;
use quadwalk_viewer::sources::link::{LinkEvent, Port, RobotLink};
use quadwalk_virtual::{Options, VirtualRobot};
use std::time::{Duration, Instant};

fn main() {
    let robot = VirtualRobot::spawn(Options::default()).expect("a virtual robot");
    let mut link = RobotLink::connect(Port::parse(&robot.endpoint().port_name()));
    let (mut rtts_ms, mut telemetry, mut bytes_hint) = (Vec::new(), 0u32, 0usize);
    // Let it boot, then measure for 10 s: a ping every 50 ms.
    std::thread::sleep(Duration::from_secs(3));
    link.poll();
    let t0 = Instant::now();
    let mut next_ping = t0;
    while t0.elapsed() < Duration::from_secs(10) {
        if Instant::now() >= next_ping {
            link.ping();
            next_ping += Duration::from_millis(50);
        }
        if let Some(event) = link.wait(Duration::from_millis(5)) {
            match event {
                LinkEvent::Report(Report::Pong { host_time_us, .. }) => {
                    rtts_ms.push((link.host_time_us() - host_time_us) as f64 / 1e3);
                }
                LinkEvent::Report(Report::Telemetry(t)) => {
                    telemetry += 1;
                    let mut buf = [0u8; quadwalk_link::MAX_FRAME];
                    bytes_hint = bytes_hint.max(
                        quadwalk_link::encode(&Report::Telemetry(t), &mut buf)
                            .map_or(0, <[u8]>::len),
                    );
                }
                _ => {}
            }
        }
    }
    let seconds = t0.elapsed().as_secs_f64();
    robot.stop().expect("the robot stops");
    rtts_ms.sort_by(f64::total_cmp);
    let at = |q: f64| rtts_ms[((rtts_ms.len() - 1) as f64 * q) as usize];
    println!(
        "{} pings: round trip median {:.2} ms, p90 {:.2} ms; telemetry {:.1} frames/s, largest frame {} B ({:.1} KB/s)",
        rtts_ms.len(),
        at(0.5),
        at(0.9),
        f64::from(telemetry) / seconds,
        bytes_hint,
        f64::from(telemetry) / seconds * bytes_hint as f64 / 1e3
    );
}
