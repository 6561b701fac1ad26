//! The catching hand: a 10 cm palm with a foam rim and five curling fingers.
//!
//! The paper's hand (II-A, Fig. 3) cannot enclose the ball: the fingers curl
//! about 90 degrees. The model, per 1 ms step and per free ball:
//!
//! - A ball whose centre comes down onto the palm (within the palm square
//!   widened by the rim) lands, unless it comes too fast relative to the
//!   hand (`bounce_speed_mps`), the palm does not face up, the fingers are
//!   already closed past `block_fraction`, or another ball lies in the palm
//!   (they are in the way): then it bounces off with `restitution`.
//! - A landed ball is *cradled*. The foam rim makes the palm a shallow cup
//!   (paper II-A): a ball on the palm stays while the sideways pull on it
//!   (hand acceleration and gravity along the palm) is at most what the rim
//!   holds ([`rim_hold_ratio`] times the palm's push), and rolls out
//!   otherwise. A ball landing on the rim falls into the cup if its
//!   momentum carries it inward or its centre is inside the rim's crest;
//!   outside the crest it tips over it like an inverted pendulum
//!   ([`RimTip`]) and rolls off unless the fingers trap it first. Fingers
//!   at `grip_fraction` make it *held*.
//! - A palm that drops away faster than gravity (the hand accelerating
//!   down harder than 1 g) lets the ball float free just above it; it lands
//!   again as soon as they meet.
//! - A held ball follows the hand. When the fingers open it is cradled again
//!   and stays in the palm while the palm pushes it (the contact force along
//!   the normal is positive); when the hand brakes harder than gravity pulls
//!   the ball onto the palm, the ball leaves with the palm's velocity. That
//!   is how the figure throws (paper II-F).
//!
//! A ball passing outside the rim misses the hand (no edge collisions).

use nalgebra::Vector3;

use crate::figure::{HandGeometry, HandPose};

use super::ball::BallState;

/// Where the hand is and how it moves, for one step.
#[derive(Debug, Clone, Copy)]
pub struct HandKinematics {
    pub pose: HandPose,
    pub vel_mps: Vector3<f64>,
    pub accel_mps2: Vector3<f64>,
    /// Mean finger curl as a fraction of travel, 0 open, 1 closed.
    pub closure: f64,
}

/// A ball's relation to the hand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Grip {
    /// Lying in the palm, not gripped. `landed_s` is the time since it landed
    /// (`None` once it has been held: it no longer pops out).
    Cradled {
        offset: PalmOffset,
        landed_s: Option<f64>,
        /// It landed on the rim's outer slope and is tipping over it.
        rim: Option<RimTip>,
        /// How fast it rolls across the palm (a ball pulled sideways rolls
        /// to the rim before the rim can hold it).
        roll: PalmVelocity,
    },
    /// Trapped by the fingers.
    Held { offset: PalmOffset },
}

/// A ball balanced on the rim's crest, tipping outward: it rolls about the
/// crest like an inverted pendulum of the ball's radius until the fingers
/// trap it or it rolls off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RimTip {
    /// The outward direction across the edge, in the palm's frame (unit).
    pub outward: PalmVelocity,
    /// The line from the crest to the ball's centre, from the palm's
    /// normal, positive outward.
    pub angle_rad: f64,
    pub rate_radps: f64,
}

/// The angle past which a ball rolling over an edge from rest leaves it:
/// cos(angle) = 10/17 for a solid ball rolling without slipping.
pub fn rim_release_angle_rad() -> f64 {
    (10.0_f64 / 17.0).acos()
}

/// A rolling ball's velocity in the palm's frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PalmVelocity {
    pub width_mps: f64,
    pub length_mps: f64,
}

/// A point in the palm's frame: across (`width_m`) and along (`length_m`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PalmOffset {
    pub width_m: f64,
    pub length_m: f64,
}

/// What a step of contact did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactEvent {
    Landed,
    Bounced,
    Gripped,
    PoppedOut,
    /// The palm dropped away faster than the ball falls (it accelerated
    /// down harder than gravity): the ball is free above the palm and
    /// lands on it again unless the hand moves away.
    Lifted,
    /// The fingers opened below the grip (the ball lies in the palm).
    Released,
}

