//! A recorder killed with SIGKILL mid-run leaves a file that `LogReader::recover` reads up to the
//! last flush.
//!
//! The test re-runs its own test binary with `QUADWALK_LOG_RECORD_FOREVER` set, which turns
//! `record_forever_child` (a no-op otherwise) into a recorder that never stops and reports each
//! closed chunk on stdout; the parent kills it once at least two chunks are on disk.

mod common;

use common::{PERIOD_NS, command_at, robot};
use quadwalk_core::{Body, RobotConfig};
use quadwalk_log::{LogError, LogReader, Recorder};
use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const CHILD_ENV: &str = "QUADWALK_LOG_RECORD_FOREVER";

/// The child: records forever at 100 Hz of simulated time, twice as fast as real time, and
/// prints `flushed N` each time the writer thread has put the chunk ending at tick N on disk.
#[test]
fn record_forever_child() {
    let Some(path) = std::env::var_os(CHILD_ENV) else {
        return;
    };
    let mut rec = Recorder::create(&path, &robot(), &RobotConfig::SEED).unwrap();
    let mut body = Body::new(RobotConfig::SEED).unwrap();
    let mut reported = None;
    let mut last_command = None;
    let mut stdout = std::io::stdout();
    for tick in 1u64.. {
        let command = command_at(((tick - 1) as f32 * 0.01) % 6.0);
        if last_command != Some(command) {
            rec.record_command(tick * PERIOD_NS, &command).unwrap();
            last_command = Some(command);
        }
        let out = body.tick(0.01, &command);
        rec.record_tick(tick * PERIOD_NS, &out).unwrap();
        if let Some(flushed) = rec.last_flushed_tick().filter(|t| Some(*t) != reported) {
            reported = Some(flushed);
            writeln!(stdout, "flushed {flushed}").unwrap();
            stdout.flush().unwrap();
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_killed_recorder_leaves_every_flushed_tick() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("killed.mcap");
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "record_forever_child",
            "--exact",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_ENV, &path)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = mpsc::channel();
    let lines = std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if let Some(n) = line.strip_prefix("flushed ")
                && tx.send(n.trim().parse::<u64>().unwrap()).is_err()
            {
                break;
            }
        }
    });

    let start = Instant::now();
    let mut flushed = Vec::new();
    while start.elapsed() < Duration::from_millis(2500) || flushed.len() < 2 {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "the child flushed {flushed:?} in two minutes"
        );
        match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(n) => flushed.push(n),
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                panic!("the child exited: {:?}", child.wait())
            }
        }
    }
    child.kill().unwrap(); // SIGKILL: no destructor, no finish.
    let status = child.wait().unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(status.signal(), Some(9), "{status:?}");
    }
    #[cfg(not(unix))]
    assert!(!status.success());
    // Chunks reported between the last read and the kill are on disk too.
    lines.join().unwrap();
    flushed.extend(rx.try_iter());
    let last_flushed = *flushed.last().unwrap();

    let err = LogReader::open(&path).unwrap_err();
    assert!(matches!(err, LogError::Truncated { .. }), "{err}");
    let log = LogReader::recover(&path).unwrap();
    assert!(!log.is_complete());
    let ticks: Vec<_> = log.ticks().collect::<Result<_, _>>().unwrap();
    assert!(
        ticks.len() as u64 >= last_flushed,
        "recovered {} ticks, {last_flushed} were flushed",
        ticks.len()
    );
    println!(
        "chunks reported flushed up to tick {last_flushed} ({} chunks); recovered {} ticks",
        flushed.len(),
        ticks.len()
    );
    for (i, tick) in ticks.iter().enumerate() {
        let n = i as u64 + 1;
        assert_eq!(tick.joint_commands.tick, n);
        assert_eq!(tick.body_state.tick, n);
        assert_eq!(tick.time_ns, n * PERIOD_NS);
    }
    assert_eq!(log.robot().urdf, common::URDF);
    assert!(log.commands().count() >= 1);
}
