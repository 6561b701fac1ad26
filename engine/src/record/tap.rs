//! A recorder around any controller: the ticks, observations and desired
//! poses of a run that has no show (the calibration session), under a
//! fixed state name.

use nalgebra::Vector3;

use super::Recorder;
use crate::runtime::{Controller, StopReason, TickInput, TickOutput};
use crate::show::runtime::ShowView;

/// `inner`, with each tick recorded to `recorder` as state `state`.
pub struct Tap<'a> {
    pub inner: &'a mut dyn Controller,
    pub recorder: &'a mut Recorder,
    pub state: &'static str,
    pub plane_z_m: f64,
}

impl Controller for Tap<'_> {
    fn tick(&mut self, input: &TickInput) -> TickOutput {
        let out = self.inner.tick(input);
        // The ball the camera sees, if one: the first of the newest frame.
        let ball_m: Option<Vector3<f64>> = input
            .new
            .last()
            .and_then(|o| o.balls.first())
            .map(|b| b.pos_m);
        let view = ShowView {
            state: self.state.to_string(),
            ball_m,
            catch: None,
            plane_z_m: self.plane_z_m,
            hand_target_m: None,
            guest_m: None,
        };
        self.recorder.tick(input, &view, &out.pose);
        out
    }
    fn done(&self) -> bool {
        self.inner.done()
    }
    fn stopping(&mut self, why: &StopReason) {
        self.inner.stopping(why)
    }
}
