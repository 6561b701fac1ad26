//! The engine's events: each tick's new observations fed to the prediction
//! stage, and the events they raise for the show's transitions.
//!
//! Per observation (capture and arrival times in nanoseconds of the loop's
//! clock, positions in metres, world frame): the guest's head, the balls of
//! the active colours handed to [`Predictor::observe_all`](crate::prediction::Predictor::observe_all),
//! and from its answer `throw_ended`, `ball_below_plane`, `ball_behind`,
//! `ball_lost`, and `ball_dropped` when the held ball leaves the hand
//! (`hand.rs`); then `ball_incoming` once a throw has a predicted catch,
//! `catch_time` when its time comes, `animation_done` when a clip ended,
//! and the events a scenario injected. Scenario tests inject throws and
//! events here too (`skyshow test`).

use nalgebra::Vector3;

use crate::prediction::ThrowEvent;
use crate::runtime::TickInput;

use super::ShowRuntime;

impl ShowRuntime {
    /// This tick's engine events.
    pub(super) fn events(
        &mut self,
        input: &TickInput,
        now_s: f64,
        finished: &[String],
    ) -> Vec<&'static str> {
        let mut ev = Vec::new();
        // The palm where the last safe setpoints put it (for a drop).
        let palm_m = self
            .show
            .figure
            .left_arm
            .forward(input.commanded.pose())
            .position_m;
        for o in input.new {
            // A head seen at a non-finite place (a bad depth reading) is
            // not seen.
            if let Some(h) = o.head_m.filter(|h| h.iter().all(|v| v.is_finite())) {
                self.guest_m = Some(h);
            }
            let candidates: Vec<Vector3<f64>> = o
                .balls
                .iter()
                .filter(|b| self.colors.contains(&b.color))
                .map(|b| b.pos_m)
                .collect();
            let (det, out) = self.predictor.observe_all(
                o.capture_ns as f64 * 1e-9,
                o.available_ns as f64 * 1e-9,
                &candidates,
            );
            self.ball_m = det;
            let mut started = false;
            match out.event {
                Some(ThrowEvent::Started { .. }) => {
                    self.throws_tracked += 1;
                    self.last_reachable = None;
                    self.incoming_raised = false;
                    self.catch_time_raised = false;
                    self.catch_armed = true;
                    self.cues = Default::default();
                    started = true;
                }
                Some(ThrowEvent::Ended { .. }) => ev.push("throw_ended"),
                None => {}
            }
            if out.cues.ball_below_plane && !self.cues.ball_below_plane {
                ev.push("ball_below_plane");
            }
            if out.cues.ball_behind && !self.cues.ball_behind {
                ev.push("ball_behind");
            }
            if out.cues.ball_lost && !self.cues.ball_lost {
                ev.push("ball_lost");
            }
            // A new throw toward the figure is its own ball, not the held one.
            let in_flight =
                started || (out.active && self.incoming_raised && !self.catch_time_raised);
            if self.watch_drop(det, &palm_m, in_flight) && !ev.contains(&"ball_dropped") {
                ev.push("ball_dropped");
            }
            self.cues = out.cues;
            self.throw_active = out.active;
            if out.active {
                self.catch = out.prediction;
                if let Some(p) = out.prediction {
                    self.last_reachable = Some(self.reachable(&self.on_plane(&p)));
                }
            }
        }
        if self.throw_active && self.catch.is_some() && !self.incoming_raised {
            self.incoming_raised = true;
            ev.push("ball_incoming");
        }
        if let Some(p) = self.catch
            && !self.catch_time_raised
            && self.incoming_raised
            && now_s >= p.t_catch_s
        {
            self.catch_time_raised = true;
            ev.push("catch_time");
        }
        if !finished.is_empty() {
            ev.push("animation_done");
        }
        ev.append(&mut self.injected);
        ev
    }

    /// Scenario tests: a throw whose catch is predicted at `t_catch_s` at
    /// (`x_m`, `y_m`) on the plane, as if perception and prediction had
    /// seen it (`ball_incoming` follows on the next tick).
    pub fn inject_throw(&mut self, t_catch_s: f64, x_m: f64, y_m: f64) {
        self.throw_active = true;
        self.catch = Some(crate::prediction::CatchPrediction {
            t_catch_s,
            x_m,
            y_m,
            frozen: false,
        });
        self.incoming_raised = false;
        self.catch_time_raised = false;
        self.catch_armed = true;
        self.cues = Default::default();
        let p = Vector3::new(x_m, y_m, self.show.calibration.plane_z_m);
        self.last_reachable = Some(self.reachable(&p));
        self.ball_m = Some(Vector3::new(
            x_m + 1.0,
            y_m,
            self.show.calibration.plane_z_m + 0.3,
        ));
    }

    /// Scenario tests: raise an engine event (and set its cue).
    pub fn inject_event(&mut self, name: &str) -> Result<(), String> {
        let known = crate::show::EVENTS
            .iter()
            .find(|(e, _)| *e == name)
            .map(|(e, _)| *e);
        let Some(e) = known else {
            return Err(format!("unknown event `{name}`"));
        };
        match e {
            "ball_below_plane" => self.cues.ball_below_plane = true,
            "ball_behind" => self.cues.ball_behind = true,
            "ball_lost" => self.cues.ball_lost = true,
            "throw_ended" => self.throw_active = false,
            "ball_dropped" => self.held = false,
            _ => {}
        }
        self.injected.push(e);
        Ok(())
    }
}