/// Checks a free ball against the hand. Returns the new grip, or a bounce
/// (the ball's new velocity) if it hit the hand and flew off. `occupied`:
/// another ball lies in the palm, in the way of this one (it bounces).
pub fn free_ball_contact(
    hand: &HandGeometry,
    kin: &HandKinematics,
    ball: &mut BallState,
    radius_m: f64,
    occupied: bool,
) -> Option<(ContactEvent, Option<Grip>)> {
    let p = &kin.pose;
    let r = ball.pos_m - p.position_m;
    let height_m = r.dot(&p.normal);
    let rel = ball.vel_mps - kin.vel_mps;
    let closing_mps = -rel.dot(&p.normal);
    if !(height_m <= radius_m && height_m > -radius_m && closing_mps > 0.0) {
        return None;
    }
    let half = 0.5 * hand.palm_size_m + hand.rim_m;
    let w = r.dot(&p.width_axis);
    let l = r.dot(&p.length_axis());
    if w.abs() > half || l.abs() > half {
        return None;
    }
    // Put the ball back on the palm's surface.
    ball.pos_m += p.normal * (radius_m - height_m);
    let blocked = kin.closure >= hand.block_fraction || occupied;
    if closing_mps > hand.bounce_speed_mps || p.normal.z < 0.5 || blocked {
        ball.vel_mps = kin.vel_mps + rel + p.normal * ((1.0 + hand.restitution) * closing_mps);
        return Some((ContactEvent::Bounced, None));
    }
    let edge = 0.5 * hand.palm_size_m;
    let offset = PalmOffset {
        width_m: w.clamp(-edge, edge),
        length_m: l.clamp(-edge, edge),
    };
    let rel_tangential = PalmVelocity {
        width_mps: rel.dot(&p.width_axis),
        length_mps: rel.dot(&p.length_axis()),
    };
    ball.vel_mps = kin.vel_mps;
    Some((
        ContactEvent::Landed,
        Some(Grip::Cradled {
            offset,
            landed_s: Some(0.0),
            rim: rim_landing(hand, radius_m, w, l, &rel_tangential),
            roll: PalmVelocity::default(),
        }),
    ))
}

/// Where a ball whose centre came down at (`w`, `l`) on the palm's frame,
/// moving at `rel` across it, ends up on the rim: `None` if it is in the
/// cup. The rim is a foam strip `rim_m` wide past the palm's edge with its
/// crest in the middle. A ball moving inward across every edge it is past
/// is carried into the cup by its momentum; otherwise one whose centre is
/// inside the crest falls in, and one outside it balances on the crest,
/// tipping outward.
fn rim_landing(
    hand: &HandGeometry,
    radius_m: f64,
    w: f64,
    l: f64,
    rel: &PalmVelocity,
) -> Option<RimTip> {
    let edge = 0.5 * hand.palm_size_m;
    let past = |x: f64| (x.abs() - edge).max(0.0);
    let (pw, pl) = (past(w), past(l));
    if pw == 0.0 && pl == 0.0 {
        return None;
    }
    let inward = |x: f64, v: f64| x.abs() <= edge || v * x.signum() < 0.0;
    if inward(w, rel.width_mps) && inward(l, rel.length_mps) {
        return None;
    }
    // Past the crest along the direction it is furthest past the edge.
    let crest = 0.5 * hand.rim_m;
    let (beyond_m, outward) = if pw >= pl {
        (
            pw - crest,
            PalmVelocity {
                width_mps: w.signum(),
                length_mps: 0.0,
            },
        )
    } else {
        (
            pl - crest,
            PalmVelocity {
                width_mps: 0.0,
                length_mps: l.signum(),
            },
        )
    };
    if beyond_m <= 0.0 {
        return None;
    }
    Some(RimTip {
        outward,
        angle_rad: (beyond_m / radius_m).clamp(0.0, 1.0).asin(),
        rate_radps: 0.0,
    })
}

/// Tips a ball on the rim's crest for `dt_s`: a solid ball rolling about
/// the crest (moment of inertia 7/5 m r^2 about the contact) under the
/// palm's push along the normal and the outward pull across the edge.
/// Returns true once it has rolled off.
fn tip_on_rim(tip: &mut RimTip, push: f64, outward_pull: f64, radius_m: f64, dt_s: f64) -> bool {
    let torque = push * tip.angle_rad.sin() + outward_pull * tip.angle_rad.cos();
    tip.rate_radps += 5.0 / (7.0 * radius_m) * torque * dt_s;
    tip.angle_rad += tip.rate_radps * dt_s;
    tip.angle_rad > rim_release_angle_rad()
}

