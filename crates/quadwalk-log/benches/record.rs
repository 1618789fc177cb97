//! Recording cost and file size.
//!
//! `cargo bench -p quadwalk-log --bench record` first prints, per zstd level, the size of 60 s
//! of simulated walking at 100 Hz scaled to an hour and the CPU time per tick of the calling
//! thread and of the writer thread; then criterion measures `Recorder::record_tick` (all
//! channels of one tick: `/joint_commands`, `/body_state`, `/tf`), amortised over whole runs:
//! - `record/tick`: the caller's time (serialising and queueing), with a queue long enough
//!   that it never waits for the writer;
//! - `record/tick_with_writer`: until the writer thread has compressed and written every chunk
//!   (the throughput of both threads together; on two busy cores they compete).
//!
//! Targets: ≤ 2 µs per message (3 messages per tick) and ≤ 25 MB per hour.

use criterion::{Criterion, Throughput, criterion_group};
use quadwalk_core::{Body, Command, Gait, Mode, RobotConfig, Steering, TickOutput};
use quadwalk_log::{Recorder, RecorderOptions, RobotInfo};
use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

const ROBOT: RobotInfo<'static> = RobotInfo {
    name: "bench",
    urdf: "<robot name=\"bench\"/>",
    calibration: "",
    software_version: "bench",
};

/// Messages per tick: `/joint_commands`, `/body_state`, `/tf`.
const MESSAGES_PER_TICK: f64 = 3.0;

/// `seconds` of walking at 100 Hz: 20 s each of walking straight, walking while turning and
/// trotting while turning.
fn walking(seconds: u64) -> Vec<TickOutput> {
    let Ok(mut body) = Body::new(RobotConfig::SEED) else {
        panic!("the seed robot is valid");
    };
    (0..seconds * 100)
        .map(|i| {
            let (gait, forward, turn) = match (i / 2000) % 3 {
                0 => (Gait::Walk, 1.0, 0.0),
                1 => (Gait::Walk, 0.6, 0.5),
                _ => (Gait::Trot, 0.8, -0.3),
            };
            let command = Command {
                steering: Steering {
                    forward,
                    turn,
                    speed_mps: 0.2,
                    ..Steering::STAND
                },
                gait,
                mode: Mode::Walk,
            };
            body.tick(0.01, &command)
        })
        .collect()
}

fn create(path: &Path, options: RecorderOptions) -> Recorder {
    match Recorder::create_with_options(path, &ROBOT, &RobotConfig::SEED, options) {
        Ok(rec) => rec,
        Err(e) => panic!("{e}"),
    }
}

fn record(rec: &mut Recorder, ticks: &[TickOutput]) {
    for (i, out) in ticks.iter().enumerate() {
        if let Err(e) = rec.record_tick((i as u64 + 1) * 10_000_000, black_box(out)) {
            panic!("{e}");
        }
    }
}

fn flush(rec: &mut Recorder) {
    if let Err(e) = rec.flush() {
        panic!("{e}");
    }
}

fn finish(mut rec: Recorder) {
    if let Err(e) = rec.finish() {
        panic!("{e}");
    }
}

/// CPU time a thread has run, nanoseconds (Linux; 0 elsewhere).
fn thread_cpu_ns(task: &str) -> u64 {
    std::fs::read_to_string(format!("{task}/schedstat"))
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

/// The writer thread's CPU time so far.
fn writer_cpu_ns() -> u64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return 0;
    };
    tasks
        .flatten()
        .filter(|t| {
            std::fs::read_to_string(t.path().join("comm")).is_ok_and(|c| c.trim() == "quadwalk-log")
        })
        .map(|t| thread_cpu_ns(&t.path().display().to_string()))
        .sum()
}

fn report(ticks: &[TickOutput], zstd_level: u32) {
    let Ok(dir) = tempfile::tempdir() else {
        panic!("no temp dir");
    };
    let path = dir.path().join("walk.mcap");
    let options = RecorderOptions {
        zstd_level,
        ..RecorderOptions::default()
    };
    let mut rec = create(&path, options);
    let n = ticks.len() as f64;
    let (cpu0, wall0) = (thread_cpu_ns("/proc/thread-self"), Instant::now());
    record(&mut rec, ticks);
    let caller = (thread_cpu_ns("/proc/thread-self") - cpu0) as f64 / n;
    flush(&mut rec);
    let wall = wall0.elapsed().as_secs_f64() * 1e9 / n;
    let writer = writer_cpu_ns() as f64 / n;
    finish(rec);
    let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0) as f64;
    println!(
        "zstd {zstd_level}: {:.0} B per tick, {:.1} MB per hour at 100 Hz; CPU per tick: caller \
         {caller:.0} ns ({:.0} ns per message), writer thread {writer:.0} ns; wall {wall:.0} ns",
        bytes / n,
        bytes / n * 360_000.0 / 1e6,
        caller / MESSAGES_PER_TICK,
    );
}

fn record_tick(c: &mut Criterion) {
    let ticks = walking(60);
    let Ok(dir) = tempfile::tempdir() else {
        panic!("no temp dir");
    };
    let path = dir.path().join("bench.mcap");
    let mut group = c.benchmark_group("record");
    group.throughput(Throughput::Elements(1));
    group.sample_size(20);
    group.measurement_time(Duration::from_secs(10));
    let runs = |iters: u64, wait_for_writer: bool| {
        let mut total = Duration::ZERO;
        let mut left = iters as usize;
        while left > 0 {
            let n = left.min(ticks.len());
            let options = RecorderOptions {
                queue_batches: if wait_for_writer { 32 } else { 4096 },
                ..RecorderOptions::default()
            };
            let mut rec = create(&path, options);
            let start = Instant::now();
            record(&mut rec, &ticks[..n]);
            if wait_for_writer {
                flush(&mut rec);
            }
            total += start.elapsed();
            finish(rec);
            left -= n;
        }
        total
    };
    group.bench_function("tick", |b| b.iter_custom(|iters| runs(iters, false)));
    group.bench_function("tick_with_writer", |b| {
        b.iter_custom(|iters| runs(iters, true))
    });
    group.finish();
}

criterion_group!(benches, record_tick);

fn main() {
    let ticks = walking(60);
    for level in [1, 3, 6, 9] {
        report(&ticks, level);
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
