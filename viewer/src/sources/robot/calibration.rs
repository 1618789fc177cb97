//! Calibration from the HUD: move one servo at a time and note where its home, zero and limits
//! are, then write them into `calibration.toml` (the calibration guide of quadwalk-model's
//! README: centre → zero → limits → home).

use crate::Error;
use egui::RichText;
use quadwalk_core::{Joint, LegId, RobotConfig};
use quadwalk_link::Request;
use std::path::Path;

/// Calibration from the HUD: move one servo at a time and note where its home,
/// zero and limits are, then write them into `calibration.toml`.
#[derive(Clone, Debug)]
pub struct Calibration {
    /// The servo being moved.
    pub leg: LegId,
    /// Its joint.
    pub joint: Joint,
    /// Where the slider is, servo degrees.
    pub servo_deg: f32,
    /// What was found, per servo.
    pub found: [[quadwalk_model::ServoEdit; 3]; 4],
    /// The last outcome, for the HUD.
    pub status: String,
    sent_deg: Option<(LegId, Joint, f32)>,
    /// The save button was pressed.
    pub save_requested: bool,
    /// The "leave calibration" button was pressed.
    pub leave_requested: bool,
    /// Servo moves are sent (from the first "move" until "done").
    pub moving: bool,
}

impl Default for Calibration {
    fn default() -> Self {
        Calibration {
            leg: LegId::LeftFront,
            joint: Joint::Coax,
            servo_deg: 135.0,
            found: [[quadwalk_model::ServoEdit::default(); 3]; 4],
            status: String::new(),
            sent_deg: None,
            save_requested: false,
            leave_requested: false,
            moving: false,
        }
    }
}

/// A calibration field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// `home`.
    Home,
    /// `zero`.
    Zero,
    /// `min`.
    Min,
    /// `max`.
    Max,
}

impl Calibration {
    /// Notes the slider's degrees as `field` of the selected servo.
    pub fn set(&mut self, field: Field) {
        let e = &mut self.found[self.leg.index()][self.joint.index()];
        let v = Some(self.servo_deg);
        match field {
            Field::Home => e.home = v,
            Field::Zero => e.zero = v,
            Field::Min => e.min = v,
            Field::Max => e.max = v,
        }
    }

    /// The servo move to send, while moving, when the slider or the servo changed since the
    /// last one.
    pub fn move_to_send(&mut self) -> Option<Request> {
        if !self.moving {
            return None;
        }
        let now = (self.leg, self.joint, self.servo_deg);
        if self.sent_deg == Some(now) {
            return None;
        }
        self.sent_deg = Some(now);
        Some(Request::ServoMove {
            leg: self.leg,
            joint: self.joint,
            servo_deg: self.servo_deg,
        })
    }

    /// Forgets what was sent (after the robot left calibration, the next move is sent again).
    pub fn reset_sent(&mut self) {
        self.sent_deg = None;
    }

    /// The edits found so far, by joint name.
    pub fn edits(&self) -> Vec<(&'static str, quadwalk_model::ServoEdit)> {
        LegId::ALL
            .iter()
            .flat_map(|&leg| {
                Joint::ALL.iter().map(move |&joint| {
                    (
                        leg.joint_name(joint),
                        self.found[leg.index()][joint.index()],
                    )
                })
            })
            .filter(|(_, e)| !e.is_empty())
            .collect()
    }

    /// Writes the edits into the robot's `calibration.toml` at `path` (keeping its comments),
    /// checked against `urdf`; returns the new text.
    pub fn save(&self, path: &Path, urdf: &str) -> Result<String, Error> {
        let edits = self.edits();
        if edits.is_empty() {
            return Err(Error::NothingToSave);
        }
        let file = |action| {
            move |source| Error::File {
                path: path.to_owned(),
                action,
                source,
            }
        };
        let text = std::fs::read_to_string(path).map_err(file("read"))?;
        let new =
            quadwalk_model::edit_calibration(urdf, &text, &path.display().to_string(), &edits)?;
        std::fs::write(path, &new).map_err(file("write"))?;
        Ok(new)
    }
}

/// The calibration panel: pick a servo, move it on its own scale (0 to its range, from the
/// robot's `config`), note home, zero and the limits, save into `save_to`, re-arm.
pub fn panel(ui: &mut egui::Ui, c: &mut Calibration, config: &RobotConfig, save_to: Option<&Path>) {
    ui.label(
        RichText::new(
            "Stand the robot, then pick a servo and move it: the body stops and every other \
             servo holds. Note home, zero (leg straight down) and the limits, then save.",
        )
        .small(),
    );
    egui::ComboBox::from_label("servo")
        .selected_text(c.leg.joint_name(c.joint))
        .show_ui(ui, |ui| {
            for leg in LegId::ALL {
                for joint in Joint::ALL {
                    let selected = (c.leg, c.joint) == (leg, joint);
                    if ui
                        .selectable_label(selected, leg.joint_name(joint))
                        .clicked()
                    {
                        c.leg = leg;
                        c.joint = joint;
                    }
                }
            }
        });
    let range_deg = config.servo(c.leg, c.joint).range_deg;
    ui.add(
        egui::Slider::new(&mut c.servo_deg, 0.0..=range_deg)
            .text("servo °")
            .fixed_decimals(1),
    );
    c.moving |= ui.button("move this servo").clicked();
    ui.horizontal(|ui| {
        for (name, field) in [
            ("home", Field::Home),
            ("zero", Field::Zero),
            ("min", Field::Min),
            ("max", Field::Max),
        ] {
            if ui.button(format!("= {name}")).clicked() {
                c.set(field);
            }
        }
    });
    let found = c.found[c.leg.index()][c.joint.index()];
    let show = |v: Option<f32>| v.map_or_else(|| "–".to_owned(), |v| format!("{v:.1}"));
    ui.monospace(format!(
        "home {}  zero {}  min {}  max {}",
        show(found.home),
        show(found.zero),
        show(found.min),
        show(found.max)
    ));
    ui.horizontal(|ui| {
        match save_to {
            Some(path) => {
                if ui
                    .button("save")
                    .on_hover_text(path.display().to_string())
                    .clicked()
                {
                    c.save_requested = true;
                }
            }
            None => {
                ui.label(RichText::new("start with --robot DIR to save").small());
            }
        }
        if ui.button("done (re-arm)").clicked() {
            c.leave_requested = true;
        }
    });
    if !c.status.is_empty() {
        crate::ui::hud::wrapped(ui, RichText::new(&c.status).small());
    }
}
