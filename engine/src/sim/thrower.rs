//! The thrower: how a guest throws underhand at the figure's left hand.
//!
//! A throw is planned as an intended crossing point on the catching plane and
//! a flight time; the release velocity that hits it (with drag) is found by
//! shooting from the drag-free solution. The profiles differ in where they
//! aim and how long the ball flies (docs/SIMULATION.md gives the sources):
//!
//! - `novice`: aims at the hand with a normal scatter (15 cm along the
//!   flight, 12 cm across), flights of 0.55-0.9 s.
//! - `expert`: covers the whole catching region (paper III: the experts
//!   threw "attempting to cover the full catching region as much as
//!   possible"): aims at a point drawn uniformly over the figure's feasible
//!   catching region when the world knows it ([`AimArea`]), with an
//!   expert's 8 cm scatter, else uniformly over +-40 cm around the hand;
//!   flights of 0.5-0.9 s.
//! - `juggler`: a skilled juggler's consistent, higher throws (5 cm scatter,
//!   0.75-0.95 s) in a fixed colour pattern, green, red, yellow.
//!
//! Before the release the ball rides an underhand swing of 0.25 s that
//! accelerates it from rest to the release velocity, so the camera sees it
//! leave the guest's hand.

use std::fmt;
use std::str::FromStr;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::ball::{BallParams, BallState, rk4_step};
use super::conditions::Conditions;
use crate::rng::RandomStream;

/// The range each ball's drag coefficient is drawn from.
pub const DRAG_COEFFICIENT_RANGE: (f64, f64) = (0.40, 0.50);

/// Duration of the underhand swing before the release.
pub const SWING_S: f64 = 0.25;

/// Who is throwing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Profile {
    Novice,
    Expert,
    Juggler,
    /// The paper's 600 throws: a third novice, two thirds expert.
    Mixed,
}

impl FromStr for Profile {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "novice" => Ok(Profile::Novice),
            "expert" => Ok(Profile::Expert),
            "juggler" => Ok(Profile::Juggler),
            "mixed" => Ok(Profile::Mixed),
            other => Err(format!(
                "unknown thrower profile `{other}` (expected novice, expert, juggler or mixed)"
            )),
        }
    }
}

impl fmt::Display for Profile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Profile::Novice => "novice",
            Profile::Expert => "expert",
            Profile::Juggler => "juggler",
            Profile::Mixed => "mixed",
        })
    }
}

/// One planned throw.
#[derive(Debug, Clone, PartialEq)]
pub struct ThrowPlan {
    pub index: usize,
    pub color: String,
    pub profile: Profile,
    pub t_swing_start_s: f64,
    pub t_release_s: f64,
    pub release: BallState,
    /// Where the thrower meant the ball to cross the catching plane.
    pub intended_m: Vector3<f64>,
    pub intended_flight_s: f64,
    /// This ball's own flight parameters.
    pub ball: BallParams,
}

impl ThrowPlan {
    /// The ball's state during the swing, `t_s` in [swing start, release].
    pub fn swing_state(&self, t_s: f64) -> BallState {
        let tau = ((t_s - self.t_swing_start_s) / SWING_S).clamp(0.0, 1.0);
        let v = self.release.vel_mps;
        BallState {
            pos_m: self.release.pos_m - v * (0.5 * SWING_S * (1.0 - tau * tau)),
            vel_mps: v * tau,
        }
    }
}

/// Where on the catching plane the experts aim: square cells, by centre.
#[derive(Debug, Clone, PartialEq)]
pub struct AimArea {
    pub cell_m: f64,
    pub centres_m: Vec<[f64; 2]>,
}

/// How far an expert's throw lands from where they aim (standard
/// deviation per axis; an estimate between the juggler's 5 cm and the
/// novice's 12-15 cm).
pub const EXPERT_SCATTER_M: f64 = 0.08;

/// Plans throws for one profile.
#[derive(Debug, Clone)]
pub struct Thrower {
    pub profile: Profile,
    /// The point on the catching plane the thrower aims around.
    pub aim_m: Vector3<f64>,
    /// The region the experts cover (None: +-40 cm around `aim_m`).
    pub expert_area: Option<AimArea>,
    /// The world's conditions (the spin each throw carries).
    pub conditions: Conditions,
    rng: RandomStream,
    /// Draws the spin: its own stream, so a kind world's throws stay the same.
    spin_rng: RandomStream,
    count: usize,
}

