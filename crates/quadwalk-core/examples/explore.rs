use quadwalk_core::*;
fn main() {
    let args: Vec<f32> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    let (fwd, left, turn, stance, comp) = (args[0], args[1], args[2], args[3], args[4] > 0.5);
    let mut cfg = RobotConfig::SEED;
    cfg.gait.stance_fraction = stance;
    cfg.gait.com_compensation = comp;
    let mut body = Body::new(cfg).unwrap();
    let cmd = Command { steering: Steering { forward: fwd, left, turn, ..Steering::STAND }, ..Command::STAND };
    let mut min_margin = f32::MAX;
    let mut clamps = 0; let mut unreach = 0;
    let mut max_shift: f32 = 0.0;
    for t in 0..1000 {
        let out = body.tick(0.01, &cmd);
        if t > 0 { min_margin = min_margin.min(out.stability_margin_m); }
        for j in out.joints.iter().flatten() { if j.clamp.is_clamped() { clamps += 1; } }
        for f in &out.feet { if !f.reachable { unreach += 1; } }
        max_shift = max_shift.max(out.compensation_m.norm());
        if t % 5 == 0 && t < 120 || out.stability_margin_m < 0.0095 && t < 400 {
            println!("{t:4} {:?} ph {:.3} m {:.4} shift {:.4},{:.4} stance {:?}", out.state, out.phase, out.stability_margin_m, out.compensation_m.x, out.compensation_m.y, out.feet.map(|f| f.stance as u8));
        }
    }
    let out = body.tick(0.01, &cmd);
    println!("min margin {min_margin:.4} clamps {clamps} unreachable {unreach} max shift {max_shift:.4} odo {:?} speed {}", out.world_from_body.translation, out.ground_speed_mps);
}