/// How much sideways pull, per unit of the palm's push, a ball of
/// `radius_m` resting against a rim `rim_height_m` high withstands: the
/// tangent of the angle between the palm's normal and the line from the
/// ball's centre to the rim's edge.
pub fn rim_hold_ratio(rim_height_m: f64, radius_m: f64) -> f64 {
    let c = ((radius_m - rim_height_m) / radius_m).clamp(1e-3, 1.0);
    (1.0 - c * c).sqrt() / c
}

/// Rolls a caught ball across the palm for `dt_s` under the sideways part
/// of `pull` (the hand's acceleration less gravity; a rolling solid ball
/// takes 5/7 of it). At the palm's edge the rim stops it if it can: the
/// outward pull at most [`rim_hold_ratio`] times `push`, and the ball too
/// slow to climb the rim's height. Returns true if it rolls out.
#[allow(clippy::too_many_arguments)]
fn roll_in_cup(
    hand: &HandGeometry,
    kin: &HandKinematics,
    pull: &Vector3<f64>,
    push: f64,
    radius_m: f64,
    dt_s: f64,
    offset: &mut PalmOffset,
    roll: &mut PalmVelocity,
) -> bool {
    let (wa, la) = (kin.pose.width_axis, kin.pose.length_axis());
    // The ball's acceleration relative to the palm: against the pull.
    let (aw, al) = (-pull.dot(&wa) * 5.0 / 7.0, -pull.dot(&la) * 5.0 / 7.0);
    roll.width_mps += aw * dt_s;
    roll.length_mps += al * dt_s;
    offset.width_m += roll.width_mps * dt_s;
    offset.length_m += roll.length_mps * dt_s;
    let edge = 0.5 * hand.palm_size_m;
    let hold = rim_hold_ratio(hand.rim_height_m, radius_m) * push;
    let climb = push * hand.rim_height_m;
    let mut out = false;
    for (x, v, a) in [
        (&mut offset.width_m, &mut roll.width_mps, aw),
        (&mut offset.length_m, &mut roll.length_mps, al),
    ] {
        if x.abs() >= edge {
            let outward_pull = (a * 7.0 / 5.0) * x.signum();
            let outward_v = *v * x.signum();
            if outward_pull > hold || 0.5 * outward_v * outward_v > climb {
                out = true;
            }
            *x = x.clamp(-edge, edge);
            if outward_v > 0.0 {
                *v = 0.0;
            }
        }
    }
    out
}

/// A vector in the palm's frame (a rolling ball's velocity relative to the
/// palm, or a direction across it), in the world frame.
fn in_world(kin: &HandKinematics, roll: &PalmVelocity) -> Vector3<f64> {
    kin.pose.width_axis * roll.width_mps + kin.pose.length_axis() * roll.length_mps
}

/// Where a ball in the hand sits, in the world.
pub fn ball_in_hand(kin: &HandKinematics, offset: &PalmOffset, radius_m: f64) -> Vector3<f64> {
    let p = &kin.pose;
    p.position_m
        + p.width_axis * offset.width_m
        + p.length_axis() * offset.length_m
        + p.normal * radius_m
}