impl Thrower {
    pub fn new(profile: Profile, aim_m: Vector3<f64>, seed: u64) -> Thrower {
        Thrower {
            profile,
            aim_m,
            expert_area: None,
            conditions: Conditions::kind(),
            rng: RandomStream::new(seed, "thrower"),
            spin_rng: RandomStream::new(seed, "spin"),
            count: 0,
        }
    }

    /// The colour pattern of a juggler's balls (paper II-H).
    pub const JUGGLING_COLORS: [&'static str; 3] = ["green", "red", "yellow"];

    /// Draws the next throw, released at `t_release_s` from `release_m`.
    pub fn plan(
        &mut self,
        params: &BallParams,
        t_release_s: f64,
        release_m: Vector3<f64>,
    ) -> ThrowPlan {
        let profile = match self.profile {
            Profile::Mixed if self.count.is_multiple_of(3) => Profile::Novice,
            Profile::Mixed => Profile::Expert,
            p => p,
        };
        let r = &mut self.rng;
        let (offset_x, offset_y, flight_s) = match profile {
            Profile::Novice => (
                r.gaussian(0.0, 0.15),
                r.gaussian(0.0, 0.12),
                r.range(0.55, 0.9),
            ),
            Profile::Expert => match self
                .expert_area
                .as_ref()
                .filter(|a| !a.centres_m.is_empty())
            {
                Some(area) => {
                    let k = ((r.range(0.0, 1.0) * area.centres_m.len() as f64) as usize)
                        .min(area.centres_m.len() - 1);
                    let [cx, cy] = area.centres_m[k];
                    let half = 0.5 * area.cell_m;
                    (
                        cx + r.range(-half, half) + r.gaussian(0.0, EXPERT_SCATTER_M)
                            - self.aim_m.x,
                        cy + r.range(-half, half) + r.gaussian(0.0, EXPERT_SCATTER_M)
                            - self.aim_m.y,
                        r.range(0.5, 0.9),
                    )
                }
                None => (
                    r.range(-0.40, 0.40),
                    r.range(-0.40, 0.40),
                    r.range(0.5, 0.9),
                ),
            },
            Profile::Juggler => (
                r.gaussian(0.0, 0.05),
                r.gaussian(0.0, 0.05),
                r.range(0.75, 0.95),
            ),
            Profile::Mixed => unreachable!("resolved to novice or expert above"),
        };
        let intended_m = self.aim_m + Vector3::new(offset_x, offset_y, 0.0);
        let color = match self.profile {
            Profile::Juggler => Self::JUGGLING_COLORS[self.count % 3],
            _ => "red",
        }
        .to_string();
        // Balls differ: each throw's drag coefficient is drawn from the
        // sphere's documented 0.40-0.50 (REFERENCE), and the thrower, who
        // has practised with these balls, throws it accordingly.
        let ball = BallParams {
            drag_coefficient: r.range(DRAG_COEFFICIENT_RANGE.0, DRAG_COEFFICIENT_RANGE.1),
            ..*params
        };
        let mut vel = solve_release(&ball, &release_m, &intended_m, flight_s);
        // A spinning ball: the thrower has practised, and aims for it.
        let spin_radps = self.conditions.draw_spin_radps(&mut self.spin_rng, &vel);
        let ball = BallParams { spin_radps, ..ball };
        if spin_radps != Vector3::zeros() {
            vel = solve_release(&ball, &release_m, &intended_m, flight_s);
        }
        let plan = ThrowPlan {
            index: self.count,
            color,
            profile,
            t_swing_start_s: t_release_s - SWING_S,
            t_release_s,
            release: BallState {
                pos_m: release_m,
                vel_mps: vel,
            },
            intended_m,
            intended_flight_s: flight_s,
            ball,
        };
        self.count += 1;
        plan
    }
}

/// The release velocity that carries a ball from `from_m` to `to_m` in
/// `flight_s`, with drag: the drag-free answer corrected by shooting.
pub fn solve_release(
    params: &BallParams,
    from_m: &Vector3<f64>,
    to_m: &Vector3<f64>,
    flight_s: f64,
) -> Vector3<f64> {
    let g = params.gravity_mps2;
    let mut v = (to_m - from_m - g * (0.5 * flight_s * flight_s)) / flight_s;
    let dt = 0.001;
    for _ in 0..4 {
        let mut s = BallState {
            pos_m: *from_m,
            vel_mps: v,
        };
        let steps = (flight_s / dt).floor() as usize;
        for _ in 0..steps {
            s = rk4_step(params, &s, dt);
        }
        let rest = flight_s - steps as f64 * dt;
        if rest > 0.0 {
            s = rk4_step(params, &s, rest);
        }
        v += (to_m - s.pos_m) / flight_s;
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::ball::fly_to_height;

    #[test]
    fn a_planned_throw_crosses_the_plane_where_intended() {
        let params = BallParams::default();
        let aim = Vector3::new(0.45, 0.25, 1.7);
        let mut t = Thrower::new(Profile::Novice, aim, 9);
        for _ in 0..20 {
            let plan = t.plan(&params, 1.0, Vector3::new(2.25, 0.18, 1.42));
            let c = fly_to_height(&plan.ball, &plan.release, aim.z, 0.001, 3.0).unwrap();
            let miss = (c.pos_m - plan.intended_m).norm();
            assert!(miss < 1e-3, "missed by {miss}");
            assert!((c.t_s - plan.intended_flight_s).abs() < 2e-3);
            let speed = plan.release.vel_mps.norm();
            assert!((3.0..8.0).contains(&speed), "{speed}");
        }
    }

    #[test]
    fn the_swing_ends_at_the_release_state() {
        let params = BallParams::default();
        let mut t = Thrower::new(Profile::Expert, Vector3::new(0.45, 0.25, 1.7), 1);
        let plan = t.plan(&params, 2.0, Vector3::new(2.25, 0.18, 1.42));
        let end = plan.swing_state(plan.t_release_s);
        assert!((end.pos_m - plan.release.pos_m).norm() < 1e-12);
        assert!((end.vel_mps - plan.release.vel_mps).norm() < 1e-12);
        let start = plan.swing_state(plan.t_swing_start_s);
        assert_eq!(start.vel_mps, Vector3::zeros());
    }

    #[test]
    fn experts_cover_the_area_they_are_given() {
        let params = BallParams::default();
        let mut t = Thrower::new(Profile::Expert, Vector3::new(0.45, 0.25, 1.7), 3);
        t.expert_area = Some(AimArea {
            cell_m: 0.1,
            centres_m: vec![[0.3, 0.4], [0.3, 0.0]],
        });
        let aims: Vec<Vector3<f64>> = (0..400)
            .map(|i| {
                t.plan(&params, i as f64, Vector3::new(2.25, 0.18, 1.42))
                    .intended_m
            })
            .collect();
        let n = aims.len() as f64;
        let mean = aims.iter().sum::<Vector3<f64>>() / n;
        assert!((mean.x - 0.3).abs() < 0.015, "{mean:?}");
        assert!((mean.y - 0.2).abs() < 0.03, "{mean:?}");
        // Across x: the cell's width and the expert's scatter.
        let sd_x = (aims.iter().map(|a| (a.x - mean.x).powi(2)).sum::<f64>() / n).sqrt();
        let expected = (EXPERT_SCATTER_M.powi(2) + 0.1f64.powi(2) / 12.0).sqrt();
        assert!(
            (sd_x / expected - 1.0).abs() < 0.15,
            "{sd_x} against {expected}"
        );
        // Both cells are used, about equally.
        let upper = aims.iter().filter(|a| a.y > 0.2).count();
        assert!((160..240).contains(&upper), "{upper}");
    }

    #[test]
    fn jugglers_cycle_their_colours() {
        let params = BallParams::default();
        let mut t = Thrower::new(Profile::Juggler, Vector3::new(0.45, 0.25, 1.7), 1);
        let colors: Vec<String> = (0..4)
            .map(|i| {
                t.plan(&params, i as f64, Vector3::new(2.25, 0.18, 1.42))
                    .color
            })
            .collect();
        assert_eq!(colors, ["green", "red", "yellow", "green"]);
    }
}
