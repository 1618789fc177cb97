//! The HUD plot's history: the last seconds of joint angles and stability margin.

use quadwalk_core::TickOutput;
use std::collections::VecDeque;

/// One sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Simulated time, seconds.
    pub t_s: f64,
    /// Joint angles, degrees, `[leg * 3 + joint]`.
    pub angles_deg: [f32; 12],
    /// Stability margin, millimetres.
    pub margin_mm: f32,
}

/// A rolling window of samples.
#[derive(Clone, Debug)]
pub struct History {
    samples: VecDeque<Sample>,
    window_s: f64,
}

impl History {
    /// Keeps `window_s` seconds.
    pub fn new(window_s: f64) -> History {
        History {
            samples: VecDeque::new(),
            window_s,
        }
    }

    /// Adds a tick at time `t_s`.
    pub fn push(&mut self, t_s: f64, out: &TickOutput) {
        let mut angles_deg = [0.0; 12];
        for (i, a) in angles_deg.iter_mut().enumerate() {
            *a = out.joints[i / 3][i % 3].angle_rad.to_degrees();
        }
        // Going back in time (a replay seek) starts over.
        if self.samples.back().is_some_and(|s| s.t_s > t_s) {
            self.samples.clear();
        }
        self.samples.push_back(Sample {
            t_s,
            angles_deg,
            margin_mm: if out.stability_margin_m.is_finite() && out.stability_margin_m > -10.0 {
                out.stability_margin_m * 1000.0
            } else {
                f32::NAN
            },
        });
        while self
            .samples
            .front()
            .is_some_and(|s| s.t_s < t_s - self.window_s)
        {
            self.samples.pop_front();
        }
    }

    /// The samples, oldest first.
    pub fn samples(&self) -> impl ExactSizeIterator<Item = &Sample> {
        self.samples.iter()
    }

    /// Forgets everything.
    pub fn clear(&mut self) {
        self.samples.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadwalk_core::{Body, Command, RobotConfig};

    #[test]
    fn keeps_only_the_window_and_restarts_on_seek() {
        let mut body = Body::new(RobotConfig::SEED).unwrap();
        let mut h = History::new(1.0);
        for i in 0..300 {
            let out = body.tick(0.01, &Command::STAND);
            h.push(f64::from(i) * 0.01, &out);
        }
        assert!((100..=102).contains(&h.samples().len()));
        let first = h.samples().next().unwrap();
        assert!(first.t_s >= 1.98);
        assert!(first.margin_mm > 0.0, "standing is stable");
        let out = body.tick(0.01, &Command::STAND);
        h.push(0.5, &out);
        assert_eq!(h.samples().len(), 1);
    }
}
