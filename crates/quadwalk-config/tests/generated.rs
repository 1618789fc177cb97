//! The generated `const` is the configuration quadwalk-model loads from the same files.
#![allow(clippy::expect_used)]

use quadwalk_model::Robot;

fn expected() -> Robot {
    match option_env!("QUADWALK_ROBOT_DIR") {
        Some(dir) => Robot::load(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(dir))
            .expect("the robot directory loads"),
        None => Robot::try_default_robot().expect("the default robot loads"),
    }
}

#[test]
fn robot_equals_the_default_robot() {
    let robot = expected();
    assert_eq!(quadwalk_config::ROBOT, robot.config);
    // Bit for bit: Debug tells -0.0 from 0.0 and prints every f32 exactly.
    assert_eq!(
        format!("{:?}", quadwalk_config::ROBOT),
        format!("{:?}", robot.config)
    );
    if option_env!("QUADWALK_ROBOT_DIR").is_none() {
        assert_eq!(quadwalk_config::ROBOT, Robot::default_robot().config);
    }
}

#[test]
fn robot_is_valid() {
    assert_eq!(quadwalk_config::ROBOT.validate(), Ok(()));
}