/// Advances a ball that is in the hand by `dt_s`. Returns the new grip
/// (`None`: the ball left the hand, with `ball` set to its free state).
pub fn step_in_hand(
    hand: &HandGeometry,
    kin: &HandKinematics,
    grip: Grip,
    ball: &mut BallState,
    radius_m: f64,
    gravity_mps2: &Vector3<f64>,
    dt_s: f64,
) -> (Option<Grip>, Option<ContactEvent>) {
    match grip {
        Grip::Held { offset } => {
            ball.pos_m = ball_in_hand(kin, &offset, radius_m);
            ball.vel_mps = kin.vel_mps;
            if kin.closure < hand.grip_fraction {
                (
                    Some(Grip::Cradled {
                        offset,
                        landed_s: None,
                        rim: None,
                        roll: PalmVelocity::default(),
                    }),
                    Some(ContactEvent::Released),
                )
            } else {
                (Some(grip), None)
            }
        }
        Grip::Cradled {
            mut offset,
            landed_s,
            mut rim,
            mut roll,
        } => {
            // The palm must push the ball along its normal to keep it:
            // (a_hand - g) . n >= 0, and must face up enough to carry it.
            let push = (kin.accel_mps2 - gravity_mps2).dot(&kin.pose.normal);
            if push < 0.0 || kin.pose.normal.z < 0.2 {
                ball.pos_m = ball_in_hand(kin, &offset, radius_m);
                ball.vel_mps = kin.vel_mps;
                // A ball that was held leaves as a throw; one that never
                // was lifts off the palm (and may land on it again).
                let event = landed_s.map(|_| ContactEvent::Lifted);
                return (None, event);
            }
            if kin.closure >= hand.grip_fraction {
                ball.pos_m = ball_in_hand(kin, &offset, radius_m);
                ball.vel_mps = kin.vel_mps;
                return (Some(Grip::Held { offset }), Some(ContactEvent::Gripped));
            }
            if let Some(t) = landed_s {
                let t = t + dt_s;
                let pull = kin.accel_mps2 - gravity_mps2;
                let rolls_out = if let Some(tip) = rim.as_mut() {
                    let across = in_world(kin, &tip.outward);
                    // The ball accelerates against the pull, relative to the palm.
                    let off = tip_on_rim(tip, push, -pull.dot(&across), radius_m, dt_s);
                    if tip.angle_rad < 0.0 {
                        // Tipped back over the crest, into the cup.
                        rim = None;
                    }
                    off
                } else {
                    roll_in_cup(
                        hand,
                        kin,
                        &pull,
                        push,
                        radius_m,
                        dt_s,
                        &mut offset,
                        &mut roll,
                    )
                };
                if rolls_out {
                    // Not trapped in time, or pulled out of the cup.
                    ball.pos_m = ball_in_hand(kin, &offset, radius_m);
                    ball.vel_mps = match rim {
                        // Rolling off the crest: the centre's speed about it.
                        Some(tip) => {
                            let across = in_world(kin, &tip.outward);
                            let speed = tip.rate_radps * radius_m;
                            kin.vel_mps
                                + (across * tip.angle_rad.cos()
                                    - kin.pose.normal * tip.angle_rad.sin())
                                    * speed
                        }
                        None => kin.vel_mps + in_world(kin, &roll),
                    };
                    return (None, Some(ContactEvent::PoppedOut));
                }
                ball.pos_m = ball_in_hand(kin, &offset, radius_m);
                ball.vel_mps = kin.vel_mps + in_world(kin, &roll);
                return (
                    Some(Grip::Cradled {
                        offset,
                        landed_s: Some(t),
                        rim,
                        roll,
                    }),
                    None,
                );
            }
            ball.pos_m = ball_in_hand(kin, &offset, radius_m);
            ball.vel_mps = kin.vel_mps;
            (Some(grip), None)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geometry() -> HandGeometry {
        HandGeometry {
            palm_size_m: 0.10,
            rim_m: 0.015,
            fingers: vec![],
            grip_fraction: 0.55,
            block_fraction: 0.85,
            rim_height_m: 0.015,
            bounce_speed_mps: 6.0,
            restitution: 0.35,
        }
    }

    fn palm_up(closure: f64) -> HandKinematics {
        HandKinematics {
            pose: HandPose {
                position_m: Vector3::new(0.5, 0.2, 1.7),
                normal: Vector3::z(),
                width_axis: Vector3::y(),
            },
            vel_mps: Vector3::zeros(),
            accel_mps2: Vector3::zeros(),
            closure,
        }
    }

    fn falling_at(x: f64, y: f64, vz: f64) -> BallState {
        BallState {
            pos_m: Vector3::new(x, y, 1.7 + 0.034),
            vel_mps: Vector3::new(-3.0, 0.0, vz),
        }
    }

    #[test]
    fn a_ball_on_the_palm_lands_and_a_ball_beside_it_misses() {
        let g = geometry();
        let mut b = falling_at(0.52, 0.2, -3.0);
        let hit = free_ball_contact(&g, &palm_up(0.1), &mut b, 0.035, false);
        assert!(matches!(
            hit,
            Some((ContactEvent::Landed, Some(Grip::Cradled { .. })))
        ));
        let mut b = falling_at(0.5, 0.2 + 0.07, -3.0);
        assert!(free_ball_contact(&g, &palm_up(0.1), &mut b, 0.035, false).is_none());
    }

    #[test]
    fn closed_fingers_or_a_fast_ball_bounce() {
        let g = geometry();
        let mut b = falling_at(0.5, 0.2, -3.0);
        let hit = free_ball_contact(&g, &palm_up(0.9), &mut b, 0.035, false);
        assert!(matches!(hit, Some((ContactEvent::Bounced, None))));
        assert!(b.vel_mps.z > 0.0);
        let mut b = falling_at(0.5, 0.2, -7.0);
        let hit = free_ball_contact(&g, &palm_up(0.1), &mut b, 0.035, false);
        assert!(matches!(hit, Some((ContactEvent::Bounced, None))));
        // A ball already in the palm is in the way.
        let mut b = falling_at(0.5, 0.2, -3.0);
        let hit = free_ball_contact(&g, &palm_up(0.1), &mut b, 0.035, true);
        assert!(matches!(hit, Some((ContactEvent::Bounced, None))));
    }

    fn landed(length_m: f64, rim: Option<RimTip>) -> Grip {
        Grip::Cradled {
            offset: PalmOffset {
                width_m: 0.0,
                length_m,
            },
            landed_s: Some(0.0),
            rim,
            roll: PalmVelocity::default(),
        }
    }

    /// A ball on the crest of the rim past the palm's +length edge, its
    /// centre `beyond_m` outside the crest.
    fn on_crest(beyond_m: f64) -> Option<RimTip> {
        Some(RimTip {
            outward: PalmVelocity {
                width_mps: 0.0,
                length_mps: 1.0,
            },
            angle_rad: (beyond_m / 0.035).asin(),
            rate_radps: 0.0,
        })
    }

    #[test]
    fn a_rim_landing_falls_in_when_carried_inward_or_inside_the_crest() {
        let g = geometry();
        let hand = palm_up(0.1);
        // Past the +length edge (length axis is -x here) by 1.2 cm: outside
        // the crest at 0.75 cm.
        let past = |x: f64| falling_at(0.5 - 0.05 - x, 0.2, -3.0);
        let rim_of = |hit: Option<(ContactEvent, Option<Grip>)>| match hit {
            Some((ContactEvent::Landed, Some(Grip::Cradled { rim, .. }))) => rim,
            other => panic!("expected a landing, got {other:?}"),
        };
        // Moving outward (-x, the +length direction): tips on the crest.
        let mut b = past(0.012);
        let tip = rim_of(free_ball_contact(&g, &hand, &mut b, 0.035, false)).expect("on the crest");
        assert!((tip.angle_rad - (0.0045f64 / 0.035).asin()).abs() < 1e-9);
        assert_eq!(tip.outward.length_mps, 1.0);
        // Moving inward: carried into the cup.
        let mut b = past(0.012);
        b.vel_mps.x = 3.0;
        assert!(rim_of(free_ball_contact(&g, &hand, &mut b, 0.035, false)).is_none());
        // Inside the crest: falls in.
        let mut b = past(0.005);
        assert!(rim_of(free_ball_contact(&g, &hand, &mut b, 0.035, false)).is_none());
    }

    /// Milliseconds a ball on the crest of a still, level palm takes to
    /// roll off (or None within 1 s).
    fn roll_off_ms(beyond_m: f64, closure: f64) -> Option<usize> {
        let g = geometry();
        let gravity = Vector3::new(0.0, 0.0, -9.81);
        let mut b = falling_at(0.5, 0.2, 0.0);
        let mut state = landed(0.05, on_crest(beyond_m));
        for ms in 1..=1000 {
            let (next, e) =
                step_in_hand(&g, &palm_up(closure), state, &mut b, 0.035, &gravity, 0.001);
            match next {
                Some(n) => state = n,
                None => {
                    assert_eq!(e, Some(ContactEvent::PoppedOut));
                    return Some(ms);
                }
            }
        }
        None
    }

    #[test]
    fn a_ball_tips_off_the_crest_like_an_inverted_pendulum() {
        // Small angles: theta = theta0 cosh(w t), w^2 = 5 g / (7 r); it
        // leaves at cos(theta) = 10/17 (0.94 rad).
        let w = (5.0 * 9.81 / (7.0 * 0.035f64)).sqrt();
        for beyond_m in [0.002, 0.005] {
            let theta0 = (beyond_m / 0.035f64).asin();
            let linear_ms = 1e3 * (rim_release_angle_rad() / theta0).acosh() / w;
            let ms = roll_off_ms(beyond_m, 0.1).expect("rolls off") as f64;
            // The small-angle estimate overstates the torque near the end.
            assert!(
                ms >= linear_ms && ms < 1.15 * linear_ms,
                "{beyond_m}: {ms} ms against {linear_ms:.0}"
            );
        }
        assert!(roll_off_ms(0.002, 0.1) > roll_off_ms(0.007, 0.1));
    }

    /// Steps a cradled ball for up to `steps` ms; the grip at the end.
    fn hold_for(kin: &HandKinematics, grip: Grip, steps: usize) -> Option<Grip> {
        let g = geometry();
        let gravity = Vector3::new(0.0, 0.0, -9.81);
        let mut b = falling_at(0.5, 0.2, 0.0);
        let mut state = Some(grip);
        for _ in 0..steps {
            state = step_in_hand(&g, kin, state?, &mut b, 0.035, &gravity, 0.001).0;
        }
        state
    }

    #[test]
    fn the_rim_holds_about_one_and_a_half_times_the_push_sideways() {
        let r = rim_hold_ratio(0.015, 0.035);
        assert!((r - 1.436).abs() < 0.01, "{r}");
        assert!(rim_hold_ratio(0.005, 0.035) < 0.65, "a low rim holds less");
    }

    #[test]
    fn a_ball_in_a_still_cup_stays_and_a_hard_sideways_pull_rolls_it_out() {
        let still = palm_up(0.1);
        assert!(
            hold_for(&still, landed(0.01, None), 500).is_some(),
            "half a second in a still palm"
        );
        let mut jerked = palm_up(0.1);
        jerked.accel_mps2 = Vector3::new(0.0, 16.0, 0.0);
        assert!(
            hold_for(&jerked, landed(0.01, None), 200).is_none(),
            "16 m/s^2 sideways beats the rim's 1.44 g"
        );
        let mut nudged = palm_up(0.1);
        nudged.accel_mps2 = Vector3::new(0.0, 4.0, 0.0);
        assert!(
            hold_for(&nudged, landed(0.01, None), 200).is_some(),
            "4 m/s^2 rolls it to the rim, which holds it"
        );
    }

    #[test]
    fn fingers_in_time_hold_and_late_fingers_lose_a_ball_on_the_rim() {
        let g = geometry();
        let gravity = Vector3::new(0.0, 0.0, -9.81);
        let grip = landed(0.05, on_crest(0.005));
        let mut b = falling_at(0.5, 0.2, 0.0);
        let (g1, e) = step_in_hand(&g, &palm_up(0.6), grip, &mut b, 0.035, &gravity, 0.001);
        assert_eq!(e, Some(ContactEvent::Gripped));
        assert!(matches!(g1, Some(Grip::Held { .. })));

        let mut state = Some(grip);
        let mut last = None;
        for _ in 0..200 {
            let (next, e) = step_in_hand(
                &g,
                &palm_up(0.2),
                state.unwrap(),
                &mut b,
                0.035,
                &gravity,
                0.001,
            );
            last = e.or(last);
            state = next;
            if state.is_none() {
                break;
            }
        }
        assert!(state.is_none());
        assert_eq!(last, Some(ContactEvent::PoppedOut));
    }

    #[test]
    fn braking_harder_than_gravity_releases_a_cradled_ball() {
        let g = geometry();
        let gravity = Vector3::new(0.0, 0.0, -9.81);
        let grip = Grip::Cradled {
            offset: PalmOffset {
                width_m: 0.0,
                length_m: 0.0,
            },
            landed_s: None,
            rim: None,
            roll: PalmVelocity::default(),
        };
        let mut kin = palm_up(0.1);
        kin.vel_mps = Vector3::new(2.0, 0.0, 2.0);
        kin.accel_mps2 = Vector3::new(5.0, 0.0, 5.0);
        let mut b = falling_at(0.5, 0.2, 0.0);
        let (kept, _) = step_in_hand(&g, &kin, grip, &mut b, 0.035, &gravity, 0.001);
        assert!(
            kept.is_some(),
            "the palm pushes the ball while accelerating"
        );
        kin.accel_mps2 = Vector3::new(-12.0, 0.0, -12.0);
        let (kept, e) = step_in_hand(&g, &kin, grip, &mut b, 0.035, &gravity, 0.001);
        assert!(kept.is_none(), "braking at 12 m/s^2 lets the ball go");
        assert_eq!(e, None, "a ball that was held leaves as a throw");
        assert_eq!(b.vel_mps, kin.vel_mps);
        // A ball that just landed floats free above the dropping palm.
        let (kept, e) = step_in_hand(&g, &kin, landed(0.0, None), &mut b, 0.035, &gravity, 0.001);
        assert!(kept.is_none());
        assert_eq!(e, Some(ContactEvent::Lifted));
    }
}
