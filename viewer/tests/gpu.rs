//! Offscreen rendering on a real wgpu device (Mesa's software Vulkan will do). Opt-in:
//! `cargo test -p quadwalk-viewer --test gpu -- --ignored`. They are `#[ignore]`d in plain
//! `cargo test`, which must pass on a machine with no GPU; `cargo xtask test` installs Mesa's
//! software Vulkan (llvmpipe) and runs them.
//!
//! `QUADWALK_DOCS_DIR=DIR` also writes the rendered PNGs there (the README's screenshots).
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a failed unwrap is a failed test

use quadwalk_core::{Body, Command, Mode, RobotConfig, Steering, TickOutput};
use quadwalk_viewer::render::batch::Rgba;
use quadwalk_viewer::ui::hud::HudInfo;
use quadwalk_viewer::ui::scene::{BodyView, Trails, color};
use quadwalk_viewer::ui::still::{self, StillRenderer};
use quadwalk_viewer::ui::telemetry::History;
use std::path::PathBuf;

fn docs_path(name: &str) -> Option<PathBuf> {
    std::env::var_os("QUADWALK_DOCS_DIR").map(|d| PathBuf::from(d).join(name))
}

/// A known pose: standing, body raised and rolled, after two seconds of ticks.
fn known_pose() -> TickOutput {
    let mut body = Body::new(RobotConfig::SEED).unwrap();
    let pose = Command {
        steering: Steering {
            height: 0.5,
            roll: 0.5,
            pitch: -0.3,
            ..Steering::STAND
        },
        mode: Mode::Stand,
        ..Command::STAND
    };
    let mut out = body.tick(0.01, &pose);
    for _ in 0..200 {
        out = body.tick(0.01, &pose);
    }
    out
}

fn distance(p: &image::Rgba<u8>, c: Rgba) -> f32 {
    (0..3)
        .map(|i| (f32::from(p[i]) / 255.0 - c[i]).abs())
        .fold(0.0, f32::max)
}

/// The pixels at every projected joint are the joint's colour (or, where a nearer segment
/// covers it, another of the robot's colours); the top of the image is background.
fn check_robot_pixels(image: &image::RgbaImage, out: &TickOutput, viewport: [f32; 4]) {
    let camera = still::camera_for(out);
    let view = BodyView::from(out);
    let robot_colors = [
        color::JOINT,
        color::JOINT_CLAMPED,
        color::LEG_LEFT,
        color::LEG_RIGHT,
        color::BODY,
        color::FOOT_STANCE,
        color::FOOT_SWING,
        color::COM,
        color::AXIS_X,
        color::AXIS_Y,
        color::AXIS_Z,
    ];
    let (vw, vh) = (viewport[2] as u32, viewport[3] as u32);
    let mut exact = 0;
    for leg in view.joints_in_world() {
        for (p, c) in leg {
            let [x, y] = camera
                .project(&p, vw, vh)
                .expect("joint in front of the camera");
            let (px, py) = ((viewport[0] + x) as u32, (viewport[1] + y) as u32);
            assert!(
                px < image.width() && py < image.height(),
                "joint off screen"
            );
            let pixel = image.get_pixel(px, py);
            if distance(pixel, c) < 0.03 {
                exact += 1;
            } else {
                assert!(
                    robot_colors.iter().any(|rc| distance(pixel, *rc) < 0.06),
                    "joint at ({px}, {py}) is {pixel:?}, not a robot colour"
                );
            }
        }
    }
    assert!(
        exact >= 9,
        "only {exact} of 12 joints show their own colour"
    );
    // Background elsewhere: above the horizon of the ground grid nothing is drawn.
    let band = (viewport[1] as u32)..(viewport[1] as u32 + vh / 20);
    for y in band {
        for x in (viewport[0] as u32..(viewport[0] + viewport[2]) as u32).step_by(7) {
            let pixel = image.get_pixel(x, y);
            assert!(
                distance(pixel, color::BACKGROUND) < 0.01,
                "({x}, {y}) is {pixel:?}, not background"
            );
        }
    }
    let background = image
        .pixels()
        .filter(|p| distance(p, color::BACKGROUND) < 0.01)
        .count();
    assert!(background * 2 > image.pixels().len(), "mostly background");
}

