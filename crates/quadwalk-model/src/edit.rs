//! Writing calibration results back into a `calibration.toml` without disturbing it: the file's
//! comments, order and layout stay as the user wrote them; only the edited numbers change.

use crate::error::{ErrorKind, ModelError};
use crate::robot::Robot;

/// New servo-degree values for one servo's calibration fields; `None` leaves a field alone.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ServoEdit {
    /// `home`.
    pub home: Option<f32>,
    /// `zero`.
    pub zero: Option<f32>,
    /// `min`.
    pub min: Option<f32>,
    /// `max`.
    pub max: Option<f32>,
}

impl ServoEdit {
    /// True when no field is set.
    pub fn is_empty(&self) -> bool {
        *self == ServoEdit::default()
    }

    fn fields(&self) -> [(&'static str, Option<f32>); 4] {
        [
            ("home", self.home),
            ("zero", self.zero),
            ("min", self.min),
            ("max", self.max),
        ]
    }
}

/// Applies `edits` (`(joint name, edit)`, e.g. `("lf_coax", …)`) to the calibration text of a
/// robot and checks the result as [`Robot::from_strs`] does, against `urdf`. Returns the new
/// text; errors name `file` (and the line, for a value the robot cannot take).
pub fn edit_calibration(
    urdf: &str,
    calibration: &str,
    file: &str,
    edits: &[(&str, ServoEdit)],
) -> Result<String, ModelError> {
    let toml_error = |message: String| ModelError::new(file, None, ErrorKind::Toml { message });
    let mut doc: toml_edit::DocumentMut = calibration
        .parse()
        .map_err(|e: toml_edit::TomlError| toml_error(e.to_string().replace('\n', " ")))?;
    for (joint, edit) in edits {
        let table = doc
            .get_mut("servo")
            .and_then(|s| s.get_mut(joint))
            .and_then(toml_edit::Item::as_table_like_mut)
            .ok_or_else(|| toml_error(format!("no [servo.{joint}] table to update")))?;
        for (key, value) in edit.fields() {
            let Some(value) = value else { continue };
            if !value.is_finite() {
                return Err(toml_error(format!("servo `{joint}`: {key} is not finite")));
            }
            // Tenths of a degree: far finer than a hobby servo resolves.
            let rounded = f64::from((value * 10.0).round()) / 10.0;
            let mut new = toml_edit::Value::from(rounded);
            if let Some(old) = table.get(key).and_then(toml_edit::Item::as_value) {
                *new.decor_mut() = old.decor().clone();
            }
            table.insert(key, toml_edit::Item::Value(new));
        }
    }
    let text = doc.to_string();
    Robot::from_strs(urdf, "quadwalk.urdf", &text, file)?;
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DEFAULT_CALIBRATION, DEFAULT_URDF};

    #[test]
    fn edits_change_only_the_numbers() {
        let edit = ServoEdit {
            zero: Some(131.04),
            min: Some(60.0),
            ..ServoEdit::default()
        };
        let text = edit_calibration(
            DEFAULT_URDF,
            DEFAULT_CALIBRATION,
            "c.toml",
            &[("lf_coax", edit)],
        )
        .unwrap();
        let robot = Robot::from_strs(DEFAULT_URDF, "u", &text, "c").unwrap();
        let servo = robot.config.servos[0][0];
        assert_eq!(servo.zero_deg, 131.0);
        assert_eq!(servo.min_deg, 60.0);
        assert_eq!(servo.max_deg, 170.0, "untouched");
        // Every line but the two edited ones is as it was, comments included.
        let before: Vec<&str> = DEFAULT_CALIBRATION.lines().collect();
        let after: Vec<&str> = text.lines().collect();
        assert_eq!(before.len(), after.len());
        let changed: Vec<(&str, &str)> = before
            .iter()
            .zip(&after)
            .filter(|(a, b)| a != b)
            .map(|(a, b)| (*a, *b))
            .collect();
        assert_eq!(
            changed,
            vec![
                ("zero = 135.0", "zero = 131.0"),
                ("min = 50.0", "min = 60.0")
            ]
        );
        assert!(ServoEdit::default().is_empty() && !edit.is_empty());
    }

    #[test]
    fn an_edit_the_robot_cannot_take_is_an_error_naming_the_file() {
        // zero outside the limits
        let edit = ServoEdit {
            zero: Some(200.0),
            ..ServoEdit::default()
        };
        let e = edit_calibration(
            DEFAULT_URDF,
            DEFAULT_CALIBRATION,
            "my.toml",
            &[("lf_coax", edit)],
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("my.toml:"), "{e}");
        assert!(e.contains("lf_coax"), "{e}");
        let e = edit_calibration(
            DEFAULT_URDF,
            DEFAULT_CALIBRATION,
            "my.toml",
            &[("xx_coax", edit)],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("no [servo.xx_coax]"), "{e}");
        let nan = ServoEdit {
            home: Some(f32::NAN),
            ..ServoEdit::default()
        };
        assert!(
            edit_calibration(
                DEFAULT_URDF,
                DEFAULT_CALIBRATION,
                "my.toml",
                &[("lf_coax", nan)]
            )
            .is_err()
        );
    }
}