#[test]
#[ignore = "needs a Vulkan driver (apt mesa-vulkan-drivers): `cargo xtask test` runs it"]
fn offscreen_render_of_a_known_pose_puts_the_robot_where_its_joints_project() {
    let out = known_pose();
    let mut r = StillRenderer::new(640, 480).unwrap();
    let viewport = r.render(&out, &Trails::new(1), &still::camera_for(&out), None);
    assert_eq!(viewport, [0.0, 0.0, 640.0, 480.0]);
    let image = r.read().unwrap();
    if let Some(path) = docs_path("offscreen-pose.png") {
        still::save_png(&image, &path).unwrap();
    }
    check_robot_pixels(&image, &out, viewport);
}

#[test]
#[ignore = "needs a Vulkan driver (apt mesa-vulkan-drivers): `cargo xtask test` runs it"]
fn the_hud_renders_offscreen_and_leaves_the_robot_visible() {
    let out = known_pose();
    let mut history = History::new(5.0);
    history.push(0.0, &out);
    history.push(1.0, &out);
    let info = HudInfo::offscreen(&out, &history, (2.0, 100), "test", "off");
    let mut r = StillRenderer::new(1280, 720).unwrap();
    let camera = still::camera_for(&out);
    r.render(&out, &Trails::new(1), &camera, Some(&info));
    let viewport = r.render(&out, &Trails::new(1), &camera, Some(&info));
    assert!(viewport[0] > 200.0 && viewport[3] < 600.0, "{viewport:?}");
    let image = r.read().unwrap();
    // The HUD panel is not background.
    let panel = image.get_pixel(100, 100);
    assert!(distance(panel, color::BACKGROUND) > 0.005, "{panel:?}");
    check_robot_pixels(&image, &out, viewport);
}

#[test]
#[ignore = "needs a Vulkan driver (apt mesa-vulkan-drivers): `cargo xtask test` runs it"]
fn a_replay_of_a_headless_log_renders() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("s.toml");
    std::fs::write(
        &script,
        "duration = 4.0\n[[command]]\nt = 0.0\nsteer = { forward = 1.0, turn = 0.4 }\n",
    )
    .unwrap();
    let mcap = dir.path().join("run.mcap");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_quadwalk-viewer"))
        .args(["--headless", "--script"])
        .arg(&script)
        .arg("--mcap")
        .arg(&mcap)
        .status()
        .unwrap();
    assert!(status.success());
    let replay = quadwalk_viewer::logio::load_replay(&mcap, &RobotConfig::SEED).unwrap();
    assert_eq!(replay.frames.len(), 400);
    assert_eq!(replay.rate_hz, 100);
    let mut player = quadwalk_viewer::sources::replay::Player::new(replay.frames).unwrap();
    // The planned walk's top speed is 0.013 m/s: a second in, it has barely left.
    player.seek(3.5);
    let step = player.advance(0.0);
    let mut trails = Trails::new(400);
    for f in &player.frames()[step.frames] {
        trails.push(&BodyView::from(&f.out));
    }
    let out = player.current().out;
    assert!(out.world_from_body.translation.vector.x > 0.02, "it walked");
    let mut r = StillRenderer::new(640, 480).unwrap();
    let viewport = r.render(&out, &trails, &still::camera_for(&out), None);
    let image = r.read().unwrap();
    if let Some(path) = docs_path("offscreen-replay.png") {
        still::save_png(&image, &path).unwrap();
    }
    check_robot_pixels(&image, &out, viewport);
}

#[test]
#[ignore = "needs a Vulkan driver (apt mesa-vulkan-drivers): `cargo xtask test` runs it"]
fn a_headless_screenshot_is_a_png_of_the_asked_size() {
    let dir = tempfile::tempdir().unwrap();
    let png = docs_path("headless-hud.png").unwrap_or_else(|| dir.path().join("shot.png"));
    let mcap = dir.path().join("run.mcap");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_quadwalk-viewer"))
        .args([
            "--headless",
            "--script",
            concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/walk.toml"),
        ])
        .arg("--mcap")
        .arg(&mcap)
        .arg("--screenshot")
        .arg(&png)
        .args(["--width", "1280", "--height", "720"])
        .status()
        .unwrap();
    assert!(status.success());
    let image = image::open(&png).unwrap();
    assert_eq!((image.width(), image.height()), (1280, 720));
}
